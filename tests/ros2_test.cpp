// ROS 2 recordings in, MCAP out (docs/bags.md). The recordings are written by tools lidvel did not
// write (tests/data/write_ros2.py: the messages write_bag.py records, serialized to CDR by
// Foxglove's @foxglove/rosmsg2-serialization and written to MCAP by the MCAP project's @mcap/core,
// or into rosbag2's SQLite3 schema by Python's sqlite3); lidvel's result.mcap is read back by
// @mcap/core and decoded against its schemas (tests/node/check_mcap.mjs).
#include <gtest/gtest.h>

#include <cstring>
#include <nlohmann/json.hpp>

#include "recording_util.hpp"
#include "test_util.hpp"

namespace {

using namespace lidvel::test;

Result WriteRos2(const fs::path& ds, const fs::path& out, const std::string& args, const fs::path& log) {
  return Shell(std::string(LIDVEL_PYTHON) + " " + SourceDir() + "/tests/data/write_ros2.py " + ds.string() + " " + out.string() + " " +
                   args,
               log);
}
Result CheckMcap(const fs::path& mcap, const fs::path& log) {
  return Shell(std::string(LIDVEL_NODE) + " " + SourceDir() + "/tests/node/check_mcap.mjs " + mcap.string(), log);
}

struct Ros2Drive {
  static constexpr const char* kName = "ros2";
};
class Ros2 : public DriveTest<Ros2Drive> {
 protected:
  // Runs the ROS 1 bag of the same messages as the recording (write_bag.py, same options, one
  // file): both wire formats carry the same integers, so the tracks must be the same bytes.
  static void ExpectSameTracksAsTheRos1Bag(const fs::path& recording, const std::string& writer_args, const fs::path& out) {
    const fs::path bag = tmp(out.filename().string() + ".bag"), bag_run = tmp(out.filename().string() + "_ros1");
    ASSERT_EQ(WriteBag(ds(), bag, writer_args, tmp("log")).code, 0);
    ASSERT_EQ(Lidvel("run " + bag.string() + " -o " + bag_run.string() + " --no-result-bag " + kRunArgs, tmp("log")).code, 0);
    EXPECT_EQ(ReadText(out / "tracks.csv"), ReadText(bag_run / "tracks.csv")) << recording;
    EXPECT_EQ(ReadText(out / "ego.csv"), ReadText(bag_run / "ego.csv")) << recording;
  }
};

TEST_F(Ros2, McapRecordingGivesTheDatasetsTracksAndAResultMcapFoxgloveReads) {
  const fs::path rec = tmp("drive_mcap"), out = tmp("mcap_run");
  const std::string args = "--lidar custom2";
  const Result w = WriteRos2(ds(), rec, args, tmp("log"));
  ASSERT_EQ(w.code, 0) << w.output;
  const Result info = Lidvel("info " + rec.string(), tmp("log"));
  ASSERT_EQ(info.code, 0) << info.output;
  for (const char* s : {"rosbag2:", ".mcap", "/livox/lidar", "livox_ros_driver2/msg/CustomMsg", "/ins/odometry", "nav_msgs/msg/Odometry",
                        "/camera/image_raw", "/camera/camera_info", "/tf_static", "run would take", "15 by header stamp"})
    EXPECT_NE(info.output.find(s), std::string::npos) << s << "\n" << info.output;
  const Result r = Lidvel("run " + rec.string() + " -o " + out.string() + " " + kRunArgs, tmp("log"));
  ASSERT_EQ(r.code, 0) << r.output;
  ExpectSameTracks(ds_run(), out);
  EXPECT_EQ(fs::file_size(ds_run() / "clouds" / "000007.pcd"), fs::file_size(out / "clouds" / "000007.pcd"));
  ExpectSameTracksAsTheRos1Bag(rec, args, out);
  const auto run = nlohmann::json::parse(ReadText(out / "run.json"));
  EXPECT_EQ(run["input"]["kind"], "rosbag2");
  EXPECT_EQ(run["input"]["time_origin"], "1700000000.000000000");
  // result.mcap (not result.bag) for a ROS 2 input: every record, CRC and message checked by @mcap/core and
  // Foxglove's deserializer, one message per topic per frame, one /lidvel/tracks row per tracks.csv row.
  EXPECT_FALSE(fs::exists(out / "result.bag"));
  const Result check = CheckMcap(out / "result.mcap", tmp("log"));
  ASSERT_EQ(check.code, 0) << check.output;
  const size_t rows = CsvRows(out / "tracks.csv").size() - 1;
  EXPECT_NE(check.output.find("frames 15 track_rows " + std::to_string(rows) + " "), std::string::npos) << check.output;
  // The Foxglove layout in the repository shows topics this file has.
  const auto layout = nlohmann::json::parse(ReadText(fs::path(SourceDir()) / "docs" / "foxglove_layout.json"));
  for (const auto& [topic, config] : layout["configById"]["3D!lidvel"]["topics"].items())
    EXPECT_NE(check.output.find(" " + topic + "="), std::string::npos) << topic;
}

TEST_F(Ros2, SqliteSplitRecordingWithJpegImagesAndTfPoses) {
  const fs::path rec = tmp("drive_db3"), out = tmp("db3_run");
  // Cut at 0.75 s of record time: two .db3 files listed in metadata.yaml, one stream.
  const std::string args = "--split 0.75 --image jpeg --poses tf";
  const Result w = WriteRos2(ds(), rec, args + " --storage sqlite3", tmp("log"));
  ASSERT_EQ(w.code, 0) << w.output;
  ASSERT_TRUE(fs::exists(rec / "drive_db3_1.db3"));
  const Result r = Lidvel("run " + rec.string() + " -o " + out.string() + " " + kRunArgs, tmp("log"));
  ASSERT_EQ(r.code, 0) << r.output;
  ExpectSameTracksAsTheRos1Bag(rec, "--image jpeg --poses tf", out);
  EXPECT_EQ(CheckMcap(out / "result.mcap", tmp("log")).code, 0);
  // A recorder killed before it wrote metadata.yaml: the storage files alone, in split order.
  fs::remove(rec / "metadata.yaml");
  const fs::path again = tmp("db3_nometa_run");
  const Result n = Lidvel("run " + rec.string() + " -o " + again.string() + " --no-result-bag " + kRunArgs, tmp("log"));
  ASSERT_EQ(n.code, 0) << n.output;
  EXPECT_EQ(ReadText(again / "tracks.csv"), ReadText(out / "tracks.csv"));
}

TEST_F(Ros2, SingleMcapFilesLz4OrUncompressedWithPointCloud2AndTheImuWithoutPoses) {
  // A lone .mcap (no rosbag2 directory), chunks as lz4 frames or uncompressed; livox_ros_driver2's
  // PointCloud2 layout; no INS: the odometry with the Livox IMU in g.
  for (const char* compression : {"lz4", "none"}) {
    SCOPED_TRACE(compression);
    const std::string name = std::string("single_") + compression;
    const fs::path rec = tmp(name + ".mcap"), out = tmp(name + "_run");
    const std::string args = "--lidar pc2_livox2 --poses none --imu g";
    const Result w = WriteRos2(ds(), rec, args + " --single-file --chunk-size 300000 --mcap-compression " + compression, tmp("log"));
    ASSERT_EQ(w.code, 0) << w.output;
    const Result r = Lidvel("run " + rec.string() + " -o " + out.string() + " --max-frames 8 " + kRunArgs, tmp("log"));
    ASSERT_EQ(r.code, 0) << r.output;
    const auto run = nlohmann::json::parse(ReadText(out / "run.json"));
    EXPECT_EQ(run["input"]["kind"], "mcap");
    EXPECT_EQ(run["input"]["imu"]["accel_units"], "g (converted to m/s²)");
    EXPECT_EQ(run["ego"]["source"], "odometry");
    const fs::path bag = tmp(name + ".bag"), bag_run = tmp(name + "_ros1");
    ASSERT_EQ(WriteBag(ds(), bag, args, tmp("log")).code, 0);
    ASSERT_EQ(Lidvel("run " + bag.string() + " -o " + bag_run.string() + " --max-frames 8 --no-result-bag " + kRunArgs, tmp("log")).code, 0);
    EXPECT_EQ(ReadText(out / "tracks.csv"), ReadText(bag_run / "tracks.csv"));
    EXPECT_EQ(ReadText(out / "ego.csv"), ReadText(bag_run / "ego.csv"));
  }
}

TEST_F(Ros2, OutputFormatMcapForADatasetInput) {
  const fs::path out = tmp("ds_mcap_run");
  const Result r = Lidvel("run " + ds().string() + " -o " + out.string() + " --output-format mcap " + kRunArgs, tmp("log"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(ReadText(out / "tracks.csv"), ReadText(ds_run() / "tracks.csv"));
  const Result check = CheckMcap(out / "result.mcap", tmp("log"));
  ASSERT_EQ(check.code, 0) << check.output;
  EXPECT_NE(check.output.find("frames 15 "), std::string::npos) << check.output;
}

TEST_F(Ros2, BadRecordingsNameFileChannelMessageAndFieldAndWriteNothing) {
  auto expect_error = [&](const std::string& input, const std::vector<std::string>& words) {
    const fs::path out = tmp("bad_run");
    const Result r = Lidvel("run " + input + " -o " + out.string() + " " + kRunArgs, tmp("log"));
    EXPECT_NE(r.code, 0) << input;
    for (const auto& w : words) EXPECT_NE(r.output.find(w), std::string::npos) << w << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  };
  const fs::path plain = tmp("plain.mcap");
  ASSERT_EQ(WriteRos2(ds(), plain, "--single-file --mcap-compression none --poses-until 0.6", tmp("log")).code, 0);
  const std::string bytes = ReadText(plain);
  // Truncated: a recording cut short.
  WriteText(tmp("truncated.mcap"), bytes.substr(0, bytes.size() * 6 / 10));
  expect_error(tmp("truncated.mcap").string(), {"truncated.mcap", "cut short"});
  // One byte flipped inside a chunk (the middle of the file is lidar points): its CRC32 no longer matches.
  {
    std::string b = bytes;
    b[b.size() / 2] = static_cast<char>(b[b.size() / 2] ^ 0x5a);
    WriteText(tmp("badcrc.mcap"), b);
    expect_error(tmp("badcrc.mcap").string(), {"badcrc.mcap", "CRC32", "corrupt"});
  }
  // An unknown chunk compression.
  {
    const fs::path z = tmp("zstd.mcap");
    ASSERT_EQ(WriteRos2(ds(), z, "--single-file --poses-until 0.6", tmp("log")).code, 0);
    std::string b = ReadText(z);
    const std::string length("\x04\x00\x00\x00", 4), from = length + "zstd", to = length + "brot";
    size_t n = 0;
    for (size_t at = b.find(from); at != std::string::npos; at = b.find(from, at + 1), ++n) b.replace(at, from.size(), to);
    ASSERT_GT(n, 0u);
    WriteText(tmp("unknown_compression.mcap"), b);
    expect_error(tmp("unknown_compression.mcap").string(), {"unknown_compression.mcap", "compression", "'brot'", "zstd, lz4"});
  }
  // A schema that does not match its messages: the lidar channel's definition has a field its messages lack.
  {
    const fs::path s = tmp("badschema.mcap");
    ASSERT_EQ(WriteRos2(ds(), s, "--single-file --bad-schema /livox/lidar --poses-until 0.6", tmp("log")).code, 0);
    expect_error(s.string(), {"badschema.mcap", "channel /livox/lidar", "field 'schema'", "extra", "a different definition"});
  }
  // A message that is not what its layout needs: the first PointCloud2 is named with the fields found.
  {
    const fs::path s = tmp("notime.mcap");
    ASSERT_EQ(WriteRos2(ds(), s, "--single-file --lidar pc2_notime --poses-until 0.6", tmp("log")).code, 0);
    expect_error(s.string(), {"notime.mcap", "topic /livox/lidar message 0", "no per-point time field", "x:float32"});
  }
  // rosbag2 directories: a listed file missing; rosbag2's own file compression; a corrupt .db3.
  {
    const fs::path d = tmp("dir_db3");
    ASSERT_EQ(WriteRos2(ds(), d, "--storage sqlite3 --poses-until 0.6", tmp("log")).code, 0);
    const std::string meta = ReadText(d / "metadata.yaml");
    WriteText(d / "metadata.yaml", meta + "    - dir_db3_7.db3\n");
    expect_error(d.string(), {"dir_db3_7.db3", "does not exist"});
    std::string m = meta;
    m.replace(m.find("compression_mode: \"\""), 20, "compression_mode: FILE");
    WriteText(d / "metadata.yaml", m);
    expect_error(d.string(), {"metadata.yaml", "compression_mode", "FILE"});
    WriteText(d / "metadata.yaml", meta);
    const std::string db = ReadText(d / "dir_db3_0.db3");
    WriteText(d / "dir_db3_0.db3", db.substr(0, db.size() / 3));
    expect_error(d.string(), {"dir_db3_0.db3", "SQLite3"});
  }
}

}  // namespace
