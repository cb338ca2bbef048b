#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/error.hpp"
#include "io/dataset.hpp"
#include "io/pcd.hpp"
#include "io/scenario_yaml.hpp"
#include "io/suite.hpp"
#include "test_util.hpp"

using namespace lidvel;
using lidvel::test::TempDir;
using lidvel::test::WriteText;

namespace {

const char* kScenario = R"(
name: tiny
seed: 3
duration_s: 0.3
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.1,
        max_range_m: 100, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 320, height: 120, fx: 200, fy: 200, cx: 160, cy: 60, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 100, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 5, accel_mps2: 0, yaw_rate_dps: 3}
objects:
  - {id: 4, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, -3, 0], yaw_deg: 90},
     speed_mps: 10, accel_mps2: -1, yaw_rate_dps: 5}
static: {random_boxes: 5, area: [-10, 60, -30, 30]}
)";

std::string ErrorOf(const std::string& yaml) {
  try {
    io::ParseScenario(yaml, "bad.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string Replace(std::string s, const std::string& from, const std::string& to) {
  const size_t p = s.find(from);
  EXPECT_NE(p, std::string::npos) << from;
  return s.replace(p, from.size(), to);
}

}  // namespace

TEST(Scenario, ParsesAndRoundTrips) {
  const sim::Scenario s = io::ParseScenario(kScenario, "tiny.yaml");
  EXPECT_EQ(s.name, "tiny");
  EXPECT_EQ(s.frame_count(), 3);
  ASSERT_TRUE(s.camera);
  EXPECT_EQ(s.camera->intrinsics.width, 320);
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.objects[0].id, 4);
  EXPECT_DOUBLE_EQ(s.objects[0].motion.accel_mps2, -1);
  const sim::Scenario r = io::ParseScenario(io::ScenarioToYaml(s), "roundtrip.yaml");
  EXPECT_EQ(io::ScenarioToYaml(r), io::ScenarioToYaml(s));
  EXPECT_EQ(r.objects[0].size, s.objects[0].size);
  EXPECT_EQ(r.lidar.mount.xyz, s.lidar.mount.xyz);
  EXPECT_EQ(r.camera->mount.rpy_deg, s.camera->mount.rpy_deg);
}

TEST(Scenario, EveryValidationErrorNamesTheKey) {
  const std::string base = kScenario;
  struct Case { std::string from, to, expect; };
  const std::vector<Case> cases = {
      {"name: tiny", "nme: tiny", "'nme': unknown key"},
      {"name: tiny\n", "", "'name': missing required key"},
      {"range_noise_m: 0.02", "range_noise_m: -0.02", "'lidar.range_noise_m'"},
      {"range_noise_m: 0.02", "range_noise_m: abc", "'lidar.range_noise_m': expected a number"},
      {"model: livox_horizon", "model: hokuyo", "'lidar.model': unknown model"},
      {"dropout: 0.1", "dropuot: 0.1", "'lidar.dropuot': unknown key"},
      {"class: car", "class: boat", "'objects[0].class': unknown class"},
      {"size: [4.5, 1.8, 1.5]", "size: [4.5, 1.8]", "'objects[0].size': expected a list of 3 numbers"},
      {"size: [4.5, 1.8, 1.5]", "size: [4.5, 1.8, -1.5]", "'objects[0].size'"},
      {"duration_s: 0.3", "duration_s: 0", "'duration_s': 0 is below the minimum"},
      {"width: 320", "width: 3.5", "'camera.width': expected an integer"},
      {"rate_hz: 100", "rate_hz: 1", "'ins.rate_hz'"},
      {"area: [-10, 60, -30, 30]", "area: [60, -10, -30, 30]", "'static.area'"},
      {"speed_mps: 10", "speed_mps: 1000", "'objects[0].speed_mps'"},
  };
  for (const Case& c : cases) {
    const std::string msg = ErrorOf(Replace(base, c.from, c.to));
    EXPECT_NE(msg.find("bad.yaml"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.expect), std::string::npos) << "case " << c.to << " gave: " << msg;
  }
  // Duplicate ids and a YAML syntax error.
  const std::string dup =
      Replace(base, "static:", "  - {id: 4, class: car, size: [4, 2, 1.5], start: {xyz: [30, 0, 0], yaw_deg: 0}}\nstatic:");
  EXPECT_NE(ErrorOf(dup).find("duplicate object id 4"), std::string::npos);
  EXPECT_NE(ErrorOf("name: [unclosed\n").find("YAML syntax error"), std::string::npos);
}

