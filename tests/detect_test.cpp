// The model-free detector's parts (issue 18): the simulator's kerbs and slopes, the zone ground
// model, the cluster boxed without its smear, and the detector end to end on a street with kerbs.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "common/error.hpp"
#include "common/rng.hpp"
#include "detect/cluster.hpp"
#include "detect/ground.hpp"
#include "io/eval_run.hpp"
#include "io/generate.hpp"
#include "io/run_dataset.hpp"
#include "io/scenario_yaml.hpp"
#include "sim/world.hpp"
#include "test_util.hpp"
#include "track/kalman.hpp"
#include "track/tracker.hpp"

using namespace lidvel;

namespace {

sim::Terrain Street() {
  sim::Terrain t;
  t.kerb_y_m[0] = -5.5, t.kerb_y_m[1] = 5.5;
  t.kerb_height_m = 0.15;
  t.slope_y_m[0] = -9, t.slope_y_m[1] = 9;
  t.slope_grade = 0.1;
  return t;
}

}  // namespace

TEST(Terrain, HeightProfileAcrossTheStreet) {
  const sim::Terrain t = Street();
  EXPECT_DOUBLE_EQ(t.HeightAt(0), 0);
  EXPECT_DOUBLE_EQ(t.HeightAt(6), 0.15);
  EXPECT_DOUBLE_EQ(t.HeightAt(-7), 0.15);
  EXPECT_NEAR(t.HeightAt(12), 0.45, 1e-12);
  EXPECT_NEAR(t.HeightAt(-11), 0.35, 1e-12);
  EXPECT_TRUE(sim::Terrain{}.flat());
  EXPECT_FALSE(t.flat());
}

// Rays from a sensor on the road, hand-solved: the road, the kerb's face, the pavement, the slope.
TEST(Terrain, RaysHitTheRoadTheKerbThePavementAndTheSlope) {
  sim::World w;
  w.terrain = Street();
  const sim::Snapshot snap = w.At(0);
  auto cast = [&](const Vec3& o, const Vec3& d) { return w.Cast(snap, o, d.normalized(), 200); };
  const Vec3 sensor(0, 0, 1.8);
  auto road = cast(sensor, Vec3(0, 1, -0.4));          // z = 0 at y = 4.5
  ASSERT_TRUE(road);
  EXPECT_NEAR(road->range, 4.5 * std::sqrt(1 + 0.16), 1e-9);
  EXPECT_NEAR(road->normal_world.z(), 1, 1e-12);
  auto face = cast(sensor, Vec3(0, 1, -0.31));         // past the kerb at y = 5.5, z = 0.095 on its face
  ASSERT_TRUE(face);
  EXPECT_NEAR(face->range, 5.5 * std::sqrt(1 + 0.31 * 0.31), 1e-9);
  EXPECT_NEAR(face->normal_world.y(), -1, 1e-12);
  auto pavement = cast(sensor, Vec3(0, 1, -0.25));     // z = 0.15 at y = 6.6
  ASSERT_TRUE(pavement);
  EXPECT_NEAR(pavement->range, 6.6 * std::sqrt(1 + 0.0625), 1e-9);
  auto slope = cast(sensor, Vec3(0, 1, 0));            // level: 0.15 + 0.1 (y − 9) = 1.8 at y = 25.5
  ASSERT_TRUE(slope);
  EXPECT_NEAR(slope->range, 25.5, 1e-9);
  EXPECT_NEAR(slope->normal_world.y(), -0.1 / std::sqrt(1.01), 1e-12);
  auto right = cast(sensor, Vec3(0, -1, 0));           // the other side, mirrored
  ASSERT_TRUE(right);
  EXPECT_NEAR(right->range, 25.5, 1e-9);
  // Every hit lies on the ground the truth measures distances to.
  for (const auto& [h, d] : {std::pair{road, Vec3(0, 1, -0.4)}, {face, Vec3(0, 1, -0.31)}, {pavement, Vec3(0, 1, -0.25)},
                             {slope, Vec3(0, 1, 0)}})
    EXPECT_LT(w.SurfaceDistance(snap, -1, sensor + h->range * d.normalized()), 1e-9);
}

