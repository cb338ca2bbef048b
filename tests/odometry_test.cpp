// The lidar odometry's parts against cases with known answers: a rigid motion of a synthetic
// scene (registration), a constant-rate motion in closed form (deskew), an analytic rotation
// (gyro integration), and a simulated drive against its ground truth (end to end).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "common/error.hpp"
#include "common/rng.hpp"
#include "eval/relative_pose_error.hpp"
#include "io/dataset.hpp"
#include "io/eval_run.hpp"
#include "io/run_dataset.hpp"
#include "io/scenario_yaml.hpp"
#include "odometry/frame_motion.hpp"
#include "odometry/imu.hpp"
#include "odometry/lidar_odometry.hpp"
#include "odometry/registration.hpp"
#include "odometry/voxel_map.hpp"
#include "io/generate.hpp"
#include "sim/simulator.hpp"
#include "test_util.hpp"

using namespace lidvel;
using namespace lidvel::odometry;
namespace fs = std::filesystem;

namespace {

// A street corner: the ground z = 0, a facade across the road ahead (x = 25), two facades along
// it (y = ±9) and a side wall (a plane oblique to all three), sampled on a 0.1 m grid, each
// sample displaced along the plane's normal by N(0, σ²) range-like noise.
std::vector<Vec3> Scene(double sigma, uint64_t stream) {
  const CounterRng rng(11, stream);
  std::vector<Vec3> pts;
  uint64_t n = 0;
  auto add = [&](const Vec3& p, const Vec3& normal) { pts.push_back(p + sigma * rng.Normal(n++) * normal); };
  for (double x = -5; x < 25; x += 0.1)
    for (double y = -9; y < 9; y += 0.1) add(Vec3(x, y, 0), Vec3::UnitZ());
  for (double y = -9; y < 9; y += 0.1)
    for (double z = 0; z < 6; z += 0.1) add(Vec3(25, y, z), Vec3::UnitX());
  for (double x = -5; x < 25; x += 0.1)
    for (double z = 0; z < 6; z += 0.1) {
      add(Vec3(x, 9, z), Vec3::UnitY());
      add(Vec3(x, -9, z), Vec3::UnitY());
    }
  const Vec3 nw = Vec3(1, 1, 0).normalized();
  for (double u = 0; u < 6; u += 0.1)
    for (double z = 0; z < 4; z += 0.1) add(Vec3(10, -6, 0) + u * Vec3(-1, 1, 0).normalized() + Vec3(0, 0, z), nw);
  return pts;
}

// The ground z = 0 over [x0, x1) × [y0, y1), noise-free, on a 0.1 m grid.
std::vector<Vec3> Ground(double x0, double x1, double y0, double y1) {
  std::vector<Vec3> pts;
  for (double x = x0; x < x1; x += 0.1)
    for (double y = y0; y < y1; y += 0.1) pts.push_back(Vec3(x, y, 0));
  return pts;
}

// A map of the options' voxels holding `points` thinned to 0.2 m.
VoxelHashMap MapOf(const std::vector<Vec3>& points, const OdometryOptions& o) {
  VoxelHashMap map(o.map_voxel_m, o.max_points_per_voxel, o.planarity, o.min_plane_points);
  map.Add(VoxelDownsample(points, 0.2));
  return map;
}

}  // namespace

TEST(Odometry, RegistrationRecoversAKnownRigidMotion) {
  constexpr double kSigma = 0.02;   // the simulator's range noise
  OdometryOptions o;
  const VoxelHashMap map = MapOf(Scene(kSigma, 1), o);
  // The vehicle moved by T: the scene (a second, independent noise draw) seen from there.
  const Iso3 T = MakePose(Vec3(0.8, -0.15, 0.03), RotationFromRpyDeg(0.3, -0.2, 2.0));
  std::vector<Vec3> source;
  for (const Vec3& p : VoxelDownsample(Scene(kSigma, 2), o.registration_voxel_m)) source.push_back(T.inverse() * p);
  const RegistrationSummary r = Register(source, map, Iso3::Identity(), 1.5, 0.5, o);
  ASSERT_TRUE(r.converged);
  // Each point-to-plane residual holds the source's noise and the plane fit's (a 1 m voxel's
  // 20 points: σ/√20), σ_r ≈ 1.03 σ; the smallest plane (the oblique wall, 6 × 4 m) gives ~24
  // keypoints, so the offset along its normal is known to σ_r/√24 ≈ 0.004 m; 5σ is the bound.
  // The rotation's lever arm is at least the 4 m of that wall: 5 σ_r/√24/4 rad.
  const double n_min = 24, sigma_r = kSigma * std::sqrt(1.0 + 1.0 / 20);
  const double t_bound = 5 * sigma_r / std::sqrt(n_min);
  const Iso3 E = T.inverse() * r.T;
  EXPECT_LT(E.translation().norm(), t_bound) << E.translation().transpose();
  EXPECT_LT(LogSO3(E.linear()).norm(), t_bound / 4.0);
  EXPECT_GT(r.planar, 0.9 * r.correspondences);
}