TEST(Scenario, MissingFileIsAnInputError) {
  EXPECT_THROW(io::LoadScenario("/nonexistent/scenario.yaml"), InputError);
}

TEST(Pcd, BinaryCompressedWithLiteralsAndBackReferences) {
  // Nine uint8 points 'a' 'b' 'c' 'a' 'b' 'c' …: LZF as PCL writes it, a literal run of 3 bytes
  // (control 2) then a back reference of 6 bytes at distance 3 (control (6 − 2) << 5, offset 3 − 1).
  const std::string header = "FIELDS x\nSIZE 1\nTYPE U\nCOUNT 1\nWIDTH 9\nHEIGHT 1\nPOINTS 9\nDATA binary_compressed\n";
  const std::string lzf = std::string("\x02" "abc", 4) + std::string("\x80\x02", 2);
  auto block = [&](uint32_t packed, uint32_t unpacked, const std::string& body) {
    std::string s = header;
    s.append(reinterpret_cast<const char*>(&packed), 4).append(reinterpret_cast<const char*>(&unpacked), 4);
    return s + body;
  };
  const auto cols = io::ParsePcd(block(6, 9, lzf), "c.pcd");
  ASSERT_EQ(cols.size(), 1u);
  ASSERT_EQ(cols[0].values.size(), 9u);
  for (int i = 0; i < 9; ++i) EXPECT_EQ(cols[0].values[i], "abc"[i % 3]) << i;
  // A reference before the start, a size the data does not give, a ratio no LZF block reaches.
  EXPECT_THROW(io::ParsePcd(block(6, 9, std::string("\x02" "abc", 4) + std::string("\x80\x05", 2)), "c.pcd"), InputError);
  EXPECT_THROW(io::ParsePcd(block(4, 9, std::string("\x02" "abc", 4)), "c.pcd"), InputError);
  EXPECT_THROW(io::ParsePcd(header + std::string("\x06\0\0\0\xff\xff\xff\x7f", 8) + lzf, "c.pcd"), InputError);
}