// A street's ground sampled densely with 2 cm noise, a car standing on the road and its shadow:
// the single plane calls the embankments obstacles, the grid keeps them ground and the car not.
TEST(GroundModel, TheGridHoldsOnKerbsAndSlopesWhereOnePlaneFails) {
  const sim::Terrain t = Street();
  const CounterRng rng(5, 1);
  PointCloud cloud;
  std::vector<bool> on_car;
  uint64_t k = 0;
  auto in_shadow = [](double x, double y) { return x > 17.75 && std::abs(y + 1.8) < 0.9 * x / 17.75; };
  for (double x = 3; x <= 50; x += 0.4)
    for (double y = -20; y <= 20; y += 0.4, ++k) {
      if (in_shadow(x, y)) continue;
      cloud.xyz.emplace_back(x, y, t.HeightAt(y) + rng.Normal(k, 0) * 0.02);
      on_car.push_back(false);
    }
  for (double y = -2.7; y <= -0.9; y += 0.1)   // the car's rear face and roof, 20 m ahead on the road
    for (double z = 0.3; z <= 1.5; z += 0.1) {
      cloud.xyz.emplace_back(17.75, y, z);
      on_car.push_back(true);
    }
  for (double x = 17.75; x <= 22.25; x += 0.1)
    for (double y = -2.7; y <= -0.9; y += 0.1) {
      cloud.xyz.emplace_back(x, y, 1.5);
      on_car.push_back(true);
    }
  cloud.t.assign(cloud.xyz.size(), 0.0);
  const Vec3 sensor(0, 0, 1.8);
  const Eigen::Vector4d road(0, 0, 1, 0);
  const detect::GroundModel plane(road);
  const detect::GroundModel grid = detect::GroundModel::FitGrid(cloud, sensor, road, detect::GroundOptions{});
  EXPECT_GT(grid.cells_with_ground(), 1000);
  int plane_wrong = 0, grid_wrong = 0, ground_points = 0;
  double car_min = 1e9;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (on_car[i]) {
      car_min = std::min(car_min, grid.HeightAbove(cloud.xyz[i]));
      continue;
    }
    ++ground_points;
    plane_wrong += plane.HeightAbove(cloud.xyz[i]) > 0.25;   // the detector's ground threshold
    grid_wrong += grid.HeightAbove(cloud.xyz[i]) > 0.25;
  }
  EXPECT_GT(plane_wrong, ground_points / 5);   // beyond |y| ≈ 10 m the slopes rise past 0.25 m
  EXPECT_EQ(grid_wrong, 0);                    // 0.25 m is 12 σ of the noise
  // The car's lowest returns stand 0.3 m above the road; its cells take the road's ground from
  // beside it, at most max_grade · 0.9 m (the car's half-width) higher under its middle.
  EXPECT_GT(car_min, 0.3 - 0.15 * 0.9 - 0.06);
}

TEST(ClusterDetector, AClusterOnATrackIsBoxedAtMidFrame) {
  // A car at x = 10 + 5 (t − 0.05) in the frame: smeared over 0.5 m, carried back to one place.
  PointCloud cloud;
  for (int i = 0; i <= 10; ++i) {
    cloud.xyz.emplace_back(10 + 5 * (0.01 * i - 0.05), 0.1 * i, 0.5);
    cloud.t.push_back(0.01 * i);
  }
  cloud.xyz.emplace_back(30, 0, 0.5);   // a return far from every track
  cloud.t.push_back(0.1);
  detect::FrameContext f;
  f.predicted.push_back({Vec3(10, 0.5, 0), Vec3(5, 0, 0), 3.0});
  std::vector<size_t> car(11);
  for (size_t i = 0; i < car.size(); ++i) car[i] = i;
  const std::vector<Vec3> fixed = detect::DeskewedCluster(cloud, car, 0.05, f);
  for (size_t i = 0; i < fixed.size(); ++i) {
    EXPECT_NEAR(fixed[i].x(), 10, 1e-12);
    EXPECT_NEAR(fixed[i].y(), 0.1 * static_cast<double>(i), 1e-12);
  }
  const std::vector<Vec3> alone = detect::DeskewedCluster(cloud, {11}, 0.05, f);
  EXPECT_EQ(alone[0], Vec3(30, 0, 0.5));
}

namespace {

// scenarios/kerb_slope.yaml without its camera, 2.5 s: cars, a cyclist and a pedestrian moving
// among four parked cars, kerbs 15 cm high and embankments rising at 10 %. The pedestrian walks
// 1.2 m nearer the kerb than there, towards a parked car's end, which it reaches at this drive's
// end (kerb_slope's passes the car 15 cm from its side, and is one cluster with it meanwhile).
const char* kStreet = R"(
name: street
seed: 61
duration_s: 2.5
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, -1.8, 0], yaw_deg: 0}, speed_mps: 6}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [16, -1.8, 0], yaw_deg: 0}, speed_mps: 9}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [55, 1.8, 0], yaw_deg: 180}, speed_mps: 10}
  - {id: 3, class: cyclist, size: [1.8, 0.7, 1.7], start: {xyz: [12, -4.4, 0], yaw_deg: 0}, speed_mps: 4.5}
  - {id: 4, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [30, 7.0, 0.15], yaw_deg: 180}, speed_mps: 1.4}
  - {id: 5, class: car, size: [4.4, 1.8, 1.5], start: {xyz: [24, 6.8, 0.15], yaw_deg: 0}, speed_mps: 0}
  - {id: 6, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [40, -7.0, 0.15], yaw_deg: 180}, speed_mps: 0}
  - {id: 7, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [18, -7.2, 0.15], yaw_deg: 5}, speed_mps: 0}
  - {id: 8, class: car, size: [4.5, 1.8, 1.45], start: {xyz: [33, -4.4, 0], yaw_deg: 0}, speed_mps: 0}
static: {random_boxes: 16, area: [-10, 90, -40, 40]}
ground: {kerb_y_m: [-5.5, 5.5], kerb_height_m: 0.15, slope_y_m: [-9, 9], slope_grade: 0.1}
)";

io::RunEvaluation RunStreet(const test::TempDir& tmp, detect::GroundKind ground) {
  const auto ds = tmp.path() / "dataset";
  if (!std::filesystem::exists(ds)) io::GenerateDataset(io::ParseScenario(kStreet, "street.yaml"), ds, {false, false});
  pipeline::PipelineOptions o;
  o.method = "lidar";
  o.detector = "cluster";
  o.cluster.ground.kind = ground;
  const auto out = tmp.path() / (ground == detect::GroundKind::kGrid ? "grid" : "plane");
  io::RunSettings rs;
  rs.progress = false;
  io::RunDataset(ds, out, o, rs);
  return io::EvaluateRun(ds, out);
}

}  // namespace