// The ground alone fixes only the height (and roll and pitch): along the road and across it the
// registration has nothing but the translation prior, and in height the least-squares answer is the
// two pulls weighed: N point residuals of weight 1 (a kernel far wider than the residuals) pulling
// to the plane's 0.1 m, the prior's weight w to its 0: z = 0.1 N / (N + w). (The prior at the
// origin, the registration started 0.36 m off it: the prior's rotation coupling −[t]× r is then
// zero at the answer, t and r both vertical.)
TEST(Odometry, TheTranslationPriorHoldsWhatTheSceneLeavesFreeAndWeighsTheRest) {
  OdometryOptions o;
  const std::vector<Vec3> ground = Ground(-20, 20, -10, 10);
  const VoxelHashMap map = MapOf(ground, o);
  std::vector<Vec3> source;   // seen from 0.1 m higher
  for (const Vec3& p : VoxelDownsample(ground, o.registration_voxel_m)) source.push_back(p - Vec3(0, 0, 0.1));
  PosePrior prior;
  prior.rotation_weight = 1e8;   // the rotation held at identity
  prior.t = Vec3::Zero();
  prior.translation_weight = 0.25 * static_cast<double>(source.size());
  const RegistrationSummary r = Register(source, map, MakePose(Vec3(0.3, -0.2, 0.0), Mat3::Identity()), 0.5, 100.0, o, &prior);
  ASSERT_TRUE(r.converged);
  ASSERT_EQ(r.planar, r.correspondences);
  const double n = r.correspondences;
  EXPECT_NEAR(r.T.translation().x(), 0.0, 1e-6);
  EXPECT_NEAR(r.T.translation().y(), 0.0, 1e-6);
  // The kernel's weight at the 0.02 m residual left is 1 − 2·0.02²/100 ≈ 1 − 1e-5.
  EXPECT_NEAR(r.T.translation().z(), 0.1 * n / (n + prior.translation_weight), 1e-5);
  EXPECT_LT(LogSO3(r.T.linear()).norm(), 1e-6);
}

// The ground and a facade across the road fix everything but the sideways position: there the
// registration, started 0.3 m off, has only the lateral prior. The frame turned 1° (10 °/s) and
// went 1 m ahead, with the body origin 1.5 m ahead of the rear axle (ℓ = (1.5, 0, 0)): the
// origin's sideways displacement in the mid-frame body frame is ψ L, so with R_mid the yaw ψ/2,
// −x sin(ψ/2) + y cos(ψ/2) = ψ L gives the true y = (ψ L + x sin(ψ/2)) / cos(ψ/2).
TEST(Odometry, TheLateralPriorPlacesTheSidewaysPositionByTheTurnAndTheRearAxle) {
  OdometryOptions o;
  std::vector<Vec3> scene = Ground(-5, 40, -10, 10);
  for (double y = -9; y < 9; y += 0.1)
    for (double z = 0; z < 6; z += 0.1) scene.push_back(Vec3(25, y, z));
  const VoxelHashMap map = MapOf(scene, o);
  const double psi = 1.0 * kDegToRad, L = 1.5, x = 1.0;
  const double y = (psi * L + x * std::sin(psi / 2)) / std::cos(psi / 2);
  const Iso3 T_true = MakePose(Vec3(x, y, 0), RotationFromRpyDeg(0, 0, 1.0));
  std::vector<Vec3> source;
  for (const Vec3& p : VoxelDownsample(scene, o.registration_voxel_m)) source.push_back(T_true.inverse() * p);
  PosePrior prior;
  prior.T0 = Iso3::Identity();
  prior.span_s = 0.1;
  prior.lever_m = Vec3(L, 0, 0);
  prior.lateral_weight = 0.03 * 0.03 / (0.05 * 0.05);
  const Iso3 start = MakePose(Vec3(x, y + 0.3, 0), T_true.linear());
  const RegistrationSummary r = Register(source, map, start, 0.5, 100.0, o, &prior);
  ASSERT_TRUE(r.converged);
  EXPECT_NEAR(r.T.translation().y(), y, 1e-5);
  EXPECT_LT((T_true.inverse() * r.T).translation().norm(), 1e-5);
  EXPECT_LT(LogSO3(T_true.linear().transpose() * r.T.linear()).norm(), 1e-6);
}

