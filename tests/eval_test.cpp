// The evaluation's figures on hand-solved cases: NEES, the velocity error's radial and tangential
// parts, the Chamfer distance (CDE), the integrated distance error and MOTA.
#include <gtest/gtest.h>

#include <cmath>
#include <fmt/format.h>
#include <fmt/ranges.h>
#include <map>
#include <sstream>

#include "eval/crispness.hpp"
#include "eval/metrics.hpp"
#include "geometry/trajectories.hpp"
#include "io/dataset.hpp"
#include "io/eval_run.hpp"
#include "io/generate.hpp"
#include "io/pcd.hpp"
#include "io/run_dataset.hpp"
#include "io/scenario_yaml.hpp"
#include "test_util.hpp"

using namespace lidvel;
using namespace lidvel::eval;
namespace fs = std::filesystem;

TEST(Metrics, NeesAndTheErrorsPartsOnAHandSolvedRecord) {
  // Error (0.3, 0.4, 0) against covariance diag(0.01, 0.04, 1): NEES = 9 + 4 = 13; radial along x
  // 0.3, tangential 0.4.
  ObjectFrameRecord r;
  r.v_est = Vec3(10.3, 0.4, 0);
  r.v_gt = Vec3(10, 0, 0);
  r.radial = Vec3::UnitX();
  r.covariance = Eigen::Vector3d(0.01, 0.04, 1).asDiagonal();
  EXPECT_NEAR(r.nees(), 13.0, 1e-12);
  EXPECT_NEAR(r.radial_error(), 0.3, 1e-12);
  EXPECT_NEAR(r.tangential_error(), 0.4, 1e-12);
  // A second record with error (0, 0, 1.2), unit covariance; the summary's RMSE is √((0.25 +
  // 1.44)/2), its NEES the mean 7.22, its MPE the mean of the records' MPEs.
  ObjectFrameRecord s = r;
  s.v_est = Vec3(10, 0, 1.2);
  s.covariance = Mat3::Identity();
  r.mpe = 0.01;
  s.mpe = 0.03;
  const Summary sum = Summarize({r, s});
  EXPECT_EQ(sum.n, 2);
  EXPECT_NEAR(sum.v_rmse, std::sqrt((0.25 + 1.44) / 2), 1e-12);
  EXPECT_NEAR(sum.v_rmse_radial, std::sqrt(0.09 / 2), 1e-12);
  EXPECT_NEAR(sum.nees, (13.0 + 1.44) / 2, 1e-12);
  EXPECT_NEAR(sum.mpe, 0.02, 1e-12);
}

TEST(Metrics, ChamferOfAShiftedCloudIsTheShift) {
  // Two parallel grids 1 m apart point for point, spacing 5 m: every nearest neighbour is the
  // partner 0.03 m away, both ways.
  std::vector<Vec3> a, b;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      a.emplace_back(5.0 * i, 5.0 * j, 0);
      b.emplace_back(5.0 * i, 5.0 * j, 0.03);
    }
  EXPECT_NEAR(Chamfer(a, b), 0.03, 1e-12);
  // One extra point of b 2.03 m above its nearest in a: b's mean becomes (25·0.03 + 2.03)/26, a's stays.
  b.emplace_back(0, 0, 2.03);
  EXPECT_NEAR(Chamfer(a, b), 0.5 * (0.03 + (25 * 0.03 + 2.03) / 26), 1e-12);
}

TEST(Metrics, IntegratedDistanceErrorAndMota) {
  ObjectSummary o;
  o.distance_est_m = 9.5;
  o.distance_gt_m = 10.0;
  EXPECT_NEAR(o.integrated_distance_error(), 0.05, 1e-12);
  o.distance_gt_m = 0;
  EXPECT_EQ(o.integrated_distance_error(), 0.0);
  // 40 visible object-frames with 3 misses, 2 false positives and 1 switch: 1 − 6/40.
  TrackingCounts t;
  t.gt_object_frames = 40;
  t.misses = 3;
  t.false_positives = 2;
  t.id_switches = 1;
  EXPECT_NEAR(t.mota(), 1.0 - 6.0 / 40.0, 1e-12);
}

TEST(Eval, TheVelocityIsComparedWithTheTruthAtTheTimeItDescribes) {
  // A car accelerating at 5 m/s²: over a 100 ms frame its velocity changes by 0.5 m/s. The tracks'
  // velocity is the filter's at mid-frame; rewritten here to the truth at mid-frame, the
  // evaluation must find no error (compared with the truth at the frame start it would charge
  // a·T/2 = 0.25 m/s to a perfect estimate).
  test::TempDir tmp("eval_time");
  const char* yaml = R"(
name: accelerating
seed: 5
duration_s: 1.2
frame_rate_hz: 10
lidar: {model: livox_horizon}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [15, -6, 0], yaw_deg: 90}, speed_mps: 3, accel_mps2: 5}
)";
  const fs::path ds = tmp / "ds", out = tmp / "out";
  io::GenerateDataset(io::ParseScenario(yaml, "accelerating.yaml"), ds, {false, false});
  pipeline::PipelineOptions o;
  o.method = "none";
  io::RunSettings rs;
  rs.progress = false;
  io::RunDataset(ds, out, o, rs);
  const io::Dataset d = io::Dataset::Open(ds);
  const Trajectories truth(d.gt_objects());
  std::map<int, double> mid;
  for (const auto& f : d.frames()) mid[f.frame] = 0.5 * (f.t0 + f.t1);
  std::istringstream in(test::ReadText(out / "tracks.csv"));
  std::string line, text;
  std::getline(in, line);
  text = line + "\n";
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    const Vec3 v = truth.At(1, mid.at(std::stoi(f[0])))->velocity;
    for (int k = 0; k < 3; ++k) f[11 + k] = fmt::format("{:.17g}", v[k]);
    text += fmt::format("{}\n", fmt::join(f, ","));
  }
  test::WriteText(out / "tracks.csv", text);
  const io::RunEvaluation ev = io::EvaluateRun(ds, out);
  ASSERT_GT(ev.records.size(), 5u);
  for (const auto& r : ev.records) EXPECT_LT(r.error().norm(), 1e-6) << "frame " << r.frame;
}