// The issue's check: on a street with kerbs and slopes the cluster path keeps the moving objects
// after their warm-up and calls no parked car moving; one ground plane calls the slopes' clutter moving.
TEST(ClusterDetector, OnAStreetWithKerbsAndSlopesKeepsTheMovingAndNoParkedCarMoves) {
  const test::TempDir tmp("street");
  const io::RunEvaluation grid = RunStreet(tmp, detect::GroundKind::kGrid);
  ASSERT_GT(grid.tracking.near_moving, 40);
  // Every moving object tracked after its warm-up, but for one track re-born over the drive (the
  // car met head-on starts with a velocity a few m/s short, a known limit: its track may be lost
  // once and is reported again from its third update, min_hits − 1 = 2 frames later).
  EXPECT_GE(grid.tracking.near_moving_found, grid.tracking.near_moving - (track::TrackerOptions{}.min_hits - 1));
  int parked_records = 0;
  for (const auto& r : grid.records)
    if (r.gt_id >= 5) {
      ++parked_records;
      EXPECT_FALSE(r.moving_claim) << "parked car " << r.gt_id << " called moving in frame " << r.frame;
    }
  EXPECT_GT(parked_records, 20);   // the parked cars are tracked, as static
  EXPECT_EQ(grid.tracking.moving_claims_false, 0);
  const io::RunEvaluation plane = RunStreet(tmp, detect::GroundKind::kPlane);
  EXPECT_GT(plane.tracking.moving_claims_false, 5);
}

namespace {

// scenarios/calibration/cal_park_turn.yaml without its camera, 3 s, the INS rotation noise
// raised to 0.3°: the ego turning at 12°/s past seven parked cars and 30 static boxes, whose
// pose noise moves them by up to 15 cm a frame at 30 m — velocities a frame's test can call
// significant.
const char* kCarPark = R"(
name: car_park
seed: 302
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
ins: {rate_hz: 200, position_noise_m: 0.02, rotation_noise_deg: 0.3}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 5, yaw_rate_dps: 12}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [28, 12, 0], yaw_deg: -90}, speed_mps: 6}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [10, 30, 0], yaw_deg: 0}, speed_mps: 3}
  - {id: 3, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [14, 6, 0], yaw_deg: 180}, speed_mps: 1.4}
  - {id: 4, class: car, size: [4.4, 1.8, 1.5], start: {xyz: [18, -6, 0], yaw_deg: 90}, speed_mps: 0}
  - {id: 5, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [21, -6, 0], yaw_deg: 90}, speed_mps: 0}
  - {id: 6, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [24, -6.2, 0], yaw_deg: 92}, speed_mps: 0}
  - {id: 7, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [30, 20, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 8, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, 20, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 9, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [8, 16, 0], yaw_deg: 90}, speed_mps: 0}
  - {id: 10, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [35, 5, 0], yaw_deg: 85}, speed_mps: 0}
static: {random_boxes: 30, area: [-20, 60, -30, 50]}
)";

}  // namespace

// The static map in the pipeline: with it, fewer static objects are called moving, and every
// moving object's claim is kept (it is queried before the frame's own returns are added, and a
// moving object's returns keep only the share its motion leaves).
TEST(ClusterDetector, TheStaticMapCallsFewerStandingObjectsMovingAndKeepsTheMoving) {
  const test::TempDir tmp("car_park");
  const auto ds = tmp.path() / "dataset";
  io::GenerateDataset(io::ParseScenario(kCarPark, "car_park.yaml"), ds, {false, false});
  io::RunSettings rs;
  rs.progress = false;
  std::array<io::RunEvaluation, 2> ev;
  for (int map = 0; map < 2; ++map) {
    pipeline::PipelineOptions o;
    o.method = "lidar";
    o.detector = "cluster";
    o.undistort.static_map.enabled = map == 1;
    // One frame's estimate, whose pose noise the drive is made for: two frames (the default) average
    // it and leave the map nothing to catch within 40 m here (3 false claims with it or without,
    // each in a track's first second, before the map has seen it long).
    o.lidar_window_frames = 1;
    const auto out = tmp.path() / (map ? "map" : "no_map");
    io::RunDataset(ds, out, o, rs);
    ev[static_cast<size_t>(map)] = io::EvaluateRun(ds, out);
  }
  const auto& off = ev[0].tracking;
  const auto& on = ev[1].tracking;
  ASSERT_GT(off.moving_claims_false, 0);   // the drive's point: pose noise makes standing objects move
  EXPECT_LT(on.moving_claims_false, off.moving_claims_false);
  EXPECT_EQ(on.moving_claims - on.moving_claims_false, off.moving_claims - off.moving_claims_false);
}