TEST(Odometry, DeskewMatchesTheClosedFormOfAConstantRateMotion) {
  // Yaw rate ω and body velocity along a straight world line: T(t) = [Rz(ω t), v t]. The
  // interpolated motion between T(0) and T(T) is exactly that (slerp of a fixed axis is the
  // constant rate; translation linear), so the deskewed point is T(T)⁻¹ T(t) p in closed form.
  const double w = 20 * kDegToRad, span = 0.1;
  const Vec3 v(8, 0.5, 0);
  auto T = [&](double t) { return MakePose(v * t, Eigen::AngleAxisd(w * t, Vec3::UnitZ()).toRotationMatrix()); };
  const FrameMotion motion(0.0, span, T(0), T(span));
  std::vector<Vec3> p;
  std::vector<double> dt;
  for (int i = 0; i < 500; ++i) {
    p.push_back(Vec3(5 + 0.19 * i, -20 + 0.08 * i, -1.8 + 0.01 * i));
    dt.push_back(span * i / 499.0);
  }
  const std::vector<Vec3> d = Deskew(p, dt, motion);
  for (size_t i = 0; i < p.size(); ++i) {
    const Vec3 expect = T(span).inverse() * (T(dt[i]) * p[i]);
    // The pose table's blending is second order in its 1/1000-frame rotation step.
    EXPECT_LT((d[i] - expect).norm(), 1e-6) << i;
    EXPECT_LT((motion.At(dt[i]).translation() - v * dt[i]).norm(), 1e-12);
  }
}

TEST(Odometry, GyroIntegrationMatchesAnAnalyticRotation) {
  // A rate about a fixed axis a, ω(t) = (α + β t) a: the rotation from t_a to t_b is
  // exp((α (t_b − t_a) + β (t_b² − t_a²)/2) a) exactly, the integrand being linear between samples.
  const Vec3 a = Vec3(0.2, -0.3, 1).normalized();
  const double alpha = 0.4, beta = 0.9;
  std::vector<ImuSample> s;
  for (int k = 0; k <= 300; ++k) {
    const double t = -0.1 + k * 0.005;
    s.push_back({t, (alpha + beta * t) * a, Vec3(0, 0, 9.81)});
  }
  for (auto [ta, tb] : {std::pair{0.0, 0.1}, {0.0123, 0.0871}, {0.3, 0.95}}) {
    const Mat3 R = IntegrateGyro(s, ta, tb);
    const Mat3 expect = ExpSO3((alpha * (tb - ta) + 0.5 * beta * (tb * tb - ta * ta)) * a);
    EXPECT_LT(LogSO3(R.transpose() * expect).norm(), 1e-12) << ta << " " << tb;
  }
  // A constant bias b is removed: the same samples plus b integrate to the same rotation.
  const Vec3 b(0.01, -0.02, 0.005);
  std::vector<ImuSample> biased = s;
  for (auto& x : biased) x.gyro += b;
  EXPECT_LT(LogSO3(IntegrateGyro(biased, 0.0, 0.5, b).transpose() * IntegrateGyro(s, 0.0, 0.5)).norm(), 1e-12);
  EXPECT_THROW(IntegrateGyro(s, 0.0, 2.0), RangeError);
}

