// ROS 1 bags in and out (SPEC §9, docs/bags.md). The bags are written by tools lidvel did not
// write (tests/data/write_bag.py: python3-rosbag, genpy-generated Livox classes) from a simulated
// dataset, with epoch stamps and record times that are not the stamps; `lidvel run` on the bag
// must give the tracks it gives on the dataset directory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <nlohmann/json.hpp>
#include <sstream>

#include "io/run_output.hpp"
#include "recording_util.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

namespace {

using namespace lidvel::test;

// How far a bag run's velocities are from the dataset run's, per axis in units of the dataset
// run's σ (its covariance): the median and the largest over all rows and axes.
struct Difference {
  double median_sigma = 0, max_sigma = 0;
};
Difference VelocityDifference(const fs::path& ds_run, const fs::path& bag_run) {
  const auto a = CsvRows(ds_run / "tracks.csv"), b = CsvRows(bag_run / "tracks.csv");
  std::vector<double> d;
  const int var_column[3] = {14, 17, 19};
  for (size_t i = 1; i < std::min(a.size(), b.size()); ++i) {
    if (a[i][0] != b[i][0] || a[i][2] != b[i][2]) continue;   // compare the same track in the same frame
    for (int k = 0; k < 3; ++k)
      d.push_back(std::abs(std::stod(a[i][11 + k]) - std::stod(b[i][11 + k])) / std::sqrt(std::stod(a[i][var_column[k]])));
  }
  if (d.empty()) return {1e9, 1e9};
  std::sort(d.begin(), d.end());
  return {d[d.size() / 2], d.back()};
}

struct BagsDrive {
  static constexpr const char* kName = "bags";
};
class Bags : public DriveTest<BagsDrive> {};

TEST_F(Bags, LivoxDefinitionHashesToTheMd5TheReaderChecks) {
  // genpy generates the classes from src/io/livox_msg/*.msg and genmsg hashes the definition:
  // the MD5 every livox_ros_driver{,2} bag carries, and the constant bag_reader.cpp compares.
  for (const char* layout : {"custom", "custom2"}) {
    const Result w = WriteBag(ds(), *drive_ / "md5.bag", std::string("--lidar ") + layout + " --poses-until 0.3", *drive_ / "log");
    ASSERT_EQ(w.code, 0) << w.output;
    EXPECT_EQ(w.output.substr(0, 32), "e4d6829bdfe657cb6c21a746c86b21a6") << layout;
  }
}

TEST_F(Bags, RunOnBagGivesTheDatasetsTracksAndAResultBag) {
  const fs::path bag = *drive_ / "drive.bag", out = *drive_ / "bag_run";
  ASSERT_EQ(WriteBag(ds(), bag, "", *drive_ / "log").code, 0);
  const Result info = Lidvel("info " + bag.string(), *drive_ / "log");
  ASSERT_EQ(info.code, 0) << info.output;
  for (const char* s : {"/livox/lidar", "livox_ros_driver/CustomMsg", "/ins/odometry", "/camera/image_raw", "/camera/camera_info",
                        "/tf_static", "run would take", "15 by header stamp"})
    EXPECT_NE(info.output.find(s), std::string::npos) << s << "\n" << info.output;
  const Result r = Lidvel("run " + bag.string() + " -o " + out.string() + " " + kRunArgs, *drive_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  ExpectSameTracks(ds_run(), out);
  // Every output point maps back to its message: the same clouds, point for point.
  EXPECT_EQ(fs::file_size(ds_run() / "clouds" / "000007.pcd"), fs::file_size(out / "clouds" / "000007.pcd"));
  // result.bag: rosbag's own tools read it, and python3-rosbag finds one message per topic per frame.
  EXPECT_EQ(Shell("rosbag info " + (out / "result.bag").string(), *drive_ / "log").code, 0);
  const Result check = Shell(std::string(LIDVEL_PYTHON) + " " + lidvel::test::SourceDir() + "/tests/data/check_result_bag.py " +
                                 (out / "result.bag").string(), *drive_ / "log");
  ASSERT_EQ(check.code, 0) << check.output;
  const size_t rows = CsvRows(out / "tracks.csv").size() - 1;
  EXPECT_NE(check.output.find("frames 15 tracks " + std::to_string(rows)), std::string::npos) << check.output;
  EXPECT_NE(lidvel::test::ReadText(out / "run.json").find("\"time_origin\": \"1700000000.000000000\""), std::string::npos);
}

TEST_F(Bags, SplitRecordingGivenInAnyOrderIsOneStream) {
  const fs::path stem = *drive_ / "split.bag", out = *drive_ / "split_run";
  // Cut at 0.75 s of record time: a frame's poses and its image land in one file, the frame in the next.
  ASSERT_EQ(WriteBag(ds(), stem, "--split 0.75 --compression lz4", *drive_ / "log").code, 0);
  const Result r = Lidvel("run " + (*drive_ / "split_1.bag").string() + " " + (*drive_ / "split_0.bag").string() + " -o " +
                              out.string() + " " + kRunArgs, *drive_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  ExpectSameTracks(ds_run(), out);
}

TEST_F(Bags, LivoxTagFilterDropsFlaggedPointsAndIndexStillMapsBack) {
  // Every 7th point flagged as spatial noise (tag bits 0–1 = 01); --livox-tag-mask 0x03 drops them.
  const fs::path bag = *drive_ / "tags.bag", out = *drive_ / "tags_run", all = *drive_ / "tags_all_run";
  ASSERT_EQ(WriteBag(ds(), bag, "--tag-every 7 --poses-until 0.45", *drive_ / "log").code, 0);
  ASSERT_EQ(Lidvel("run " + bag.string() + " -o " + out.string() + " --livox-tag-mask 0x03 --no-result-bag " + kRunArgs, *drive_ / "log").code, 0);
  ASSERT_EQ(Lidvel("run " + bag.string() + " -o " + all.string() + " --no-result-bag " + kRunArgs, *drive_ / "log").code, 0);
  const auto kept = lidvel::io::ReadCorrectedCloud((out / "clouds" / "000002.pcd").string());
  const auto every = lidvel::io::ReadCorrectedCloud((all / "clouds" / "000002.pcd").string());
  const size_t n = every.index.size();
  EXPECT_EQ(kept.index.size(), n - (n + 6) / 7);
  for (size_t i = 0; i < kept.index.size(); ++i) {
    ASSERT_NE(kept.index[i] % 7, 0u) << "a flagged point was kept";
    if (i > 0) ASSERT_GT(kept.index[i], kept.index[i - 1]);
  }
  EXPECT_NE(lidvel::test::ReadText(out / "run.json").find("\"livox_tag_mask\": 3"), std::string::npos);
}

TEST_F(Bags, PosesAsPoseStampedOrTf) {
  // The INS as geometry_msgs/PoseStamped, or as /tf map → base_link (beside /tf_static's extrinsics).
  for (const char* poses : {"posestamped", "tf"}) {
    SCOPED_TRACE(poses);
    const fs::path bag = *drive_ / (std::string(poses) + ".bag"), out = *drive_ / (std::string(poses) + "_run");
    ASSERT_EQ(WriteBag(ds(), bag, std::string("--poses ") + poses, *drive_ / "log").code, 0);
    const Result r = Lidvel("run " + bag.string() + " -o " + out.string() + " --no-result-bag " + kRunArgs, *drive_ / "log");
    ASSERT_EQ(r.code, 0) << r.output;
    ExpectSameTracks(ds_run(), out);
  }
}

TEST_F(Bags, PointCloud2LayoutsAndCompressedImages) {
  // Each driver's time field; png is lossless, so the same tolerance holds.
  for (const char* layout : {"pc2_livox2", "pc2_offset", "pc2_ouster", "pc2_velodyne", "pc2_hesai"}) {
    SCOPED_TRACE(layout);
    const fs::path bag = *drive_ / (std::string(layout) + ".bag"), out = *drive_ / (std::string(layout) + "_run");
    ASSERT_EQ(WriteBag(ds(), bag, std::string("--lidar ") + layout + " --image png", *drive_ / "log").code, 0);
    const Result r = Lidvel("run " + bag.string() + " -o " + out.string() + " --no-result-bag " + kRunArgs, *drive_ / "log");
    ASSERT_EQ(r.code, 0) << r.output;
    const std::string name(layout);
    if (name == "pc2_livox2" || name == "pc2_hesai") {
      // Absolute float64 times: 256 ns (ns at 1.7e18) or 0.24 µs (s at 1.7e9) steps, 65× the
      // float32 rounding of the dataset; a discrete choice flipped by them moves an estimate within
      // its uncertainty, so the statistical bounds of the lossy-image test hold instead.
      EXPECT_EQ(CsvRows(ds_run() / "tracks.csv").size(), CsvRows(out / "tracks.csv").size());
      const Difference d = VelocityDifference(ds_run(), out);
      EXPECT_LT(d.median_sigma, 0.25);
      EXPECT_LT(d.max_sigma, 2.0);
    } else {
      ExpectSameTracks(ds_run(), out);
    }
    fs::remove(bag);
  }
}

TEST_F(Bags, JpegImagesAndPlumbBobDistortion) {
  // Lossy images change what the camera measures, so the tracks are compared statistically: JPEG
  // (quality 95) adds ~1 grey level of quantisation noise to images simulated with σ = 2 noise,
  // which moves the camera's velocity within its own uncertainty: the median difference below
  // 0.25 σ, the largest below 2 σ, and the same number of track rows.
  {
    const fs::path bag = *drive_ / "jpeg.bag", out = *drive_ / "jpeg_run";
    ASSERT_EQ(WriteBag(ds(), bag, "--image jpeg", *drive_ / "log").code, 0);
    ASSERT_EQ(Lidvel("run " + bag.string() + " -o " + out.string() + " --no-result-bag " + kRunArgs, *drive_ / "log").code, 0);
    EXPECT_EQ(CsvRows(ds_run() / "tracks.csv").size(), CsvRows(out / "tracks.csv").size());
    const Difference d = VelocityDifference(ds_run(), out);
    EXPECT_LT(d.median_sigma, 0.25);
    EXPECT_LT(d.max_sigma, 2.0);
  }
  // A hand-made radial distortion (k1 = −0.2: up to ~30 px at this camera's corners) written into
  // the images and the camera info. lidvel undistorts the images; that leaves the two bilinear
  // resamplings (distort, undistort), a blur of a fraction of a pixel, so the same statistical
  // bounds hold. Ignoring the distortion (--calib D: zeros) must be clearly worse.
  const fs::path bag = *drive_ / "distorted.bag", out = *drive_ / "distorted_run", ignored = *drive_ / "ignored_run";
  ASSERT_EQ(WriteBag(ds(), bag, "--distort -0.2", *drive_ / "log").code, 0);
  ASSERT_EQ(Lidvel("run " + bag.string() + " -o " + out.string() + " --no-result-bag " + kRunArgs, *drive_ / "log").code, 0);
  lidvel::test::WriteText(*drive_ / "nodistortion.yaml", "D: [0, 0, 0, 0, 0]\n");
  ASSERT_EQ(Lidvel("run " + bag.string() + " --calib " + (*drive_ / "nodistortion.yaml").string() + " -o " + ignored.string() +
                       " --no-result-bag " + kRunArgs, *drive_ / "log").code, 0);
  EXPECT_NE(lidvel::test::ReadText(out / "run.json").find("undistorted (plumb_bob)"), std::string::npos);
  const Difference undistorted = VelocityDifference(ds_run(), out), ignored_d = VelocityDifference(ds_run(), ignored);
  std::printf("velocity difference / sigma: undistorted median %.3f max %.3f; ignored median %.3f max %.3f\n",
              undistorted.median_sigma, undistorted.max_sigma, ignored_d.median_sigma, ignored_d.max_sigma);
  EXPECT_LT(undistorted.median_sigma, 0.25);
  EXPECT_LT(undistorted.max_sigma, 2.0);
  EXPECT_GT(ignored_d.median_sigma, 2 * undistorted.median_sigma);
}

TEST_F(Bags, SimulateBagIsALivoxRecordingOtherToolsRead) {
  // The same scenario and seed simulate the same dataset; its drive.bag must give its tracks.
  const fs::path ds2 = *drive_ / "ds2", out = *drive_ / "sim_bag_run";
  ASSERT_EQ(Lidvel("simulate " + (*drive_ / "s.yaml").string() + " -o " + ds2.string() + " --bag", *drive_ / "log").code, 0);
  ASSERT_TRUE(fs::exists(ds2 / "drive.bag"));
  // python3-rosbag decodes every Livox message from the definition lidvel recorded with it
  // (genpy builds the class from the connection header and checks it against the MD5).
  const Result py = Shell(std::string(LIDVEL_PYTHON) + " -c \"import rosbag, sys; b = rosbag.Bag(sys.argv[1]); "
                              "m = [x for _, x, _ in b.read_messages(topics=['/livox/lidar'])]; "
                              "print(len(m), m[0]._md5sum, m[0].point_num == len(m[0].points))\" " + (ds2 / "drive.bag").string(),
                          *drive_ / "log");
  ASSERT_EQ(py.code, 0) << py.output;
  EXPECT_NE(py.output.find("15 e4d6829bdfe657cb6c21a746c86b21a6 True"), std::string::npos) << py.output;
  const Result r = Lidvel("run " + (ds2 / "drive.bag").string() + " -o " + out.string() + " --no-result-bag " + kRunArgs, *drive_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  ExpectSameTracks(ds_run(), out);
}

TEST_F(Bags, WithoutPosesTheOdometryRunsWithTheLivoxImuInG) {
  // A car without an INS: no pose topic, Livox's IMU on /livox/imu in the lidar frame, its
  // acceleration in g. `run` uses the lidar odometry with the IMU's rotation; the dataset run with
  // --ego odometry and imu.csv is the reference: the same samples (rotated to the body frame and
  // back to m/s²) must give the same ego poses within the bag's time representation (≤ 1 mm).
  const fs::path bag = *drive_ / "noins.bag", run = *drive_ / "noins_run", ref = *drive_ / "noins_ref";
  ASSERT_EQ(WriteBag(ds(), bag, "--poses none --imu g", *drive_ / "log").code, 0);
  const Result info = Lidvel("info " + bag.string(), *drive_ / "log");
  ASSERT_EQ(info.code, 0) << info.output;
  EXPECT_NE(info.output.find("/livox/imu (sensor_msgs/Imu)"), std::string::npos) << info.output;
  EXPECT_NE(info.output.find("lidar odometry"), std::string::npos) << info.output;
  Result r = Lidvel("run " + bag.string() + " -o " + run.string() + " --method lidar --detector cluster --no-result-bag", *drive_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  r = Lidvel("run " + ds().string() + " -o " + ref.string() + " --method lidar --detector cluster --ego odometry", *drive_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(lidvel::test::ReadText(run / "run.json"));
  EXPECT_EQ(j["ego"]["source"], "odometry");
  EXPECT_EQ(j["ego"]["reason"], "the input has no poses");
  EXPECT_TRUE(j["ego"]["imu"].get<bool>());
  EXPECT_GT(j["ego"]["odometry"]["frames_with_imu"].get<int>(), 0);
  EXPECT_EQ(j["input"]["imu"]["accel_units"], "g (converted to m/s²)");
  const auto a = CsvRows(ref / "ego.csv"), b = CsvRows(run / "ego.csv");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GT(a.size(), 10u);
  for (size_t i = 1; i < a.size(); ++i)
    for (int c : {1, 2, 3}) EXPECT_NEAR(std::stod(a[i][c]), std::stod(b[i][c]), 1e-3) << "row " << i;
}

TEST_F(Bags, BadBagsNameTopicMessageAndFieldAndWriteNothing) {
  const fs::path good = *drive_ / "good.bag";
  ASSERT_EQ(WriteBag(ds(), good, "", *drive_ / "log").code, 0);
  auto expect_error = [&](const std::string& args, const std::vector<std::string>& words) {
    const fs::path out = *drive_ / "bad_run";
    const Result r = Lidvel("run " + args + " -o " + out.string() + " " + kRunArgs, *drive_ / "log");
    EXPECT_NE(r.code, 0) << args;
    for (const auto& w : words) EXPECT_NE(r.output.find(w), std::string::npos) << w << "\n" << r.output;
    EXPECT_FALSE(fs::exists(out));
    EXPECT_FALSE(fs::exists(out.string() + ".partial"));
  };
  // Truncated (the index at the end is lost).
  std::string bytes = lidvel::test::ReadText(good);
  lidvel::test::WriteText(*drive_ / "truncated.bag", bytes.substr(0, bytes.size() * 6 / 10));
  expect_error((*drive_ / "truncated.bag").string(), {"truncated.bag", "truncated", "rosbag reindex"});
  // Unindexed: a recording killed before it wrote its index leaves index_pos 0 in the bag header.
  {
    const size_t at = bytes.find("index_pos=");
    ASSERT_NE(at, std::string::npos);
    for (size_t k = 0; k < 8; ++k) bytes[at + 10 + k] = '\0';
    lidvel::test::WriteText(*drive_ / "unindexed.bag", bytes);
    expect_error((*drive_ / "unindexed.bag").string(), {"unindexed.bag", "no index", "rosbag reindex"});
  }
  // Lengths and offsets rosbag_storage would trust (fuzz/fuzz_bag found each): the bag header
  // record claiming a 3 GB header, and an index entry pointing into the middle of a message.
  {
    std::string b = lidvel::test::ReadText(good);
    const uint32_t huge = 3000000000u;
    std::memcpy(b.data() + 13, &huge, 4);
    lidvel::test::WriteText(*drive_ / "huge_header.bag", b);
    expect_error((*drive_ / "huge_header.bag").string(), {"huge_header.bag", "byte 13", "header_len", "beyond the end of the file"});
    b = lidvel::test::ReadText(good);
    // The first index record (op=0x04) after a chunk: its first entry's offset (time u64, then offset u32).
    const size_t op = b.find(std::string("op=\x04", 4));
    ASSERT_NE(op, std::string::npos);
    uint32_t header_len = 0;
    size_t rec = op;
    // Walk back to the record start: the header's length sits 4 bytes before the header.
    for (size_t k = op; k-- > 4;) {
      std::memcpy(&header_len, b.data() + k - 4, 4);
      if (k + header_len > op && header_len < 200 && header_len > 10) {
        rec = k - 4;
        break;
      }
    }
    const size_t data = rec + 4 + header_len + 4;
    uint32_t offset = 0;
    std::memcpy(&offset, b.data() + data + 8, 4);
    offset += 3;
    std::memcpy(b.data() + data + 8, &offset, 4);
    lidvel::test::WriteText(*drive_ / "bad_offset.bag", b);
    expect_error((*drive_ / "bad_offset.bag").string(), {"bad_offset.bag", "offset", "points at no record"});
  }
  // A topic of the wrong type named as the lidar.
  expect_error(good.string() + " --lidar-topic /camera/image_raw", {"/camera/image_raw", "sensor_msgs/Image", "lidar"});
  // A PointCloud2 without a time field: the first message is named with the fields found.
  {
    const fs::path b = *drive_ / "notime.bag";
    ASSERT_EQ(WriteBag(ds(), b, "--lidar pc2_notime", *drive_ / "log").code, 0);
    expect_error(b.string(), {"notime.bag", "topic /livox/lidar message 0", "no per-point time field", "x:float32", "ring:uint16"});
  }
  // No /tf_static: the missing extrinsic and how to supply it.
  {
    const fs::path b = *drive_ / "notf.bag";
    ASSERT_EQ(WriteBag(ds(), b, "--no-tf-static", *drive_ / "log").code, 0);
    expect_error(b.string(), {"T_B_L", "livox_frame", "--calib"});
    // … which --calib then supplies.
    lidvel::test::WriteText(*drive_ / "calib.yaml",
                            "T_B_L: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.8, 0, 0, 0, 1]\n"
                            "T_B_C: [0, 0, 1, 0.1, -1, 0, 0, 0, 0, -1, 0, 1.7, 0, 0, 0, 1]\n");
    const Result r = Lidvel("run " + b.string() + " --calib " + (*drive_ / "calib.yaml").string() + " -o " + (*drive_ / "calib_run").string() +
                                " " + kRunArgs, *drive_ / "log");
    EXPECT_EQ(r.code, 0) << r.output;
  }
  // Poses that stop before the lidar: the frames they do not cover are skipped, counted, listed.
  {
    const fs::path b = *drive_ / "shortposes.bag", out = *drive_ / "shortposes_run";
    ASSERT_EQ(WriteBag(ds(), b, "--poses-until 0.95", *drive_ / "log").code, 0);
    const Result r = Lidvel("run " + b.string() + " -o " + out.string() + " " + kRunArgs, *drive_ / "log");
    ASSERT_EQ(r.code, 0) << r.output;
    const std::string json = lidvel::test::ReadText(out / "run.json");
    EXPECT_NE(json.find("\"skipped\": 6"), std::string::npos) << json.substr(0, 2000);
    EXPECT_NE(json.find("poses do not cover the frame"), std::string::npos);
    EXPECT_NE(json.find("topic /livox/lidar message 9 (frame 9)"), std::string::npos);
    // --strict stops at the first such frame instead.
    expect_error(b.string() + " --strict", {"shortposes.bag", "frame 9", "poses do not cover"});
  }
  // An image encoding lidvel does not read: the frames are skipped with the encoding named.
  {
    const fs::path b = *drive_ / "yuv.bag", out = *drive_ / "yuv_run";
    ASSERT_EQ(WriteBag(ds(), b, "--image yuv422", *drive_ / "log").code, 0);
    expect_error(b.string() + " --strict", {"yuv.bag", "topic /camera/image_raw message 0", "encoding", "yuv422"});
  }
}

}  // namespace