TEST(ClusterDetector, EuclideanClustersChainVoxelMeansWithinTheTolerance) {
  // A chain 0.5 m apart (one cluster), a pair 0.7 m from it and from each other (two singletons).
  std::vector<Vec3> pts;
  for (int i = 0; i < 5; ++i) pts.emplace_back(0.5 * i + 0.05, 0.05, 0.05);
  pts.emplace_back(2.75, 0.05, 0.05);
  pts.emplace_back(3.45, 0.05, 0.05);
  for (double voxel : {0.0, 0.1}) {
    const auto c = detect::EuclideanClusters(pts, 0.6, voxel);
    ASSERT_EQ(c.size(), 3u) << voxel;
    EXPECT_EQ(c[0], (std::vector<size_t>{0, 1, 2, 3, 4}));
    EXPECT_EQ(c[1], (std::vector<size_t>{5}));
    EXPECT_EQ(c[2], (std::vector<size_t>{6}));
  }
  // Two returns in one 0.1 m voxel are one mean: a cluster of both.
  const auto same = detect::EuclideanClusters({Vec3(0.01, 0.01, 0.01), Vec3(0.09, 0.02, 0.03)}, 0.01, 0.1);
  ASSERT_EQ(same.size(), 1u);
  EXPECT_EQ(same[0].size(), 2u);
}

TEST(ClusterDetector, TheToleranceGrowsWithTheRangeFromTheSensor) {
  // Returns 0.75 m apart: a far chain (40 … 42.3 m from the sensor, a truck's side seen from
  // behind) and a near pair at 10 m. With 0.02 × range the chain's tolerance is 0.80 m (one
  // cluster), the pair's stays 0.6 m (two); without it all six are apart. Seen from x = 30 m the
  // chain is 10 m away and falls apart too.
  std::vector<Vec3> pts;
  for (int i = 0; i < 4; ++i) pts.emplace_back(40.05 + 0.75 * i, 0.05, 0.05);
  pts.emplace_back(10.05, 0.05, 0.05);
  pts.emplace_back(10.80, 0.05, 0.05);
  for (double voxel : {0.0, 0.1}) {
    const auto grown = detect::EuclideanClusters(pts, 0.6, voxel, {Vec3::Zero(), 0.02});
    ASSERT_EQ(grown.size(), 3u) << voxel;
    EXPECT_EQ(grown[0], (std::vector<size_t>{0, 1, 2, 3}));
    EXPECT_EQ(detect::EuclideanClusters(pts, 0.6, voxel).size(), 6u);
    EXPECT_EQ(detect::EuclideanClusters(pts, 0.6, voxel, {Vec3(30, 0, 0), 0.02}).size(), 6u);
  }
  // 1.5 m apart at 80 m (a tolerance of 1.6 m, more than two cells of 0.6 m away): joined.
  const auto far = detect::EuclideanClusters({Vec3(80.05, 0.05, 0.05), Vec3(81.55, 0.05, 0.05)}, 0.6, 0.0, {Vec3::Zero(), 0.02});
  EXPECT_EQ(far.size(), 1u);
}

TEST(Terrain, ScenarioGroundIsCheckedAndWrittenBack) {
  const std::string base = "name: g\nseed: 1\nduration_s: 1\nlidar: {model: livox_horizon}\nego: {speed_mps: 1}\n";
  try {
    io::ParseScenario(base + "ground: {kerb_y_m: [-5, 5], kerb_height_m: 0.15, slope_y_m: [-4, 9]}\n", "g.yaml");
    FAIL() << "slopes inside the kerbs accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ground.slope_y_m"), std::string::npos) << e.what();
  }
  const sim::Scenario s = io::ParseScenario(base + "ground: {kerb_y_m: [-5, 6], kerb_height_m: 0.2, slope_y_m: [-8, 9], slope_grade: 0.05}\n", "g.yaml");
  const sim::Scenario back = io::ParseScenario(io::ScenarioToYaml(s), "echo.yaml");
  EXPECT_EQ(back.ground.kerb_y_m[1], 6);
  EXPECT_EQ(back.ground.kerb_height_m, 0.2);
  EXPECT_EQ(back.ground.slope_y_m[0], -8);
  EXPECT_EQ(back.ground.slope_grade, 0.05);
}