TEST(Odometry, SimulatedImuIntegratesToTheTrueRotation) {
  sim::Scenario sc = io::ParseScenario(R"(
name: imu
seed: 5
duration_s: 3.0
ins: {rate_hz: 200, gyro_noise_dps: 0.14, gyro_bias_dps: 0.2}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 30}, speed_mps: 6, accel_mps2: 0.5, yaw_rate_dps: 20}
)", "imu.yaml");
  const sim::Simulator sim(sc);
  const auto imu = sim.ImuSamples();
  const Mat3 R = IntegrateGyro(imu, 0.0, 3.0, sim.ImuGyroBias());
  const Mat3 truth = sim.TrueEgoPose(0.0).linear().transpose() * sim.TrueEgoPose(3.0).linear();
  // White noise σ_g per sample at Δt integrates to a random walk of σ_g √(T Δt) per axis.
  const double sigma = 0.14 * kDegToRad * std::sqrt(3.0 * 0.005);
  EXPECT_LT(LogSO3(R.transpose() * truth).norm(), 5 * std::sqrt(3.0) * sigma);
  // The specific force at rest on a level road reads gravity upwards (plus the centripetal and
  // the speed change): |f| within the bias of √(g² + a² + (v ω)²).
  const double v = 6 + 0.5 * 1.0, w = 20 * kDegToRad;
  const double expect = std::sqrt(9.80665 * 9.80665 + 0.25 + v * w * v * w);
  EXPECT_NEAR(imu[240].accel.norm(), expect, 6 * std::hypot(sc.ins.accel_bias_mps2, sc.ins.accel_noise_mps2));
}

TEST(Odometry, RelativePoseErrorOfAKnownDrift) {
  // A straight drive of 1 m steps, the estimate's steps 1 % long: every 10 m segment is 1 % off
  // in translation and not at all in rotation.
  std::vector<Iso3> gt, est;
  for (int k = 0; k <= 30; ++k) {
    gt.push_back(MakePose(Vec3(k, 0, 0), Mat3::Identity()));
    est.push_back(MakePose(Vec3(1.01 * k, 0, 0), Mat3::Identity()));
  }
  const eval::RelativePoseError r = eval::SegmentRelativePoseError(est, gt, 10.0);
  EXPECT_EQ(r.segments, 21);
  EXPECT_NEAR(r.translation_pct, 1.0, 1e-9);
  EXPECT_NEAR(r.rotation_deg_per_m, 0.0, 1e-12);
}

namespace {

const char* kDrive = R"(
name: odo
seed: 31
duration_s: 2.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 8, yaw_rate_dps: 5}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [25, 3.5, 0], yaw_deg: 180}, speed_mps: 8}
  - {id: 2, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, -12, 0], yaw_deg: 90}, speed_mps: 7}
static: {random_boxes: 20, area: [-10, 70, -30, 30]}
)";

class OdometryDrive : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    tmp_ = new test::TempDir("odometry");
    io::GenerateDataset(io::ParseScenario(kDrive, "odo.yaml"), tmp_->path() / "ds", {false, false});
    // The same drive without an INS: poses.csv removed.
    fs::copy(tmp_->path() / "ds", tmp_->path() / "no_ins", fs::copy_options::recursive);
    fs::remove(tmp_->path() / "no_ins" / "poses.csv");
  }
  static void TearDownTestSuite() { delete tmp_; }
  static io::RunEvaluation Run(const fs::path& ds, const std::string& name, const pipeline::PipelineOptions& o) {
    io::RunSettings rs;
    rs.progress = false;
    io::RunDataset(ds, tmp_->path() / name, o, rs);
    return io::EvaluateRun(ds, tmp_->path() / name);
  }
  static test::TempDir* tmp_;
};
test::TempDir* OdometryDrive::tmp_ = nullptr;

}  // namespace

