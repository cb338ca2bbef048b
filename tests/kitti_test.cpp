// KITTI raw drives and rotating lidars (SPEC §9, docs/kitti.md): the readers' formulas against
// hand-solved cases, then a KITTI-layout drive written by tests/data/write_kitti.py (numpy only)
// from a simulated HDL-64 drive, run like the dataset it came from.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "common/error.hpp"
#include "detect/file_detector.hpp"
#include "io/dataset.hpp"
#include "io/eval_run.hpp"
#include "io/kitti_raw.hpp"
#include "io/suite.hpp"
#include "test_util.hpp"
#include "velocity/scan_window.hpp"

namespace fs = std::filesystem;
using namespace lidvel;

namespace {

TEST(KittiTime, ParsesNanosecondsAsUtc) {
  int64_t ns = 0;
  // timegm(2011-09-26 13:02:25) = 1317042145 (calendar.timegm).
  ASSERT_TRUE(io::ParseKittiTime("2011-09-26 13:02:25.964389445", &ns));
  EXPECT_EQ(ns, 1317042145964389445LL);
  ASSERT_TRUE(io::ParseKittiTime("2011-09-26 13:02:25.5", &ns));
  EXPECT_EQ(ns, 1317042145500000000LL);
  ASSERT_TRUE(io::ParseKittiTime("2011-09-26 13:02:25", &ns));
  EXPECT_EQ(ns, 1317042145000000000LL);
  for (const char* bad : {"", "2011-09-26", "2011-13-26 13:02:25.1", "2011-09-26 13:02:25.", "2011-09-26 13:02:25.12x",
                          "hello world"})
    EXPECT_FALSE(io::ParseKittiTime(bad, &ns)) << bad;
}

TEST(KittiOxts, DevkitMercatorPosesHandSolved) {
  // Record 0 at lat 0, lon 0: identity. Record 1 at lon 0.001°, alt 2 m, yaw 90°: the devkit's
  // t = (s · lon · π · r / 180, s · r · ln tan((90 + lat) π / 360), alt) with s = cos(0) = 1 and
  // r = 6378137 m gives x = 111.31949079327357 m, y = 0.
  io::OxtsRecord a, b;
  b.lon = 1e-3;
  b.alt = 2;
  b.yaw = M_PI / 2;
  const std::vector<Iso3> T = io::OxtsToPoses({a, b});
  ASSERT_EQ(T.size(), 2u);
  EXPECT_LT((T[0].matrix() - Mat4::Identity()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_NEAR(T[1].translation().x(), 111.31949079327357, 1e-9);
  EXPECT_NEAR(T[1].translation().y(), 0, 1e-9);
  EXPECT_NEAR(T[1].translation().z(), 2, 1e-12);
  EXPECT_NEAR(YawOf(T[1].linear()), M_PI / 2, 1e-12);
  // At lat₀ = 60° the scale is cos 60° = 1/2: the same longitude step is half as long, and the
  // first record's rotation (roll 0.1) is removed from the second's.
  io::OxtsRecord c, d;
  c.lat = d.lat = 60;
  c.roll = d.roll = 0.1;
  d.lon = 1e-3;
  const std::vector<Iso3> U = io::OxtsToPoses({c, d});
  const Vec3 expect = Eigen::AngleAxisd(-0.1, Vec3::UnitX()) * Vec3(0.5 * 111.31949079327357, 0, 0);
  EXPECT_LT((U[1].translation() - expect).norm(), 1e-8);
  EXPECT_LT((U[1].linear() - Mat3::Identity()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(KittiOxts, ThirtyFieldsOrANamedError) {
  std::string line;
  for (int i = 0; i < 30; ++i) line += (i == 0 ? "49.0" : i == 8 ? "4.5" : i == 22 ? "0.25" : "0") + std::string(" ");
  const io::OxtsRecord r = io::ParseOxts(line, "x.txt");
  EXPECT_EQ(r.lat, 49.0);
  EXPECT_EQ(r.v_body.x(), 4.5);
  EXPECT_EQ(r.w_body.z(), 0.25);
  EXPECT_THROW(io::ParseOxts("1 2 3", "x.txt"), InputError);
  EXPECT_THROW(io::ParseOxts(line + "nan", "x.txt"), InputError);
}

// KITTI's velodyne → camera-0 rotation without the small calibration terms: camera x = −velo y,
// camera y = −velo z, camera z = velo x.
Iso3 VeloFromRect() {
  Iso3 T_rect_velo = Iso3::Identity();
  T_rect_velo.linear() << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  return T_rect_velo.inverse();
}

TEST(KittiLabels, RowBecomesTheHandComputedBox) {
  // Bottom centre (2, 1.6, 10) in camera coordinates is velodyne (10, −2, −1.6); rotation_y 0 puts
  // the length along camera x, velodyne −y: yaw −90°.
  const std::string text =
      "0 1 Car 0 0 -1.57 100 120 200 220 1.5 1.8 4.5 2.0 1.6 10.0 0.0\n"
      "0 -1 DontCare -1 -1 -10 5 5 20 20 -1000 -1000 -1000 -1000 -1000 -1000 -10\n"
      "1 2 Pedestrian 0 0 0 0 0 0 0 1.7 0.6 0.8 -1.0 1.6 7.0 1.5708\n"
      "2 3 Car 0 0 0 x 0 0 0 1.5 1.8 4.5 0 0 0 0\n";
  const io::KittiLabels l = io::ParseKittiTrackingLabels(text, "label.txt", VeloFromRect());
  ASSERT_EQ(l.boxes.at(0).size(), 1u);   // DontCare left out
  const Box3 b = detect::BoxFromCorners(l.boxes.at(0)[0].corners);
  EXPECT_LT((b.bottom_center - Vec3(10, -2, -1.6)).norm(), 1e-9);
  EXPECT_NEAR(WrapAngle(b.yaw + M_PI / 2), 0, 1e-9);   // the label's heading, not its reverse
  EXPECT_NEAR(b.l, 4.5, 1e-9);
  EXPECT_NEAR(b.w, 1.8, 1e-9);
  EXPECT_NEAR(b.h, 1.5, 1e-9);
  EXPECT_EQ(l.boxes.at(0)[0].cls, "car");
  ASSERT_EQ(l.boxes_2d.at(0).size(), 1u);
  EXPECT_EQ(l.boxes_2d.at(0)[0].x1, 100);
  EXPECT_EQ(l.boxes_2d.at(0)[0].y2, 220);
  // A pedestrian with no 2D box (zeros): its 3D box only.
  EXPECT_EQ(l.boxes.at(1)[0].cls, "pedestrian");
  EXPECT_EQ(l.boxes_2d.count(1), 0u);
  // A row that does not parse costs its frame.
  EXPECT_EQ(l.boxes.count(2), 0u);
  ASSERT_EQ(l.bad_frames.count(2), 1u);
  EXPECT_NE(l.bad_frames.at(2).find("line 4"), std::string::npos);
  EXPECT_THROW(io::ParseKittiTrackingLabels("x 1 Car\n", "label.txt", VeloFromRect()), InputError);
}

TEST(KittiPointTime, AzimuthToTimeBothSpins) {
  // A turn from 0 to 0.1 s facing forward at 0.05 s: clockwise from behind, the left side (+y) is
  // seen a quarter turn in, the right side (−y) three quarters in.
  const std::vector<Vec3> p = {Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, -1, 0), Vec3(-1, 1e-9, 0), Vec3(-1, -1e-9, 0)};
  const std::vector<double> cw = io::KittiPointTimes(p, 0, 0.05, 0.1, true);
  EXPECT_NEAR(cw[0], 0.05, 1e-12);
  EXPECT_NEAR(cw[1], 0.025, 1e-12);
  EXPECT_NEAR(cw[2], 0.075, 1e-12);
  EXPECT_NEAR(cw[3], 0.0, 1e-8);    // just left of behind: the turn's start ...
  EXPECT_NEAR(cw[4], 0.1, 1e-8);    // ... just right of it: its end
  const std::vector<double> ccw = io::KittiPointTimes(p, 0, 0.05, 0.1, false);
  EXPECT_NEAR(ccw[1], 0.075, 1e-12);
  EXPECT_NEAR(ccw[2], 0.025, 1e-12);
  // A forward time off the middle moves the seam: forward at 0.04 s of 0.1 s.
  EXPECT_NEAR(io::KittiPointTimes({Vec3(1, 0, 0)}, 0, 0.04, 0.1, true)[0], 0.04, 1e-12);
}

TEST(KittiPointTime, SpinDirectionFromTheFileOrder) {
  std::vector<Vec3> ring;
  for (int i = 0; i < 2000; ++i) {
    const double az = M_PI - 2 * M_PI * i / 2000.0;   // falling azimuth: clockwise
    ring.emplace_back(10 * std::cos(az), 10 * std::sin(az), 0);
  }
  long steps = 0, agreeing = 0;
  EXPECT_TRUE(io::SpinsClockwise(ring, &steps, &agreeing));
  EXPECT_EQ(steps, 1999);
  EXPECT_EQ(agreeing, 1999);
  std::reverse(ring.begin(), ring.end());
  EXPECT_FALSE(io::SpinsClockwise(ring));
}

TEST(ScanWindowTest, RotatingOrOscillatingFromOneFrame) {
  PointCloud rotating, oscillating;
  for (int i = 0; i < 20000; ++i) {
    const double u = i / 20000.0, az = M_PI - 2 * M_PI * u;
    rotating.push_back(Vec3(10 * std::cos(az), 10 * std::sin(az), 0), 0, 0.1 * u, 0);
    // 16 sweeps back and forth over ±40° within the frame.
    const double sweep = std::asin(std::sin(2 * M_PI * 8 * u)) / (M_PI / 2) * 40 * M_PI / 180;
    oscillating.push_back(Vec3(10 * std::cos(sweep), 10 * std::sin(sweep), 0), 0, 0.1 * u, 0);
  }
  EXPECT_TRUE(velocity::LooksRotating(rotating, 0.1));
  EXPECT_FALSE(velocity::LooksRotating(oscillating, 0.1));
  EXPECT_FALSE(velocity::LooksRotating(PointCloud(), 0.1));
}

TEST(ScanWindowTest, KeepsTheLastFramesAndDropsStaleOnes) {
  velocity::ScanWindow w;
  for (int k = 0; k < 4; ++k) w.Push({0.1 * k, {Vec3(k, 0, 0)}, {0.01}}, 3);
  EXPECT_EQ(w.size(), 2u);   // N − 1 = 2 past frames: those of t0 = 0.2 and 0.3
  std::vector<Vec3> P;
  std::vector<double> dt;
  EXPECT_EQ(w.AppendTo(0.4, 0.25, P, dt), 2);
  ASSERT_EQ(P.size(), 2u);
  EXPECT_EQ(P[0].x(), 2);
  EXPECT_NEAR(dt[0], 0.2 - 0.4 + 0.01, 1e-12);
  EXPECT_NEAR(dt[1], 0.3 - 0.4 + 0.01, 1e-12);
  // After a gap only what started within the age bound joins.
  P.clear();
  dt.clear();
  EXPECT_EQ(w.AppendTo(0.5, 0.25, P, dt), 1);
  EXPECT_EQ(P[0].x(), 3);
}

// --- a simulated HDL-64 drive as a KITTI raw drive --------------------------------------------

struct Result {
  int code;
  std::string output;
};

Result Shell(const std::string& cmd, const fs::path& log) {
  const int rc = std::system(("timeout -s KILL 300 " + cmd + " > " + log.string() + " 2>&1").c_str());
  return {WIFEXITED(rc) ? WEXITSTATUS(rc) : 255, test::ReadText(log)};
}
Result Lidvel(const std::string& args, const fs::path& log) { return Shell(std::string(LIDVEL_BINARY) + " -q " + args, log); }

std::vector<std::vector<std::string>> CsvRows(const fs::path& p) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(test::ReadText(p));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream ls(line);
    for (std::string c; std::getline(ls, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

// The seam drive of scenarios/rotating, shortened, with a noise-free INS so that the dataset run
// and the KITTI run (whose OXTS is written from the truth at 10 Hz) see the same ego-motion.
class KittiDrive : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir("kitti");
    std::string s = test::ReadText(test::SourceDir() + "/scenarios/rotating/seam_crossing.yaml");
    s.replace(s.find("duration_s: 4.0"), 15, "duration_s: 1.6");
    s.replace(s.find("position_noise_m: 0.01, rotation_noise_deg: 0.02"), 48, "position_noise_m: 0, rotation_noise_deg: 0");
    test::WriteText(*tmp_ / "s.yaml", s);
    test::WriteText(*tmp_ / "exact.yaml", "oracle: {center_sigma_m: 0, size_sigma_m: 0, heading_sigma_deg: 0}\n");
    ASSERT_EQ(Lidvel("simulate " + (*tmp_ / "s.yaml").string() + " -o " + ds().string(), *tmp_ / "log").code, 0);
    const Result w = Shell(std::string(LIDVEL_PYTHON) + " " + test::SourceDir() + "/tests/data/write_kitti.py " + ds().string() + " " +
                               (*tmp_ / "kitti").string(),
                           *tmp_ / "log");
    ASSERT_EQ(w.code, 0) << w.output;
  }
  static void TearDownTestSuite() {
    delete tmp_;
    tmp_ = nullptr;
  }
  static fs::path ds() { return *tmp_ / "ds"; }
  static fs::path drive() { return *tmp_ / "kitti" / "2011_09_26" / "2011_09_26_drive_0001_sync"; }
  static test::TempDir* tmp_;
};
test::TempDir* KittiDrive::tmp_ = nullptr;

TEST_F(KittiDrive, RunMatchesTheDatasetRun) {
  // The dataset run with the exact oracle boxes, the KITTI run with the labels written from the
  // same truth: equal inputs but for the point times (from the azimuth: ≤ one column's firing,
  // 1/(10 Hz · 2083) = 48 µs, plus the 0.05° angle noise, 14 µs — ≤ 0.6 mm at 10 m/s), the poses
  // (10 Hz OXTS against the 100 Hz INS, exact for this straight drive) and the world origin (the
  // body at the first OXTS sample, 0.05 s · 4 m/s = 0.2 m ahead). Such perturbations can flip the
  // estimators' discrete choices, each flip moving an estimate within its own uncertainty: the same
  // tracks in the same frames, each velocity axis within its σ, positions within the range noise
  // (2 cm) plus a frame period times that σ.
  const fs::path a = *tmp_ / "run_ds", b = *tmp_ / "run_kitti";
  ASSERT_EQ(Lidvel("run " + ds().string() + " -o " + a.string() + " --method fusion --config " + (*tmp_ / "exact.yaml").string(),
                   *tmp_ / "log").code, 0);
  const Result r = Lidvel("run " + drive().string() + " -o " + b.string() + " --method fusion --detector file", *tmp_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  const auto ra = CsvRows(a / "tracks.csv"), rb = CsvRows(b / "tracks.csv");
  ASSERT_EQ(ra.size(), rb.size());
  ASSERT_GT(ra.size(), 20u);
  const double shift_x = 0.2, period = 0.1;
  for (size_t i = 1; i < ra.size(); ++i) {
    SCOPED_TRACE("row " + std::to_string(i));
    EXPECT_EQ(ra[i][0], rb[i][0]);
    EXPECT_EQ(ra[i][2], rb[i][2]);
    EXPECT_EQ(ra[i][3], rb[i][3]);
    // t: KITTI's absolute epoch time (2011-09-26 13:00:00 UTC = 1317042000 s) with ns digits.
    const size_t dot = rb[i][1].find('.');
    ASSERT_EQ(dot, 10u) << rb[i][1];
    EXPECT_NEAR(static_cast<double>(std::stol(rb[i][1].substr(0, dot)) - 1317042000L) + std::stod("0" + rb[i][1].substr(dot)),
                std::stod(ra[i][1]), 1e-9);
    const int var_column[3] = {14, 17, 19};
    double sigma_max = 0;
    for (int k = 0; k < 3; ++k) {
      const double sigma = std::sqrt(std::stod(ra[i][var_column[k]]));
      sigma_max = std::max(sigma_max, sigma);
      EXPECT_NEAR(std::stod(ra[i][11 + k]), std::stod(rb[i][11 + k]), sigma) << ra[0][11 + k];
    }
    EXPECT_NEAR(std::stod(ra[i][4]), std::stod(rb[i][4]) + shift_x, 0.02 + period * sigma_max);
    EXPECT_NEAR(std::stod(ra[i][5]), std::stod(rb[i][5]), 0.02 + period * sigma_max);
  }
  const nlohmann::json j = nlohmann::json::parse(test::ReadText(b / "run.json"));
  EXPECT_EQ(j["input"]["kind"], "kitti_raw");
  EXPECT_EQ(j["input"]["point_time"]["spin"], "clockwise");   // the simulator's HDL-64 spins clockwise
  EXPECT_EQ(j["lidar_window_frames"], 3);                     // rotating: told from the first frame
  EXPECT_TRUE(j["input"]["camera"].get<bool>());
  EXPECT_GT(j["camera"].value("camera_used", 0), 0);               // the images and calibration reached the camera stage
}

TEST_F(KittiDrive, CarAcrossTheScanSeamIsCorrectedWhole) {
  // Car 1 crosses behind the ego, where each turn starts and ends: in a frame where its points lie
  // at both ends of the turn, the raw cloud holds two copies 100 ms apart (0.9 m at 9 m/s). The
  // corrected points must lie where the truth puts them: the mean point error within what the
  // velocity's own 3σ allows over the frame (3σ · 0.1 s) plus the 2 cm range noise's share, and a
  // small fraction of the raw error.
  const fs::path run = *tmp_ / "run_seam";
  ASSERT_EQ(Lidvel("run " + ds().string() + " -o " + run.string() + " --method lidar --config " + (*tmp_ / "exact.yaml").string(),
                   *tmp_ / "log").code, 0);
  const io::Dataset data = io::Dataset::Open(ds());
  std::set<int> seam_frames;
  for (size_t k = 0; k < data.frames().size(); ++k) {
    const PointCloud c = data.LoadCloud(k);
    const std::vector<int32_t> labels = data.LoadLabels(k);
    bool early = false, late = false;
    for (size_t i = 0; i < c.size(); ++i)
      if (labels[i] == 1) {
        early |= c.t[i] < 0.02;
        late |= c.t[i] > 0.08;
      }
    if (early && late) seam_frames.insert(data.frames()[k].frame);
  }
  ASSERT_GE(seam_frames.size(), 3u) << "the scenario must put car 1 across the seam";
  const io::RunEvaluation ev = io::EvaluateRun(ds(), run);
  int checked = 0;
  for (const eval::ObjectFrameRecord& rec : ev.records) {
    if (rec.gt_id != 1 || !seam_frames.count(rec.frame) || rec.track_id < 0) continue;
    SCOPED_TRACE("frame " + std::to_string(rec.frame));
    const double sigma = std::sqrt(rec.covariance.trace());
    EXPECT_LT(rec.mpe, 3 * sigma * 0.1 + 0.01);
    EXPECT_LT(rec.mpe, 0.1 * rec.mpe_raw) << "raw " << rec.mpe_raw;
    std::printf("seam frame %d: MPE %.4f m, raw %.4f m, sigma %.3f m/s\n", rec.frame, rec.mpe, rec.mpe_raw, sigma);
    ++checked;
  }
  EXPECT_GE(checked, 2);
}

TEST_F(KittiDrive, BadDriveFilesAreNamedSkippedOrRefused) {
  const fs::path bad = *tmp_ / "bad";
  fs::copy(*tmp_ / "kitti", bad, fs::copy_options::recursive);
  const fs::path d = bad / "2011_09_26" / "2011_09_26_drive_0001_sync";
  // A truncated velodyne file costs its frame, named in run.json.
  fs::resize_file(d / "velodyne_points" / "data" / "0000000003.bin", 1000 * 16 + 7);
  // An OXTS record with 29 numbers is skipped, the poses interpolate across it.
  test::WriteText(d / "oxts" / "data" / "0000000005.txt", "49.0 8.4 112 0 0 0 0 0 4 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0\n");
  Result r = Lidvel("run " + d.string() + " -o " + (*tmp_ / "bad_run").string() + " --method lidar --detector cluster", *tmp_ / "log");
  ASSERT_EQ(r.code, 0) << r.output;
  const nlohmann::json j = nlohmann::json::parse(test::ReadText(*tmp_ / "bad_run" / "run.json"));
  ASSERT_EQ(j["skipped"].size(), 1u);
  EXPECT_EQ(j["skipped"][0]["frame"], 3);
  EXPECT_NE(j["skipped"][0]["error"].get<std::string>().find("0000000003.bin"), std::string::npos);
  EXPECT_EQ(j["input"]["oxts"]["skipped"], 1);
  // The oracle needs ground truth: refused, exit 1, no output.
  r = Lidvel("run " + d.string() + " -o " + (*tmp_ / "bad_oracle").string() + " --detector oracle", *tmp_ / "log");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("ground truth"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(*tmp_ / "bad_oracle"));
  // A timestamp file one line short, a missing calibration file: refused naming the file.
  std::string ts = test::ReadText(d / "velodyne_points" / "timestamps_end.txt");
  test::WriteText(d / "velodyne_points" / "timestamps_end.txt", ts.substr(0, ts.rfind('\n', ts.size() - 2) + 1));
  r = Lidvel("run " + d.string() + " -o " + (*tmp_ / "bad_ts").string() + " --detector cluster", *tmp_ / "log");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("timestamps_end.txt"), std::string::npos) << r.output;
  test::WriteText(d / "velodyne_points" / "timestamps_end.txt", ts);
  fs::remove(bad / "2011_09_26" / "calib_imu_to_velo.txt");
  r = Lidvel("run " + d.string() + " -o " + (*tmp_ / "bad_calib").string() + " --detector cluster", *tmp_ / "log");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.output.find("calib_imu_to_velo.txt"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(*tmp_ / "bad_calib"));
}

}  // namespace

namespace {

TEST(RotatingSuite, BuiltInSetIsTheHdl64DrivesAndNotInTheLibrary) {
  const std::vector<sim::Scenario> rot = io::ResolveSuite("rotating");
  ASSERT_EQ(rot.size(), 3u);
  for (const sim::Scenario& s : rot) EXPECT_EQ(s.lidar.model, "velodyne_hdl64") << s.name;
  for (const sim::Scenario& s : io::ResolveSuite("library")) EXPECT_NE(s.lidar.model, "velodyne_hdl64") << s.name;
}

}  // namespace

namespace {

TEST(KeepPoint, IndexMapsKeptPointsBackOnceOneIsDropped) {
  // Five input points; each case keeps a subset, the index must give each kept point's position.
  auto keep = [](const std::vector<uint32_t>& kept) {
    PointCloud c;
    std::vector<uint32_t> index;
    for (uint32_t i : kept) io::KeepPoint(c, index, i, Vec3(i, 0, 0), 0, 0, 0);
    EXPECT_EQ(c.size(), kept.size());
    return index;
  };
  EXPECT_TRUE(keep({0, 1, 2, 3, 4}).empty());                        // nothing dropped: positions are the order
  EXPECT_TRUE(keep({0, 1, 2}).empty());                              // only the tail dropped: still the order
  EXPECT_EQ(keep({1, 2, 4}), (std::vector<uint32_t>{1, 2, 4}));      // the first point dropped
  EXPECT_EQ(keep({0, 1, 3, 4}), (std::vector<uint32_t>{0, 1, 3, 4})); // one in the middle
}

}  // namespace