// A car 4.5 × 1.8 m heading +x at (20, 0), seen from the sensor at the origin: only its rear face
// (a box 0.3 m deep) — grown to the car's size by that face, the centre lands on the car's.
TEST(BestView, APartialViewIsPlacedByTheFaceTheSensorSees) {
  Box3 rear;
  rear.bottom_center = Vec3(17.9, 0, 0);   // the visible 0.3 m behind the rear face at x = 17.75
  rear.yaw = 0.5 * M_PI + 0.02;            // a footprint rectangle's heading: across the car
  rear.l = 1.8, rear.w = 0.3, rear.h = 1.5;
  const Box3 aligned = detect::AlignedToHeading(rear, 0.01);
  EXPECT_NEAR(aligned.yaw, 0.02, 1e-12);   // turned by −90°: length and width swapped
  EXPECT_DOUBLE_EQ(aligned.l, 0.3);
  EXPECT_DOUBLE_EQ(aligned.w, 1.8);
  const detect::Placement placement = detect::PlaceByVisibleFaces(aligned, 4.5, 1.8, Vec3(0, 0, 1.8));
  const Box3 placed = placement.box;
  EXPECT_DOUBLE_EQ(placed.l, 4.5);
  EXPECT_DOUBLE_EQ(placed.w, 1.8);
  // The face kept is the rear, towards the sensor: −x along the length; the width was not grown.
  EXPECT_NEAR((placement.kept_face_length - Vec3(-std::cos(0.02), -std::sin(0.02), 0)).norm(), 0, 1e-12);
  EXPECT_EQ(placement.kept_face_width, Vec3::Zero());
  // The rear face stays at 17.9 − 0.15 along the heading; the centre moves 2.1 m away from the sensor.
  const Vec3 axis(std::cos(0.02), std::sin(0.02), 0);
  EXPECT_NEAR((placed.bottom_center - rear.bottom_center).dot(axis), 2.1, 1e-12);
  EXPECT_NEAR((placed.bottom_center - rear.bottom_center).norm(), 2.1, 1e-12);
  // Seen from ahead (the sensor beyond the car) the same box grows the other way.
  const detect::Placement ahead = detect::PlaceByVisibleFaces(aligned, 4.5, 1.8, Vec3(40, 0, 1.8));
  EXPECT_NEAR((ahead.box.bottom_center - rear.bottom_center).dot(axis), -2.1, 1e-12);
  EXPECT_NEAR((ahead.kept_face_length - axis).norm(), 0, 1e-12);
  // A box already the size is not moved.
  EXPECT_EQ(detect::PlaceByVisibleFaces(placed, 4.5, 1.8, Vec3::Zero()).box.bottom_center, placed.bottom_center);
}

// A car met head-on at x = 40 seen over the roof of a nearer car: the near end of its returns is
// that car's shadow, the far end (its rear, at 40 + 1.2) is its own. Grown to 4.5 m, the far face
// stays; with both ends hidden the centre is the view's, not anchored.
TEST(BestView, AHiddenNearFaceLeavesThePlacementToTheFarOne) {
  Box3 roof;
  roof.bottom_center = Vec3(40, 0, 0);
  roof.yaw = M_PI;   // aligned with the motion, towards the sensor at the origin
  roof.l = 2.4, roof.w = 1.8, roof.h = 1.5;
  const Vec3 sensor(0, 0, 1.8);
  // Faces at yaw + k × 90°: k = 0 points at the sensor (−x), k = 2 away from it.
  const HiddenFaces near_hidden{M_PI, 1u << 0}, both{M_PI, (1u << 0) | (1u << 2)};
  EXPECT_TRUE(near_hidden.Hidden(M_PI + 0.3));
  EXPECT_FALSE(near_hidden.Hidden(0.2));
  EXPECT_TRUE(near_hidden.Hidden(-M_PI));   // the same bearing, wrapped
  const detect::Placement open = detect::PlaceByVisibleFaces(roof, 4.5, 1.8, sensor);
  EXPECT_NEAR(open.box.bottom_center.x(), 40 + 1.05, 1e-12);   // near face kept: grown away
  EXPECT_TRUE(open.anchored);
  const detect::Placement shadow = detect::PlaceByVisibleFaces(roof, 4.5, 1.8, sensor, near_hidden);
  EXPECT_NEAR(shadow.box.bottom_center.x(), 40 - 1.05, 1e-12);   // far face (41.2) kept: grown towards the sensor
  EXPECT_NEAR(shadow.box.bottom_center.x() + 0.5 * shadow.box.l, 41.2, 1e-12);
  EXPECT_TRUE(shadow.anchored);
  const detect::Placement neither = detect::PlaceByVisibleFaces(roof, 4.5, 1.8, sensor, both);
  EXPECT_NEAR(neither.box.bottom_center.x(), 40, 1e-12);   // neither end seen: grown both ways alike
  EXPECT_NEAR(neither.box.l, 4.5, 1e-12);
  EXPECT_FALSE(neither.anchored);
  EXPECT_EQ(neither.kept_face_length, Vec3::Zero());   // no face kept: the centre is measured
  // Not anchored: the detection keeps its centre's uncertainty along.
  Detection d;
  d.box = roof;
  d.center_sigma_m = 0.3, d.center_sigma_along_m = 1.5;
  d.hidden_faces = both;
  detect::PlaceDetection(d, {4.5, 1.8}, sensor, detect::BestViewOptions{});
  EXPECT_DOUBLE_EQ(d.center_sigma_along_m, 1.5);
  d.hidden_faces = near_hidden;
  d.box = roof;
  detect::PlaceDetection(d, {4.5, 1.8}, sensor, detect::BestViewOptions{});
  EXPECT_DOUBLE_EQ(d.center_sigma_along_m, -1);
}

TEST(BestView, AViewAsWideAndTallAsAVehicleIsGivenAVehiclesLength) {
  const detect::BestViewOptions o;
  detect::ViewSizes rear, bike, wide_low;
  for (int k = 0; k < 3; ++k) {
    rear.Add(0.4, 1.8, o.views);       // a car met end-on: its rear face only
    bike.Add(0.5, 0.7, o.views);       // a cyclist from behind: narrower than a vehicle
    wide_low.Add(0.3, 2.0, o.views);   // as wide as a car but a kerb-high thing
  }
  EXPECT_DOUBLE_EQ(detect::GrownExtents(rear, 1.45, o).length, o.vehicle_min_length_m);
  EXPECT_DOUBLE_EQ(detect::GrownExtents(rear, 1.45, o).width, 1.8);
  EXPECT_DOUBLE_EQ(detect::GrownExtents(bike, 1.7, o).length, 0.5);
  EXPECT_DOUBLE_EQ(detect::GrownExtents(wide_low, 0.6, o).length, 0.3);
  detect::ViewSizes side;
  for (int k = 0; k < 3; ++k) side.Add(4.6, 1.8, o.views);
  EXPECT_DOUBLE_EQ(detect::GrownExtents(side, 1.5, o).length, 4.6);   // longer than the prior: its own
  detect::BestViewOptions off = o;
  off.vehicle_min_length_m = 0;
  EXPECT_DOUBLE_EQ(detect::GrownExtents(rear, 1.45, off).length, 0.4);
}