TEST_F(OdometryDrive, WithoutPosesTheOdometryRunsAndMeetsTheNoiseBound) {
  pipeline::PipelineOptions o;
  const io::RunEvaluation ev = Run(tmp_->path() / "no_ins", "run_no_ins", o);
  const auto j = nlohmann::json::parse(test::ReadText(tmp_->path() / "run_no_ins" / "run.json"));
  EXPECT_EQ(j["ego"]["source"], "odometry");
  EXPECT_EQ(j["ego"]["reason"], "the dataset has no poses.csv");
  EXPECT_TRUE(j["ego"]["imu"].get<bool>());
  ASSERT_TRUE(ev.ego_rpe);
  // 16 m driven: segments of 10 m from the first ~7 frame starts.
  EXPECT_GE(ev.ego_rpe->segments, 5);
  // The bound from the noise: a frame registers ~1000 keypoints on planes with σ = 2 cm range
  // noise; the weakest direction (along the road, held by the few facades facing the sensor,
  // ~50 keypoints) is known to σ/√50 ≈ 3 mm a frame. Over a 10 m segment (12 frames at 8 m/s)
  // that walks to √12 × 3 mm ≈ 1 cm, 0.1 % of the segment; 5σ: 0.5 %, the issue's target.
  // Rotation: 3 mm over a 10 m lever each frame, √12 frames: 0.006°, 0.0006 °/m; 5σ ≈ 0.003 °/m,
  // loosened to 0.05 °/m (the issue's target) for the scene's shape along the road.
  EXPECT_LT(ev.ego_rpe->translation_pct, 0.5);
  EXPECT_LT(ev.ego_rpe->rotation_deg_per_m, 0.05);
  // ego.csv starts at identity: the world is the body frame at the first frame's start.
  const auto poses = io::ReadPosesCsv((tmp_->path() / "run_no_ins" / "ego.csv").string());
  EXPECT_NEAR(poses.front().t, 0.0, 1e-9);
  EXPECT_LT(poses.front().T.translation().norm(), 1e-9);
}

TEST_F(OdometryDrive, WithoutTheImuTooAndTheInsRunWritesItsPoses) {
  pipeline::PipelineOptions o;
  o.ego.source = ego::EgoOptions::Source::kOdometry;
  o.odometry.use_imu = false;
  const io::RunEvaluation ev = Run(tmp_->path() / "ds", "run_no_imu", o);
  ASSERT_TRUE(ev.ego_rpe);
  EXPECT_LT(ev.ego_rpe->translation_pct, 0.5);
  EXPECT_LT(ev.ego_rpe->rotation_deg_per_m, 0.05);
  const auto j = nlohmann::json::parse(test::ReadText(tmp_->path() / "run_no_imu" / "run.json"));
  EXPECT_EQ(j["ego"]["reason"], "ego.source is odometry");
  EXPECT_FALSE(j["ego"]["imu"].get<bool>());
  // The INS run's ego.csv is the smoothed INS: its error is the INS noise (1 cm, 0.02°) over 10 m.
  const io::RunEvaluation ins = Run(tmp_->path() / "ds", "run_ins", pipeline::PipelineOptions{});
  EXPECT_EQ(ins.ego_source, "ins");
  ASSERT_TRUE(ins.ego_rpe);
  EXPECT_LT(ins.ego_rpe->translation_pct, 100 * 5 * 0.01 * std::sqrt(2.0) / 10);
}

