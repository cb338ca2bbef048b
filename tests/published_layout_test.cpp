// The authors' published layout (SPEC §8, io/published_layout.hpp) as an input of `run`: a
// hand-made frame checks the time reconstruction rule, then a layout written from a simulated
// Livox drive (two lidar files per frame, xyz only, poses per frame, the file detector's boxes
// from the truth) is read and run.
#include <gtest/gtest.h>

#include <cmath>
#include <fmt/format.h>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "detect/detection2d.hpp"
#include "io/dataset.hpp"
#include "io/detections_yaml.hpp"
#include "io/pcd.hpp"
#include "io/published_layout.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;
using namespace lidvel;

namespace {

constexpr int64_t kEpochNs = 1620000000LL * 1000000000LL;

std::string Name(int64_t ns, char sep = '_') { return fmt::format("{:010d}{}{:09d}", ns / 1000000000, sep, ns % 1000000000); }

std::string Matrix16(const Iso3& T) {
  double m[16];
  PoseToRowMajor(T, m);
  std::string s = "[";
  for (int i = 0; i < 16; ++i) s += fmt::format("{}{:.12g}", i ? ", " : "", m[i]);
  return s + "]";
}

void WriteXyzPcd(const fs::path& path, const std::vector<Vec3>& pts) {
  std::vector<io::PcdColumn> cols(3);
  const char* names[3] = {"x", "y", "z"};
  for (int c = 0; c < 3; ++c) {
    cols[c].name = names[c];
    for (const Vec3& p : pts) cols[c].values.push_back(static_cast<float>(p[c]));
  }
  io::WritePcd(path.string(), cols);
}

std::string Config(const Iso3& T_C_L, const Iso3& T_B_L, const CameraIntrinsics& K) {
  return fmt::format(
      "dataset_path: here\ncamera_intrinsic: [{}, 0, {}, 0, {}, {}, 0, 0, 1]\ncamera_extrinsic: {}\n"
      "lidar_lidar_extrinsic: [0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]\n"
      "lidar_to_apx_extrinsic: {}\ncamera_factor: 256.0\nimageRows: {}\nimageCols: {}\n"
      "sparse_optical_flow_param: {{maxCorners: 5000, qualityLevel: 0.0001, minDistance: 5, blockSize: 3, Harris_k_value: 0.05}}\n",
      K.fx, K.cx, K.fy, K.cy, Matrix16(T_C_L), Matrix16(T_B_L), K.height, K.width);
}

TEST(PublishedLayout, NameTimes) {
  int64_t ns = 0;
  ASSERT_TRUE(io::ParseNameTime("1620000000_123456789", &ns));
  EXPECT_EQ(ns, 1620000000123456789LL);
  ASSERT_TRUE(io::ParseNameTime("1620000000.000000001", &ns));
  EXPECT_EQ(ns, 1620000000000000001LL);
  ASSERT_TRUE(io::ParseNameTime("1620000000123456789", &ns));
  EXPECT_EQ(ns, 1620000000123456789LL);
  // Past int64 nanoseconds (found by fuzz_kitti: 9620000000 s overflowed): not a time.
  for (const char* bad : {"", "162000000_123456789", "1620000000_12345678x", "16200000001234567890", "abc", "9620000000_123456789",
                          "9999999999999999999"})
    EXPECT_FALSE(io::ParseNameTime(bad, &ns)) << bad;
}

TEST(PublishedLayout, PointTimesFollowTheAuthorsRule) {
  // Two frames 0.1 s apart; frame 0 holds lidar A (4 points, named 2 ms after the frame) and
  // lidar B (2 points, named at the frame time): concatenated in name order B then A, point i of a
  // file of N at offset + i · 0.1 / N.
  test::TempDir tmp("published_rule");
  const fs::path d = tmp.path();
  const int64_t f0 = kEpochNs, f1 = kEpochNs + 100000000;
  for (int64_t f : {f0, f1}) fs::create_directories(d / "pcd" / Name(f));
  WriteXyzPcd(d / "pcd" / Name(f0) / (std::to_string(f0 + 2000000) + ".pcd"), {Vec3(10, 0, 0), Vec3(10, 1, 0), Vec3(10, 2, 0), Vec3(10, 3, 0)});
  WriteXyzPcd(d / "pcd" / Name(f0) / (std::to_string(f0) + ".pcd"), {Vec3(5, 0, 0), Vec3(5, 1, 0)});
  WriteXyzPcd(d / "pcd" / Name(f1) / (std::to_string(f1) + ".pcd"), {Vec3(5, 0, 0)});
  test::WriteText(d / "global_pose.yaml", Name(f0) + ": " + Matrix16(Iso3::Identity()) + "\n" + Name(f1) + ": " +
                                              Matrix16(MakePose(Vec3(1, 0, 0), Mat3::Identity())) + "\n");
  CameraIntrinsics K{320, 120, 200, 200, 160, 60};
  Iso3 T_C_L = Iso3::Identity();
  T_C_L.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  test::WriteText(d / "config.yaml", Config(T_C_L, Iso3::Identity(), K));
  ASSERT_TRUE(io::IsPublishedLayout(d.string()));
  auto src = io::OpenPublishedLayout(d.string());
  ASSERT_EQ(src->size(), 2u);
  EXPECT_NEAR(src->frame_rate_hz(), 10, 1e-9);
  EXPECT_EQ(src->time_origin_ns(), f0);
  const io::SourceFrame s = src->Load(0, false);
  ASSERT_EQ(s.cloud.size(), 6u);
  const double expect[6] = {0, 0.05, 0.002, 0.002 + 0.025, 0.002 + 0.05, 0.002 + 0.075};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s.cloud.t[i], expect[i], 1e-12) << i;
  EXPECT_EQ(s.cloud.xyz[0].x(), 5);
  EXPECT_EQ(s.cloud.xyz[2].x(), 10);
  // The last frame ends a period after the last pose: the stream is extended at its velocity.
  EXPECT_TRUE(src->poses().Covers(0.0, 0.2));
  EXPECT_NEAR(src->poses().At(0.2).translation().x(), 2.0, 1e-9);
  EXPECT_FALSE(src->rig().camera.has_value());   // no rgb_img/: lidar only
}