TEST(Pcd, HeaderValuesAreCheckedBeforeUse) {
  auto error = [](const std::string& pcd) {
    try {
      io::ParsePcd(pcd, "h.pcd");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string ok = "FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA ascii\n1 2\n";
  EXPECT_EQ(error(ok), "");
  EXPECT_NE(error("FIELDS x y\nSIZE 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n").find("field 'SIZE'"), std::string::npos);
  EXPECT_NE(error("FIELDS x y\nSIZE 4 4\nTYPE F F\nWIDTH 2\nPOINTS 2\nDATA ascii\n1 2\n").find("field 'POINTS'"), std::string::npos);
  EXPECT_NE(error("FIELDS x x\nSIZE 4 4\nTYPE F F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1 2\n").find("twice"), std::string::npos);
  EXPECT_NE(error("FIELDS x\nSIZE 2\nTYPE F\nWIDTH 1\nPOINTS 1\nDATA ascii\n1\n").find("field 'SIZE'"), std::string::npos);
  EXPECT_NE(error("FIELDS x\nSIZE 4\nTYPE F\nWIDTH -1\nPOINTS 1\nDATA ascii\n1\n").find("field 'WIDTH'"), std::string::npos);
  EXPECT_NE(error("FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nPOINTS 1\nDATA lzma\n1\n").find("field 'DATA'"), std::string::npos);
}

TEST(Pcd, RoundTripKeepsEveryColumnExactly) {
  TempDir dir("pcd");
  std::vector<io::PcdColumn> cols(3);
  cols[0] = {"x", io::PcdType::kFloat32, {1.5, -2.25, 1e-3}};
  cols[1] = {"index", io::PcdType::kUint32, {0, 4000000000.0, 7}};
  cols[2] = {"track", io::PcdType::kInt32, {-1, 3, 12}};
  const std::string path = (dir / "a.pcd").string();
  io::WritePcd(path, cols);
  const auto back = io::ReadPcd(path);
  ASSERT_EQ(back.size(), 3u);
  EXPECT_EQ(back[0].values[0], 1.5);
  EXPECT_EQ(back[0].values[2], static_cast<double>(1e-3f));
  EXPECT_EQ(back[1].values[1], 4000000000.0);
  EXPECT_EQ(back[2].values[0], -1);
  WriteText(dir / "bad.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y\nSIZE 4\nGARBAGE\n");
  EXPECT_THROW(io::ReadPcd((dir / "bad.pcd").string()), InputError);
}

class DatasetFixture : public ::testing::Test {
 protected:
  void SetUp() override {
    io::DatasetWriter w(ds_, false);
    io::DatasetInfo info;
    info.name = "hand";
    info.lidar_model = "livox_horizon";
    info.T_B_L = MakePose(Vec3(0, 0, 1.8), Mat3::Identity());
    info.camera = CameraIntrinsics{64, 32, 50, 50, 32, 16};
    w.WriteInfo(info);
    std::vector<StampedPose> poses;
    for (int i = 0; i <= 30; ++i) poses.push_back({-0.05 + 0.01 * i, MakePose(Vec3(0.1 * i, 0, 0), Mat3::Identity())});
    w.WritePoses(poses);
    for (int k = 0; k < 2; ++k) {
      PointCloud c;
      for (int i = 0; i < 50; ++i) c.push_back(Vec3(10 + i * 0.1, -1, 0.5 * k), 20.0f, 0.002 * i, uint8_t(i % 6));
      cv::Mat img(32, 64, CV_8UC3, cv::Scalar(10, 20, 30 + k));
      w.WriteFrame(k, 0.1 * k, 0.1 * (k + 1), c, nullptr, &img);
    }
    w.Commit();
  }
  TempDir tmp_{"dataset"};
  std::filesystem::path ds_ = tmp_ / "ds";
};

TEST_F(DatasetFixture, RoundTrip) {
  const io::Dataset d = io::Dataset::Open(ds_);
  EXPECT_EQ(d.info().lidar_model, "livox_horizon");
  EXPECT_NEAR(d.info().T_B_L.translation().z(), 1.8, 1e-12);
  ASSERT_TRUE(d.info().camera);
  EXPECT_EQ(d.info().camera->width, 64);
  ASSERT_EQ(d.frames().size(), 2u);
  EXPECT_NEAR(d.frames()[1].t0, 0.1, 1e-12);
  const PointCloud c = d.LoadCloud(1);
  ASSERT_EQ(c.size(), 50u);
  EXPECT_NEAR(c.xyz[7].x(), 10.7, 1e-6);
  EXPECT_NEAR(c.t[49], 0.098, 1e-7);
  EXPECT_EQ(c.line[7], 1);
  EXPECT_EQ(d.LoadImage(1).at<cv::Vec3b>(3, 3)[2], 31);
  EXPECT_NEAR(d.poses().At(0.105).translation().x(), 1.55, 1e-9);
  EXPECT_FALSE(std::filesystem::exists(tmp_ / "ds.partial"));
}

TEST_F(DatasetFixture, BadFramesNameFileFrameAndField) {
  auto expect_error = [&](const std::string& needle_file, const std::string& needle_field, auto&& fn) {
    try {
      fn();
      ADD_FAILURE() << "no error for " << needle_field;
    } catch (const InputError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(needle_file), std::string::npos) << m;
      EXPECT_NE(m.find(needle_field), std::string::npos) << m;
    }
  };
  const io::Dataset d = io::Dataset::Open(ds_);
  auto rewrite = [&](std::function<void(std::vector<io::PcdColumn>&)> edit) {
    auto cols = io::ReadPcd((ds_ / "lidar/000001.pcd").string());
    edit(cols);
    io::WritePcd((ds_ / "lidar/000001.pcd").string(), cols);
  };
  rewrite([](auto& cols) { cols[1].values[5] = std::nan(""); });
  expect_error("000001.pcd", "frame 1, point 5: field 'y'", [&] { d.LoadCloud(1); });
  rewrite([](auto& cols) { cols[1].values[5] = -1; cols[4].values[9] = 0.15; });
  expect_error("000001.pcd", "point 9: field 't'", [&] { d.LoadCloud(1); });
  rewrite([](auto& cols) { cols[4].values[9] = 0.001; });
  expect_error("000001.pcd", "out of order", [&] { d.LoadCloud(1); });
  std::filesystem::remove(ds_ / "lidar/000001.pcd");
  expect_error("000001.pcd", "frame 1", [&] { d.LoadCloud(1); });
  WriteText(ds_ / "camera/000000.png", "not a png");
  expect_error("000000.png", "corrupt", [&] { d.LoadImage(0); });
}

TEST_F(DatasetFixture, BadMetadataIsRefusedAtOpen) {
  const std::string yaml = test::ReadText(ds_ / "dataset.yaml");
  WriteText(ds_ / "dataset.yaml", yaml + "colour: red\n");
  EXPECT_THROW(
      {
        try {
          io::Dataset::Open(ds_);
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("'colour'"), std::string::npos);
          throw;
        }
      },
      InputError);
  WriteText(ds_ / "dataset.yaml", yaml);
  const std::string poses = test::ReadText(ds_ / "poses.csv");
  WriteText(ds_ / "poses.csv", poses + "0.1,0,0,0,1,0,0,0\n");
  try {
    io::Dataset::Open(ds_);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("poses.csv: line 33: field 't'"), std::string::npos) << e.what();
  }
  WriteText(ds_ / "poses.csv", poses);
  WriteText(ds_ / "frames.csv", "frame,t0,t1,lidar,image\n0,0.1,0.05,lidar/000000.pcd,\n");
  EXPECT_THROW(io::Dataset::Open(ds_), InputError);
  EXPECT_THROW(io::Dataset::Open(tmp_ / "missing"), InputError);
}