TEST(ImuCsv, StrictValidationNamesLineAndField) {
  test::TempDir tmp("imu_csv");
  const auto error = [&](const std::string& text) {
    test::WriteText(tmp / "imu.csv", text);
    try {
      io::ReadImuCsv((tmp / "imu.csv").string());
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  const std::string head = "t,wx,wy,wz,ax,ay,az\n";
  const std::string ok = "0.0,0,0,0.1,0,0,9.81\n0.005,0,0,0.1,0,0,9.81\n";
  test::WriteText(tmp / "imu.csv", head + ok);
  EXPECT_EQ(io::ReadImuCsv((tmp / "imu.csv").string()).size(), 2u);
  EXPECT_NE(error(head + ok + "0.005,0,0,0.1,0,0,9.81\n").find("line 4: field 't'"), std::string::npos);
  EXPECT_NE(error(head + ok + "0.01,0,nan,0.1,0,0,9.81\n").find("field 'wy'"), std::string::npos);
  EXPECT_NE(error(head + ok + "0.01,0,0,57.3,0,0,9.81\n").find("field 'wz': angular rate"), std::string::npos);
  EXPECT_NE(error(head + ok + "0.01,0,0,0,0,0,981\n").find("field 'az'"), std::string::npos);
  EXPECT_NE(error("t,wx,wy,wz,ax,ay\n" + ok).find("az"), std::string::npos);
}

// The oracle's truth is carried into the odometry's world, the body frame at the first frame's
// start: an ego starting 5.8 m from the scenario's origin and turned 25° must not leave the boxes
// there. Left in the scenario's world, every box would sit 5.8 m off and every velocity be turned
// by 25°: 2 · 8 · sin 12.5° = 3.5 m/s of error on an 8 m/s car, and few matches.
TEST(OdometryWorld, TheOraclesTruthIsCarriedIntoTheOdometrysWorld) {
  const test::TempDir tmp("odometry_world");
  const char* drive = R"(
name: odo_offset
seed: 37
duration_s: 1.5
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [5, -3, 0], yaw_deg: 25}, speed_mps: 6}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [25, 9, 0], yaw_deg: 205}, speed_mps: 8}
static: {random_boxes: 20, area: [-10, 60, -30, 40]}
)";
  io::GenerateDataset(io::ParseScenario(drive, "odo_offset.yaml"), tmp.path() / "ds", {false, false});
  pipeline::PipelineOptions o;
  o.method = "lidar";
  o.detector = "oracle";
  o.ego.source = ego::EgoOptions::Source::kOdometry;
  io::RunSettings rs;
  rs.progress = false;
  io::RunDataset(tmp.path() / "ds", tmp.path() / "run", o, rs);
  const io::RunEvaluation ev = io::EvaluateRun(tmp.path() / "ds", tmp.path() / "run");
  ASSERT_GT(ev.tracking.gt_object_frames, 10);
  EXPECT_GE(ev.tracking.matched, ev.tracking.gt_object_frames - 3);   // all but the first frames (min_hits)
  double sum2 = 0;
  for (const auto& r : ev.records) sum2 += r.error().squaredNorm();
  ASSERT_GT(ev.records.size(), 5u);
  // The lidar velocity's own error on such a car is ~0.3 m/s (README); 1 m/s is well below the 3.5
  // a wrong world gives.
  EXPECT_LT(std::sqrt(sum2 / ev.records.size()), 1.0);
}

TEST(Odometry, ATruckCrossingAheadAtTheStartDoesNotDragTheBootstrapSideways) {
  // The first frame's motion comes from registering the second frame on it, before any track
  // exists to leave a moving vehicle out: a truck crossing 30 m ahead at 10 m/s moves 1 m sideways
  // between the two. The ego drives straight at 8 m/s, so its sideways velocity is 0; the
  // lateral prior (σ 0.02 m/s on the sideways velocity) holds it to a few σ of that.
  const char* drive = R"(
name: crossing_start
seed: 7
duration_s: 0.2
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05}
ins: {rate_hz: 200}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 8}
objects:
  - {id: 1, class: truck, size: [9, 2.5, 3.4], start: {xyz: [30, 6, 0], yaw_deg: -90}, speed_mps: 10}
static: {random_boxes: 12, area: [-10, 90, -40, 40]}
)";
  const test::TempDir tmp("crossing_start");
  io::GenerateDataset(io::ParseScenario(drive, "crossing_start.yaml"), tmp / "ds", {false, false});
  const io::Dataset d = io::Dataset::Open(tmp / "ds");
  auto sideways = [&](double lateral_sigma) {
    OdometryOptions o;
    o.lateral_sigma_mps = lateral_sigma;
    LidarOdometry odo(o, d.info().T_B_L);
    const PointCloud c0 = d.LoadCloud(0), c1 = d.LoadCloud(1);
    const auto& f = d.frames();
    const LookAhead next{&c1, f[1].t0, f[1].t1};
    const FrameOdometry r = odo.RegisterFrame(c0, f[0].t0, f[0].t1, &d.imu(), {}, &next);
    EXPECT_TRUE(r.bootstrap);
    return r.poses.back().T.translation().y() / (f[0].t1 - f[0].t0);
  };
  const double with_prior = sideways(OdometryOptions{}.lateral_sigma_mps);
  const double without = sideways(0);
  EXPECT_LT(std::abs(with_prior), 5 * OdometryOptions{}.lateral_sigma_mps) << "without the prior: " << without;
  // The scene does drag (here 0.13 m/s without the prior, 0.03 with it).
  EXPECT_GT(std::abs(without), 2 * std::abs(with_prior));
}