TEST(BestView, APlacedDetectionIsAsCertainAlongAsAcross) {
  Detection d;
  d.box.bottom_center = Vec3(17.9, 0, 0);   // a rear face, aligned with the motion along x
  d.box.l = 0.3, d.box.w = 1.8, d.box.h = 1.5;
  d.center_sigma_m = 0.3;
  d.center_sigma_along_m = 1.5;
  detect::BestViewOptions o;
  Detection kept = d;
  o.trust_placed_centre = false;
  detect::PlaceDetection(kept, {4.5, 1.8}, Vec3(0, 0, 1.8), o);
  EXPECT_DOUBLE_EQ(kept.center_sigma_along_m, 1.5);
  EXPECT_NEAR(kept.box.bottom_center.x(), 17.9 + 2.1, 1e-12);   // grown away from the sensor
  o.trust_placed_centre = true;
  detect::PlaceDetection(d, {4.5, 1.8}, Vec3(0, 0, 1.8), o);
  EXPECT_NEAR(d.box.bottom_center.x(), 17.9 + 2.1, 1e-12);
  EXPECT_DOUBLE_EQ(d.box.l, 4.5);
  // ≤ 0: the tracker takes center_sigma_m along the length too (track::CenterCovarianceXY).
  EXPECT_LE(d.center_sigma_along_m, 0);
  track::BoxMeasurement m;
  m.box = d.box;
  m.center_sigma_m = d.center_sigma_m;
  m.center_sigma_along_m = d.center_sigma_along_m;
  const Eigen::Matrix2d C = track::CenterCovarianceXY(m, 0.15);
  EXPECT_NEAR(C(0, 0), 0.09, 1e-12);
  EXPECT_NEAR(C(1, 1), 0.09, 1e-12);
}

TEST(BestView, TheSizeIsTheSecondLargestOfTheLastViews) {
  detect::ViewSizes v;
  v.Add(3.0, 1.7, 3);
  EXPECT_DOUBLE_EQ(v.Length(), 3.0);
  v.Add(9.0, 1.8, 3);   // one oversized view (two cars in one cluster) ...
  EXPECT_DOUBLE_EQ(v.Length(), 9.0);
  v.Add(4.4, 1.75, 3);  // ... no longer sets the size once there are three
  EXPECT_DOUBLE_EQ(v.Length(), 4.4);
  EXPECT_DOUBLE_EQ(v.Width(), 1.75);
  v.Add(4.5, 1.8, 3);   // the oldest view leaves: 9.0, 4.4, 4.5 kept
  EXPECT_DOUBLE_EQ(v.Length(), 4.5);
  EXPECT_EQ(v.length.size(), 3u);
}

namespace {

// A return at `range` m, bearing and elevation in degrees, from a sensor at the origin.
Vec3 Return(double range, double bearing_deg, double elevation_deg) {
  const double b = bearing_deg * kDegToRad, e = elevation_deg * kDegToRad;
  return range * Vec3(std::cos(e) * std::cos(b), std::cos(e) * std::sin(b), std::sin(e));
}

}  // namespace

// 0.4° cells from bearing −180° and elevation −90° on: the returns sit at cell centres (x.2°).
TEST(Occlusion, TheShareOfAClustersCellsBesideSomethingNearer) {
  std::vector<Vec3> pts;
  std::vector<int> label;
  auto add = [&](int l, double range, double b0, double b1, double e) {
    for (double b = b0; b < b1 + 1e-9; b += 0.4) pts.push_back(Return(range, b, e)), label.push_back(l);
  };
  // Cluster 0, a car at 10 m spanning bearings −1.8° … 1.8° (cells −5 … 4).
  add(0, 10, -1.8, 1.8, 0.2);
  // Cluster 1 at 20 m, from 2.2° to 5.8°: ten cells, the first beside cluster 0's last.
  add(1, 20, 2.2, 5.8, 0.2);
  // Cluster 2 at 10.5 m beside cluster 0's other end: within the range gap, not hidden.
  add(2, 10.5, -3.8, -2.2, 0.2);
  // Cluster 3 at 30 m over the roof of cluster 0 (elevation rows 0.6° and 1.0° above 0.2°):
  // its lower row (10 cells, −1.8° … 1.8°) is beside cluster 0, its upper row is not, and its
  // lower row's end cells have clusters 2 and 1 below them, both nearer.
  add(3, 30, -1.8, 1.8, 0.6);
  add(3, 30, -1.8, 1.8, 1.0);
  // A return in no cluster (a pole's, too few to box) at 5 m in front of cluster 1's last cell.
  pts.push_back(Return(5, 5.8, 0.2)), label.push_back(-1);
  detect::OcclusionOptions o;   // 0.4° cells
  o.range_gap_m = 1.0;
  const std::vector<double> f = detect::OccludedClusters(pts, label, 4, Vec3::Zero(), o);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_DOUBLE_EQ(f[0], 0.0);          // nothing nearer beside it
  // Its first cell (beside cluster 0's last), its last (the pole's own) and the one before (beside it).
  EXPECT_DOUBLE_EQ(f[1], 3.0 / 10.0);
  EXPECT_DOUBLE_EQ(f[2], 0.0);          // 0.5 m behind cluster 0: inside the range gap
  EXPECT_DOUBLE_EQ(f[3], 10.0 / 20.0);  // its lower row
  detect::OcclusionOptions wide = o;
  wide.range_gap_m = 0.4;
  EXPECT_DOUBLE_EQ(detect::OccludedClusters(pts, label, 4, Vec3::Zero(), wide)[2], 1.0 / 5.0);
}