TEST(TrackingCounts, DetectionFiguresSumAndDivide) {
  eval::TrackingCounts a, b;
  a.near_moving = 40, a.near_moving_found = 39, a.moving_claims = 50, a.moving_claims_false = 1, a.misses = 3;
  b.near_moving = 10, b.near_moving_found = 10, b.moving_claims = 5, b.moving_claims_false = 2, b.misses = 1;
  b.moving_claims_fragment = 2;
  a += b;
  EXPECT_EQ(a.near_moving, 50);
  EXPECT_EQ(a.moving_claims_false, 3);
  EXPECT_EQ(a.moving_claims_fragment, 2);
  EXPECT_EQ(a.misses, 4);
  EXPECT_DOUBLE_EQ(a.recall(), 49.0 / 50.0);
  EXPECT_DOUBLE_EQ(a.false_moving_fraction(), 3.0 / 55.0);
  EXPECT_EQ(eval::TrackingCounts{}.recall(), 0.0);   // nothing to find: 0, not NaN
  EXPECT_EQ(eval::TrackingCounts{}.false_moving_fraction(), 0.0);
}

// A track's age counts from its own first row in tracks.csv: a track re-born at frame 5 starts
// again from 0, and the warm-up scope (NearAfterWarmup) keeps a frame from the track's 4th on.
// From frame 5 a third of the car's returns is a second track's, reported moving: a false moving
// claim, and a fragment (its returns are a moving object's that the first track holds).
TEST(EvaluateRun, TrackAgeCountsFromTheTracksFirstRowAndFragmentsAreNamed) {
  const test::TempDir tmp("track_age");
  const char* yaml = R"(
name: reborn
seed: 7
duration_s: 1.0
frame_rate_hz: 10
lidar: {model: livox_horizon}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [15, -6, 0], yaw_deg: 90}, speed_mps: 3}
)";
  const fs::path ds = tmp.path() / "ds", out = tmp.path() / "out";
  io::GenerateDataset(io::ParseScenario(yaml, "reborn.yaml"), ds, {false, false});
  pipeline::PipelineOptions o;
  o.method = "none";
  io::RunSettings rs;
  rs.progress = false;
  io::RunDataset(ds, out, o, rs);
  // One track until frame 4, another from frame 5 on, and from frame 5 a fragment (id 11) reported
  // moving; the points' labels follow the ids.
  std::istringstream in(test::ReadText(out / "tracks.csv"));
  std::string line, text;
  std::getline(in, line);
  text = line + "\n";
  std::map<int, int> id_of_frame;
  int fragment_rows = 0;
  while (std::getline(in, line)) {
    const int frame = std::stoi(line.substr(0, line.find(',')));
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) f.push_back(c);
    ASSERT_EQ(id_of_frame.count(frame), 0u) << "one track a frame in this drive";
    ASSERT_EQ(f.size(), 29u);
    id_of_frame[frame] = std::stoi(f[2]);
    f[2] = frame < 5 ? "7" : "9";
    f[26] = "1";   // corrected: reported moving
    text += fmt::format("{}\n", fmt::join(f, ","));
    if (frame < 5) continue;
    f[2] = "11";
    text += fmt::format("{}\n", fmt::join(f, ","));
    ++fragment_rows;
  }
  test::WriteText(out / "tracks.csv", text);
  for (const auto& [frame, id] : id_of_frame) {
    const std::string pcd = (out / "clouds" / fmt::format("{:06d}.pcd", frame)).string();
    std::vector<io::PcdColumn> columns = io::ReadPcd(pcd);
    for (io::PcdColumn& c : columns) {
      if (c.name != "track") continue;
      int k = 0;
      for (double& l : c.values)
        if (l == id) l = frame < 5 ? 7 : (k++ % 3 == 2 ? 11 : 9);
    }
    io::WritePcd(pcd, columns);
  }
  const io::RunEvaluation ev = io::EvaluateRun(ds, out);
  ASSERT_GE(ev.records.size(), 8u);
  const int first = id_of_frame.begin()->first;
  const io::EvalOptions eo;
  int warm = 0;
  for (const auto& r : ev.records) {
    EXPECT_NE(r.track_id, 11) << "the fragment holds the fewer returns";
    EXPECT_EQ(r.track_age, r.frame < 5 ? r.frame - first : r.frame - 5) << "frame " << r.frame;
    EXPECT_EQ(io::NearAfterWarmup(r, eo), r.track_age >= 3) << "frame " << r.frame;   // all within 16 m
    warm += io::NearAfterWarmup(r, eo);
  }
  EXPECT_GT(warm, 0);
  ASSERT_GT(fragment_rows, 3);
  EXPECT_EQ(ev.tracking.moving_claims_false, fragment_rows);
  EXPECT_EQ(ev.tracking.moving_claims_fragment, fragment_rows);
  EXPECT_EQ(ev.tracking.moving_claims, static_cast<int>(id_of_frame.size()) + fragment_rows);
}