TEST(DatasetWriter, UnwritableOrExistingOutputIsRefusedAndLeavesNothing) {
  TempDir tmp("writer");
  std::filesystem::create_directories(tmp / "full");
  WriteText(tmp / "full" / "x", "1");
  EXPECT_THROW(io::DatasetWriter(tmp / "full", false), InputError);
  WriteText(tmp / "file", "1");
  EXPECT_THROW(io::DatasetWriter(tmp / "file" / "ds", false), InputError);
  {
    io::DatasetWriter w(tmp / "never", false);  // destroyed without Commit(): an error midway
  }
  EXPECT_FALSE(std::filesystem::exists(tmp / "never"));
  EXPECT_FALSE(std::filesystem::exists(tmp / "never.partial"));
}

TEST(Suite, TheDemoScenarioIsTheEmbeddedOneWhateverTheWorkingDirectoryHolds) {
  // `lidvel demo` and `lidvel bench` used to resolve "demo" as a path first: run where an earlier
  // `lidvel demo -o demo` left its output, they stopped with "no scenario YAML files".
  test::TempDir tmp("demo_cwd");
  std::filesystem::create_directories(tmp / "demo");
  const auto cwd = std::filesystem::current_path();
  std::filesystem::current_path(tmp.path());
  EXPECT_THROW(io::ResolveSuite("demo"), InputError);   // a directory argument stays a directory
  const sim::Scenario s = io::EmbeddedScenario("demo");
  std::filesystem::current_path(cwd);
  EXPECT_EQ(s.name, "demo");
  EXPECT_GT(s.objects.size(), 0u);
  EXPECT_THROW(io::EmbeddedScenario("no_such_scenario"), InputError);
}