// A car's flank facing the sensor (y = 5, x 20 … 24, z 0.5 … 1.5, every 0.1 m) behind a post at 10 m
// whose bearings (13.0° … 14.2°) cover the flank's −x end (bearing 14.0°) but not its +x end
// (11.8°, three 0.4° cells away). The −x face is hidden, the +x face is not (the flank's own
// faces, whose bands are the whole flank, are: most of its cells are beside the post). The post
// behind the flank (40 m) hides nothing; nearer than the −x end by less than the range gap, it
// does not hide that end.
TEST(Occlusion, AFaceBesideANearerReturnIsHidden) {
  Box3 box;
  box.bottom_center = Vec3(22, 5, 0);
  box.yaw = 0;
  box.l = 4, box.w = 0.3, box.h = 1.5;
  auto faces_with_post_at = [&](double post_range) {
    std::vector<Vec3> pts;
    std::vector<int> label;
    std::vector<size_t> idx;
    for (double x = 20; x <= 24 + 1e-9; x += 0.1)
      for (double z = 0.5; z <= 1.5 + 1e-9; z += 0.1) idx.push_back(pts.size()), pts.emplace_back(x, 5, z), label.push_back(1);
    const std::vector<Vec3> flank(pts.begin(), pts.end());
    for (double b = 13.0; b <= 14.2 + 1e-9; b += 0.2)
      for (double e = 1.0; e <= 4.6 + 1e-9; e += 0.2) pts.push_back(Return(post_range, b, e)), label.push_back(0);
    detect::OcclusionOptions o;   // 0.4° cells, 0.5 m range gap, 0.3 of a face's cells, 0.3 m bands
    const detect::OcclusionGrid grid(pts, label, Vec3::Zero(), o);
    return detect::TestFaces(grid, box, flank, idx, 1, o);
  };
  const HiddenFaces near = faces_with_post_at(10);
  EXPECT_DOUBLE_EQ(near.yaw, 0.0);
  EXPECT_TRUE(near.Hidden(M_PI));    // the −x end
  EXPECT_FALSE(near.Hidden(0.0));    // the +x end
  EXPECT_EQ(faces_with_post_at(40).mask, 0u);
  EXPECT_TRUE(near.Hidden(0.5 * M_PI) && near.Hidden(-0.5 * M_PI));
  const HiddenFaces close = faces_with_post_at(20.3);   // the −x end's returns are 20.6 … 20.9 m away
  EXPECT_FALSE(close.Hidden(M_PI));
  EXPECT_FALSE(close.Hidden(0.0));
}