// A simulated drive written in the published layout.
TEST(PublishedLayout, SimulatedDriveIsReadAndRun) {
  test::TempDir tmp("published_run");
  test::WriteText(tmp / "s.yaml",
                  "name: published\nseed: 4\nduration_s: 1.2\n"
                  "camera: {width: 480, height: 180, fx: 306, fy: 305, cx: 257, cy: 91, noise_std: 2.0,\n"
                  "         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}\n"
                  "objects:\n"
                  "  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, -6, 0], yaw_deg: 90}, speed_mps: 8}\n"
                  "  - {id: 2, class: car, size: [4.6, 1.85, 1.5], start: {xyz: [35, 3, 0], yaw_deg: 180}, speed_mps: 6}\n");
  const fs::path ds = tmp / "ds", d = tmp / "published";
  ASSERT_EQ(std::system((std::string(LIDVEL_BINARY) + " -q simulate " + (tmp / "s.yaml").string() + " -o " + ds.string() + " > " +
                         (tmp / "log").string() + " 2>&1").c_str()),
            0);
  const io::Dataset data = io::Dataset::Open(ds);
  const io::DatasetInfo& info = data.info();
  fs::create_directories(d / "pcd");
  fs::create_directories(d / "rgb_img");
  fs::create_directories(d / "detection_3d");
  fs::create_directories(d / "detection_2d");
  test::WriteText(d / "config.yaml", Config(info.T_B_C.inverse() * info.T_B_L, info.T_B_L, *info.camera));
  std::string poses;
  for (size_t k = 0; k < data.frames().size(); ++k) {
    const io::FrameRecord& f = data.frames()[k];
    const int64_t t0 = kEpochNs + std::llround(f.t0 * 1e9);
    const fs::path folder = d / "pcd" / Name(t0);
    fs::create_directories(folder);
    const PointCloud c = data.LoadCloud(k);
    // Two lidars, as a hub's lidars are: each sees its own part of the field (here the left and
    // the right half) over the whole frame; each file named by its first point's time.
    for (int part = 0; part < 2; ++part) {
      std::vector<Vec3> pts;
      double t_first = -1;
      for (size_t i = 0; i < c.size(); ++i)
        if ((c.xyz[i].y() >= 0) == (part == 0)) {
          if (t_first < 0) t_first = c.t[i];
          pts.push_back(c.xyz[i]);
        }
      WriteXyzPcd(folder / (std::to_string(t0 + std::llround(t_first * 1e9)) + ".pcd"), pts);
    }
    poses += Name(t0) + ": " + Matrix16(data.poses().At(f.t0)) + "\n";
    fs::copy_file(ds / f.image, d / "rgb_img" / (Name(t0, '.') + ".png"));
    // The file detector's boxes: the truth at mid-frame, as corners in the lidar frame.
    const double t_mid = 0.5 * (f.t0 + f.t1);
    const Iso3 T_L_W = (data.poses().At(t_mid) * info.T_B_L).inverse();
    std::vector<detect::CornerBox> boxes;
    std::vector<detect::Box2D> boxes_2d;
    for (int id : {1, 2}) {
      const ObjectState* best = nullptr;
      for (const ObjectState& o : data.gt_objects())
        if (o.id == id && (!best || std::abs(o.t - t_mid) < std::abs(best->t - t_mid))) best = &o;
      Box3 b = best->box;
      b.bottom_center += (t_mid - best->t) * best->velocity;
      detect::CornerBox cb;
      cb.cls = "car";
      const auto corners = b.Corners();
      for (int i = 0; i < 8; ++i) cb.corners[static_cast<size_t>(i)] = T_L_W * corners[static_cast<size_t>(i)];
      boxes.push_back(cb);
    }
    test::WriteText(d / "detection_3d" / (Name(t0) + ".yaml"), io::Detection3dYaml(boxes));
    // A 2D file as the published ones are: ob_num one more than the objects it holds.
    test::WriteText(d / "detection_2d" / (Name(t0, '.') + ".yaml"),
                    "ob_num: 2\nob1: {object_name: car, confidence_score: 0.9, bbox_x1: 10, bbox_x2: 50, bbox_y1: 20, bbox_y2: 60}\n");
  }
  test::WriteText(d / "global_pose.yaml", poses);
  const fs::path run = tmp / "run";
  const std::string cmd = std::string(LIDVEL_BINARY) + " -q run " + d.string() + " -o " + run.string() +
                          " --method lidar --detector file > " + (tmp / "log").string() + " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << test::ReadText(tmp / "log");
  const nlohmann::json j = nlohmann::json::parse(test::ReadText(run / "run.json"));
  EXPECT_EQ(j["input"]["kind"], "published_layout");
  EXPECT_NE(j["input"]["point_time"]["warning"].get<std::string>().find("approximation"), std::string::npos);
  EXPECT_EQ(j["frames"]["processed"], data.frames().size()) << j["skipped"].dump();
  EXPECT_EQ(j["input"]["detections"]["frames_3d"], data.frames().size());
  EXPECT_EQ(j["input"]["detections"]["frames_2d"], data.frames().size());   // ob_num one too many is accepted
  EXPECT_EQ(j["input"]["detections"]["bad_frames"], 0);
  // Both cars tracked to the last frame at about their speed. The uniform-time approximation
  // misplaces a point in time by the gaps of the scan (shots with no return), up to a few ms over
  // a frame here; the speed must stay within 1 m/s (an 8 m/s car misplaced by 12 ms in 100 ms).
  std::istringstream in(test::ReadText(run / "tracks.csv"));
  std::string line;
  std::getline(in, line);
  std::map<int, double> last_speed;
  while (std::getline(in, line)) {
    std::vector<std::string> c;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) c.push_back(x);
    last_speed[std::stoi(c[2])] = std::hypot(std::stod(c[11]), std::stod(c[12]));
  }
  ASSERT_EQ(last_speed.size(), 2u);
  std::vector<double> speeds;
  for (const auto& [id, s] : last_speed) speeds.push_back(s);
  std::sort(speeds.begin(), speeds.end());
  EXPECT_NEAR(speeds[0], 6, 1.0);
  EXPECT_NEAR(speeds[1], 8, 1.0);
}

}  // namespace