TEST(Occlusion, AFaceSeenOnlyAtItsTopIsHidden) {
  // A car 4 × 1.8 × 1.5 m on the ground (z 0), seen from the −y side: its flank (y 4.1) from the
  // sill up over its rear half (x 22 … 24), over its front half (x 20 … 22) only from 1.1 m up (the
  // car ahead hides the rest), and its roof (z 1.5) across. No occluder in the grid: only the
  // returns' heights decide. The −x end's band (x ≤ 20.3) lies 1.1 m up at its lowest, above half
  // the box's 1.5 m; the +x end's band reaches 0.2 m; the far (+y) side is roof only, 1.5 m up.
  Box3 box;
  box.bottom_center = Vec3(22, 5, 0);
  box.yaw = 0;
  box.l = 4, box.w = 1.8, box.h = 1.5;
  std::vector<Vec3> pts;
  std::vector<size_t> idx;
  for (double x = 20; x <= 24 + 1e-9; x += 0.1) {
    for (double z = x < 22 ? 1.1 : 0.2; z <= 1.5 + 1e-9; z += 0.1) idx.push_back(pts.size()), pts.emplace_back(x, 4.1, z);
    for (double y = 4.2; y <= 5.9 + 1e-9; y += 0.1) idx.push_back(pts.size()), pts.emplace_back(x, y, 1.5);
  }
  const std::vector<int> label(pts.size(), 1);
  auto faces = [&](double share, double lift) {
    std::vector<Vec3> p = pts;
    for (Vec3& q : p) q.z() += lift;
    Box3 b = box;
    b.bottom_center.z() += lift;
    detect::OcclusionOptions o;
    o.face_min_low_share = share;
    const detect::OcclusionGrid grid(p, label, Vec3(0, 0, 1.8 + lift), o);
    return detect::TestFaces(grid, b, p, idx, 1, o);
  };
  const HiddenFaces f = faces(0.5, 0);
  EXPECT_TRUE(f.Hidden(M_PI));            // the −x end: 1.1 m > 0.75 m
  EXPECT_FALSE(f.Hidden(0.0));            // the +x end: 0.2 m
  EXPECT_FALSE(f.Hidden(-0.5 * M_PI));    // the flank, down to 0.2 m
  EXPECT_TRUE(f.Hidden(0.5 * M_PI));      // the far side: roof only
  // The same on a level deck 3 m up: heights are above the box's ground, not z = 0.
  EXPECT_EQ(faces(0.5, 3.0).mask, f.mask);
  // On a 15 % grade rising with x (the box's bottom the road at its low end, x = 20) the +x end's
  // sill is 0.2 + 0.15 × 3.7 = 0.755 m above that bottom — above 0.75 — but 0.2 m above its own
  // road: with each return's height above its own ground the faces are those on the level.
  std::vector<Vec3> sloped = pts;
  std::vector<double> heights(pts.size());
  for (size_t j = 0; j < sloped.size(); ++j) heights[j] = pts[j].z(), sloped[j].z() += 0.15 * (pts[j].x() - 20);
  detect::OcclusionOptions o;
  const detect::OcclusionGrid sloped_grid(sloped, label, Vec3(0, 0, 1.8), o);
  EXPECT_EQ(detect::TestFaces(sloped_grid, box, sloped, idx, 1, o, heights).mask, f.mask);
  EXPECT_TRUE(detect::TestFaces(sloped_grid, box, sloped, idx, 1, o).Hidden(0.0));   // against the bottom
  // The −x end's lowest is 1.1 / 1.5 = 0.733 of the height: hidden below that share, not above;
  // off (0), only occluders count.
  EXPECT_TRUE(faces(0.72, 0).Hidden(M_PI));
  EXPECT_FALSE(faces(0.74, 0).Hidden(M_PI));
  EXPECT_EQ(faces(0, 0).mask, 0u);
}

TEST(Occlusion, BearingCellsWrapAroundBehindTheSensor) {
  // A spinning lidar's frame has no edge: 179.8° and −179.8° are neighbouring cells.
  const std::vector<Vec3> pts = {Return(8, 179.8, 0.2), Return(25, -179.8, 0.2), Return(25, -179.4, 0.2)};
  const std::vector<int> label = {0, 1, 1};
  detect::OcclusionOptions o;
  o.range_gap_m = 1.0;
  const std::vector<double> f = detect::OccludedClusters(pts, label, 2, Vec3::Zero(), o);
  EXPECT_DOUBLE_EQ(f[0], 0.0);
  EXPECT_DOUBLE_EQ(f[1], 0.5);
  // No cluster: nothing to say.
  EXPECT_TRUE(detect::OccludedClusters(pts, label, 0, Vec3::Zero(), o).empty());
}

TEST(Occlusion, TheClusterDetectorWidensAHiddenBoxsCentre) {
  // From a sensor 1.8 m up: a face at 10 m (y ±1, z 0.3 … 1.2) and, behind it at 20 m, the top of
  // a face (z 0.6 … 0.9) over the first one's shadow. Returns every 5 cm. The far cluster's lowest
  // cells lie beside the near face: with the occlusion test on its centre is as uncertain across
  // as along (1.5 m), the near one's stays 0.3 m across; off (the default), both are 0.3 m. The
  // road every 0.5 m under both.
  PointCloud cloud;
  auto face = [&](double x, double z0, double z1) {
    for (double y = -1; y <= 1 + 1e-9; y += 0.05)
      for (double z = z0; z <= z1 + 1e-9; z += 0.05) cloud.xyz.emplace_back(x, y, z), cloud.t.push_back(0.05);
  };
  face(10, 0.3, 1.2);
  face(20, 0.6, 0.9);
  for (double x = 4; x <= 26 + 1e-9; x += 0.5)   // the road
    for (double y = -3; y <= 3 + 1e-9; y += 0.5) cloud.xyz.emplace_back(x, y, 0.0), cloud.t.push_back(0.05);
  detect::FrameContext f;
  f.t1 = 0.1;
  f.points_world = &cloud;
  f.sensor_world = Vec3(0, 0, 1.8);
  auto detect_with = [&](bool widen) {
    detect::ClusterOptions o;
    o.occlusion.range_gap_m = 1.0;
    o.occlusion.widen_hidden = widen;
    auto dets = detect::ClusterDetector(o).Detect(f);
    std::sort(dets.begin(), dets.end(), [](const auto& a, const auto& b) { return a.box.center().x() < b.box.center().x(); });
    return dets;
  };
  const auto on = detect_with(true);
  ASSERT_EQ(on.size(), 2u);
  EXPECT_FALSE(on[0].occluded);
  EXPECT_DOUBLE_EQ(on[0].center_sigma_m, 0.3);
  EXPECT_TRUE(on[1].occluded);
  EXPECT_DOUBLE_EQ(on[1].center_sigma_m, 1.5);
  const auto off = detect_with(false);
  ASSERT_EQ(off.size(), 2u);
  EXPECT_FALSE(off[1].occluded);
  EXPECT_DOUBLE_EQ(off[1].center_sigma_m, 0.3);
}
