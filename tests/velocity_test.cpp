#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "common/rng.hpp"
#include "io/scenario_yaml.hpp"
#include "sim/library.hpp"
#include "sim/simulator.hpp"
#include "sim/synthetic.hpp"
#include "velocity/lidar_velocity.hpp"
#include "velocity/searches.hpp"

using namespace lidvel;
using namespace lidvel::velocity;

TEST(VarianceCost, ClosedFormAndCeresReachTheSameMinimum) {
  for (uint64_t seed = 1; seed <= 5; ++seed) {
    const Vec3 v_true(3.0 * seed - 7, 2.0 - seed, 0.1 * seed);
    const auto obj = sim::MakeSyntheticObject(200, v_true, seed);
    const PointSets sets = VoxelSets(obj.points, 0.5, 1.0, 4);
    std::vector<double> w(obj.points.size());
    for (size_t i = 0; i < w.size(); ++i) w[i] = 0.5 + 0.5 * std::cos(static_cast<double>(i));  // non-uniform IRLS weights
    const Vec3 closed = SolveVarianceClosedForm(obj.points, obj.dt, sets, w);
    const Vec3 ceres = SolveVarianceCeres(obj.points, obj.dt, sets, w);
    EXPECT_LT((closed - ceres).norm(), 1e-6 * std::max(1.0, closed.norm())) << "seed " << seed;
    // And it is the minimum: the cost rises in every direction.
    const double e0 = VarianceCost(obj.points, obj.dt, sets, w, closed);
    for (int k = 0; k < 3; ++k)
      for (double s : {-1e-3, 1e-3}) EXPECT_GT(VarianceCost(obj.points, obj.dt, sets, w, closed + s * Vec3::Unit(k)), e0);
  }
}

TEST(VarianceCost, HandSolvedTwoPointSet) {
  // One set, two points: P = (0,0,0) at t = 0 and (1,2,0) at t = 0.1: v = ΔP/Δt = (10, 20, 0).
  const std::vector<Vec3> P = {Vec3(0, 0, 0), Vec3(1, 2, 0)};
  const std::vector<double> dt = {0.0, 0.1};
  PointSets sets;
  sets.sets = {{0, 1}};
  sets.set_weight = {1.0};
  EXPECT_TRUE(SolveVarianceClosedForm(P, dt, sets, {1.0, 1.0}).isApprox(Vec3(10, 20, 0), 1e-12));
}

namespace {

// The paper's cost on its own noise model: the sandwich covariance unscaled.
LidarVelocityOptions PapersCostUnscaled() {
  LidarVelocityOptions o;
  o.cost = Cost::kVariance;
  o.variance_covariance_inflation = 1.0;
  return o;
}

}  // namespace

TEST(VarianceCost, TheEstimateIsTheFixedPointWhereverTheIterationStarts) {
  // Drawn on the cloud corrected by the start, the voxels give the start back along every surface
  // that continues beyond them, so where the passes stop depended on where they began. The fixed
  // point is a property of the returns: started at the truth or 2.2 m/s off it, the two estimates
  // agree within a quarter σ (not to the digit: the finite-difference Jacobian is local). The
  // passes alone, before: up to 0.31 σ.
  const LidarVelocityOptions o = PapersCostUnscaled();
  const Vec3 v_true(8, 2, 0);
  for (uint64_t seed = 1; seed <= 16; ++seed) {
    const auto obj = sim::MakeSyntheticObject(3000, v_true, seed);
    const LidarVelocity a = EstimateLidarVelocity(obj.points, obj.dt, o, v_true);
    const LidarVelocity b = EstimateLidarVelocity(obj.points, obj.dt, o, Vec3(v_true + Vec3(2, -1, 0)));
    ASSERT_TRUE(a.valid && b.valid) << a.reason << b.reason;
    const Vec3 d = b.v - a.v;
    EXPECT_LT(std::sqrt(d.dot(a.covariance.inverse() * d)), 0.25) << "seed " << seed << ": " << a.v.transpose() << " vs "
                                                                  << b.v.transpose();
  }
}

TEST(VarianceCost, TheCovarianceHoldsOnItsNoiseModel) {
  // Independent returns (the synthetic box: random points and times, 2 cm range noise): the
  // sandwich through the fixed point is the estimate's covariance, so the NEES of 32 boxes is a
  // sum of χ²(3) draws — χ²(96), whose 0.1 % and 99.9 % quantiles, 58.80 and 144.57, bound the
  // mean to [1.84, 4.52]. (The passes' own sandwich, before: 8.7.)
  // (The scan passes of a real pattern are not independent: the pipeline scales this covariance
  // by lidar.variance_covariance_inflation, fitted on the calibration drives.)
  const LidarVelocityOptions o = PapersCostUnscaled();
  const Vec3 v_true(8, 2, 0);
  double nees = 0;
  for (uint64_t seed = 1; seed <= 32; ++seed) {
    const auto obj = sim::MakeSyntheticObject(3000, v_true, seed);
    const LidarVelocity r = EstimateLidarVelocity(obj.points, obj.dt, o, Vec3(v_true + Vec3(1, 1, 0)));
    ASSERT_TRUE(r.valid) << r.reason;
    const Vec3 e = r.v - v_true;
    nees += e.dot(r.covariance.inverse() * e);
  }
  nees /= 32;
  EXPECT_GT(nees, 58.80 / 32);
  EXPECT_LT(nees, 144.57 / 32);
}

TEST(VarianceCost, AFaceSeenWithoutItsEdgesCarriesNoVelocityAlongItself) {
  // A 20 × 20 m wall (x = 10) moving at (1, 3, 0), 4000 returns, voxels only (no whole-object
  // set, no ground): inside the wall the voxels drawn at any velocity give that velocity back
  // along it, only its border voxels see motion along it. The normal velocity is measured (σ a
  // few mm/s), along the wall the covariance says there is next to nothing: σ beyond 30 times
  // the normal one.
  LidarVelocityOptions o = PapersCostUnscaled();
  o.global_weight = 0;
  o.vertical_prior_sigma_mps = 0;
  const Vec3 v_true(1, 3, 0);
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const CounterRng rng(seed, 5);
    std::vector<Vec3> P;
    std::vector<double> dt;
    for (uint64_t i = 0; i < 4000; ++i) {
      const double t = rng.Uniform(i, 0, 0, 0.1);
      const Vec3 X(10 + 0.02 * rng.Normal(i, 1), rng.Uniform(i, 2, -10, 10), rng.Uniform(i, 3, 0, 20));
      P.push_back(X + t * v_true);
      dt.push_back(t);
    }
    const LidarVelocity r = EstimateLidarVelocity(P, dt, o, v_true);
    ASSERT_TRUE(r.valid) << r.reason;
    const double s_normal = std::sqrt(r.covariance(0, 0));
    EXPECT_LT(std::abs(r.v.x() - v_true.x()), std::max(4 * s_normal, 0.01)) << "seed " << seed;
    for (int k : {1, 2}) {
      const double s_along = std::sqrt(r.covariance(k, k));
      EXPECT_GT(s_along, 30 * s_normal) << "seed " << seed << " axis " << k;
      EXPECT_LT(std::abs(r.v(k) - v_true(k)), 4 * s_along) << "seed " << seed << " axis " << k;
    }
  }
}

TEST(PlanarEstimator, RecoversTheVelocityOfARigidObjectWithinTheNoise) {
  LidarVelocityOptions o;
  o.vertical_prior_sigma_mps = 0;  // this object may move vertically
  o.covariance_inflation = 1.0;    // the ideal case: the model's own covariance
  double nees = 0;
  int n = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const Vec3 v_true(8.0 - seed, 0.5 * seed - 2, 0.2);
    const auto obj = sim::MakeSyntheticObject(600, v_true, seed);
    // Start 2 m/s off, as the box-difference guess of a second sighting can be.
    const LidarVelocity r = EstimateLidarVelocity(obj.points, obj.dt, o, v_true + Vec3(1.5, -1.2, 0.3));
    ASSERT_TRUE(r.valid) << r.reason;
    const Vec3 e = r.v - v_true;
    // 2 cm range noise over 0.1 s: σ ≈ 0.02 / sqrt(n · 0.1²/12) — 0.045 m/s for the ~250 points
    // of the rear and side faces (x, y), 0.073 m/s for the ~90 of the roof (z). Bounds at ~4σ.
    EXPECT_LT(std::abs(e.x()), 0.2) << "seed " << seed << " v " << r.v.transpose();
    EXPECT_LT(std::abs(e.y()), 0.2) << "seed " << seed << " v " << r.v.transpose();
    EXPECT_LT(std::abs(e.z()), 0.3) << "seed " << seed << " v " << r.v.transpose();
    nees += e.dot(r.covariance.inverse() * e);
    ++n;
  }
  // The covariance means something: not wildly over- or under-confident (3 is ideal).
  EXPECT_GT(nees / n, 0.1);
  EXPECT_LT(nees / n, 9.0);
}

TEST(PlanarEstimator, CovarianceSaysWhichDirectionsTheSurfacesConstrain) {
  // Only the rear face (normal x) is seen: x is measured, y lies along the surface.
  const CounterRng rng(3, 1);
  std::vector<Vec3> P;
  std::vector<double> dt;
  const Vec3 v(5, 2, 0);
  for (int i = 0; i < 400; ++i) {
    const double t = rng.Uniform(i, 0, 0, 0.1);
    P.push_back(Vec3(20, rng.Uniform(i, 1, -0.9, 0.9), rng.Uniform(i, 2, 0.2, 1.5)) + t * v + Vec3(0.02 * rng.Normal(i, 3), 0, 0));
    dt.push_back(t);
  }
  LidarVelocityOptions o;
  const LidarVelocity r = EstimateLidarVelocity(P, dt, o, Vec3(4, 0, 0));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.v.x(), 5.0, 0.2);
  EXPECT_GT(r.covariance(1, 1), 100 * r.covariance(0, 0));
  // Along the face the returns say next to nothing (the patches' normals, tilted by the range
  // noise, see a little of y), and the measurement says so, not the guess's prior: σ 5 m/s, ×√3
  // after the inflation (8.7), which the filter already holds as its prediction.
  EXPECT_GT(std::sqrt(r.covariance(1, 1)), 2 * 5.0 * std::sqrt(o.covariance_inflation));
  // Across it, the returns alone: the same estimate whatever the guess along the face.
  const LidarVelocity r2 = EstimateLidarVelocity(P, dt, o, Vec3(4, 3, 0));
  ASSERT_TRUE(r2.valid) << r2.reason;
  EXPECT_NEAR(r2.v.x(), r.v.x(), 0.02);
}

TEST(Estimators, RefuseTooFewPointsOrTooShortASpan) {
  LidarVelocityOptions o;
  const auto obj = sim::MakeSyntheticObject(10, Vec3(1, 0, 0), 1);
  EXPECT_FALSE(EstimateLidarVelocity(obj.points, obj.dt, o).valid);
  auto big = sim::MakeSyntheticObject(300, Vec3(1, 0, 0), 1);
  for (double& t : big.dt) t *= 0.01;
  const LidarVelocity r = EstimateLidarVelocity(big.points, big.dt, o);
  EXPECT_FALSE(r.valid);
  EXPECT_FALSE(r.reason.empty());
}

TEST(PlanarEstimator, ASolutionFasterThanAnyRoadUserIsNoMeasurement) {
  // The same rigid object at 40 m/s: within the noise under the default 70 m/s bound, refused
  // (with its reason) under a 30 m/s one.
  const Vec3 v_true(40, 3, 0);
  const auto obj = sim::MakeSyntheticObject(600, v_true, 3);
  LidarVelocityOptions o;
  const LidarVelocity r = EstimateLidarVelocity(obj.points, obj.dt, o, v_true + Vec3(1, -1, 0));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_LT((r.v - v_true).head<2>().norm(), 0.3);   // ~4σ of the ~0.05 m/s per axis above
  o.max_speed_mps = 30;
  o.yaw_rate = true;   // the joint (v, ω) solve refused with it
  const LidarVelocity refused = EstimateLidarVelocity(obj.points, obj.dt, o, v_true + Vec3(1, -1, 0));
  EXPECT_FALSE(refused.valid);
  EXPECT_FALSE(refused.joint.valid);
  EXPECT_NE(refused.reason.find("faster than any road user"), std::string::npos);
}

TEST(PlanarEstimator, APatchCrossedByTwoScanPassesCarriesNoVelocity) {
  // A face at x = 30 moving +4 m/s, crossed by two slanted scan lines at different heights and
  // times: z = 0.5 + 0.15 y at t = 20 ms and z = 0.8 − 0.15 y at t = 70 ms, the second 3 cm
  // further back (the body bulges). Two crossing lines fit a plane and a normal velocity exactly,
  // so the 3 cm would read as 0.6 m/s, with a small covariance. The estimator must not use a
  // patch only two passes cross.
  std::vector<Vec3> P;
  std::vector<double> dt;
  auto line = [&](double z0, double slope, double x_off, double t) {
    for (int k = 0; k < 16; ++k) {
      const double y = -0.8 + 0.1 * k;
      P.emplace_back(30 + x_off + 4 * t, y, z0 + slope * y);
      dt.push_back(t + 1e-6 * k);
    }
  };
  line(0.5, 0.15, 0.0, 0.02);
  line(0.8, -0.15, 0.03, 0.07);
  LidarVelocityOptions o;
  o.min_points = 20;
  const Vec3 guess(3.5, 0, 0);  // a track's prediction, 0.5 m/s off
  // Such a patch is the only one: the returns carry no velocity, and the prior around the guess
  // (the track's own prediction) is no measurement.
  const LidarVelocity two = EstimateLidarVelocity(P, dt, o, guess);
  EXPECT_FALSE(two.valid) << "v " << two.v.transpose() << " σ_x " << std::sqrt(two.covariance(0, 0));
  EXPECT_NE(two.reason.find("scan passes"), std::string::npos) << two.reason;
  o.min_plane_passes = 1;  // the failure it prevents: the bulge read as motion
  EXPECT_GT(std::abs(EstimateLidarVelocity(P, dt, o, guess).v.x() - 4.0), 0.4);
  // A flat face crossed by three passes is measured.
  P.clear();
  dt.clear();
  line(0.5, 0.15, 0.0, 0.02);
  line(0.8, -0.15, 0.0, 0.07);
  line(0.65, 0.1, 0.0, 0.045);
  o.min_plane_passes = LidarVelocityOptions().min_plane_passes;
  const LidarVelocity three = EstimateLidarVelocity(P, dt, o, guess);
  ASSERT_TRUE(three.valid) << three.reason;
  EXPECT_NEAR(three.v.x(), 4.0, 0.05);
  // 48 points, 2 cm noise (the floor here: the lines are exact), δt' spread ≈ 20 ms: σ ≈
  // 0.02 / (0.02 √48) ≈ 0.15 m/s before the inflation √3: far inside the prior's 5 m/s.
  EXPECT_LT(std::sqrt(three.covariance(0, 0)), 1.0);
}

TEST(PlanarEstimator, ASurfaceSlidingAlongItselfAddsItsNormalErrorTimesTheSpeed) {
  // A flat side x = 20 (normal along x) sliding along y at 5 m/s, seen in many passes: the normal
  // velocity is measured tightly, but a normal off by σ_θ reads σ_θ · 5 m/s of the sliding as
  // motion along x. With σ_θ = 0.04 the x variance grows by (0.04 · 5)² = 0.04 (m/s)²: the
  // patch's own information dwarfs the prior, so M (a/σ̂²)² σ_θ² u² M → σ_θ² u². (The face lies in
  // one 2 m root cell: patches are taken as independent, two halves would add half each.)
  std::vector<Vec3> P;
  std::vector<double> dt;
  for (int pass = 0; pass < 8; ++pass)
    for (int k = 0; k < 20; ++k) {
      const double t = 0.01 * pass + 1e-5 * k;
      P.emplace_back(20.0, 0.1 + 0.09 * k + 5 * t, 0.3 + 0.12 * (pass % 4));  // each height swept twice
      dt.push_back(t);
    }
  LidarVelocityOptions o;
  const Vec3 guess(0, 5, 0);
  o.normal_sigma_rad = 0;
  const LidarVelocity plain = EstimateLidarVelocity(P, dt, o, guess);
  o.normal_sigma_rad = 0.04;
  const LidarVelocity leak = EstimateLidarVelocity(P, dt, o, guess);
  ASSERT_TRUE(plain.valid && leak.valid);
  EXPECT_NEAR(leak.v.x(), 0.0, 0.02);
  EXPECT_NEAR(leak.covariance(0, 0) - plain.covariance(0, 0), 0.04, 0.002);
  EXPECT_NEAR(leak.covariance(1, 1), plain.covariance(1, 1), 1e-9);  // along the surface: nothing added
}

TEST(PlanarEstimator, ACellAcrossTwoSurfacesIsSplitNotReadAsMotion) {
  // The crossing cars of the scenario library, noise-free (exact returns, true ego poses, true
  // labels, the true velocity as the guess): every error left is the model's. A car's side is
  // two surfaces, the body and the cabin set 6 cm back (and the wheels): a large cell holding
  // both passes the ratio test, and as the car slides the scan passes sample the step at other
  // places, which reads as normal motion — 0.1–0.4 m/s on these cars. With cells as thin as the
  // range noise explains, the planes are exact and so is the radial velocity.
  std::string text;
  for (const auto& [name, yaml] : sim::EmbeddedScenarios())
    if (name == "crossing_car") text = yaml;
  ASSERT_FALSE(text.empty());
  sim::Scenario sc = io::ParseScenario(text, "crossing_car");
  sc.lidar.range_noise_m = 0;
  sc.lidar.angle_noise_deg = 0;
  sc.camera.reset();
  const sim::Simulator sim(sc);
  auto radial_errors = [&](double thickness_sigmas) {
    LidarVelocityOptions o;
    o.plane_thickness_sigmas = thickness_sigmas;
    o.range_noise_m = 0.002;   // the noise this data has (none), floored
    std::vector<double> err;
    for (int k = 5; k < 15; ++k) {
      const sim::SimFrame f = sim.RenderFrame(k);
      const Vec3 sensor = (sim.TrueEgoPose(f.t0) * sim.T_B_L()).translation();
      for (size_t b = 0; b < sim.world().bodies.size(); ++b) {
        const sim::Body& body = sim.world().bodies[b];
        if (!body.motion || body.cls != "car") continue;
        std::vector<Vec3> P;
        std::vector<double> dt;
        for (size_t i = 0; i < f.cloud.size(); ++i)
          if (f.labels[i] == body.label) {
            P.push_back(sim.TrueEgoPose(f.t0 + f.cloud.t[i]) * sim.T_B_L() * f.cloud.xyz[i]);
            dt.push_back(f.cloud.t[i]);
          }
        if (P.size() < 100) continue;
        const Vec3 v_true = sim.ObjectAt(static_cast<int>(b), f.t0).velocity;
        const LidarVelocity r = EstimateLidarVelocity(P, dt, o, v_true);
        if (!r.valid) continue;
        Vec3 ray = P.front() - sensor;
        ray.z() = 0;
        err.push_back(std::abs((r.v - v_true).dot(ray.normalized())));
      }
    }
    std::sort(err.begin(), err.end());
    return err;
  };
  const std::vector<double> ratio_only = radial_errors(0), thin = radial_errors(1.0);
  ASSERT_GE(thin.size(), 20u);
  ASSERT_GE(ratio_only.size(), 20u);
  const double med_ratio_only = ratio_only[ratio_only.size() / 2], med_thin = thin[thin.size() / 2];
  EXPECT_GT(med_ratio_only, 0.05) << "the steps read as motion";
  EXPECT_LT(med_thin, 0.01);
}

// ---------------------------------------------------------------------------------------------
// The yaw rate (lidar.yaw_rate): the planar cost with ω about the vertical through the centre.

LidarVelocityOptions WithYawRate() {
  LidarVelocityOptions o;
  o.yaw_rate = true;
  o.covariance_inflation = 1.0;   // the model's own covariance
  o.normal_sigma_rad = 0.0;       // flat faces: no normal model error
  o.yaw_rate_significance_chi2 = 0;   // the estimate itself, kept whatever its significance
  return o;
}

TEST(YawRate, ARotatingBoxGivesItsExactYawRateAndCentreVelocity) {
  // Noise-free returns of a box turning at 0.5 rad/s (29°/s, a junction) about its centre while
  // the centre moves at (8, 3, 0): over the 0.1 s frame its far corner moves 12 cm off a pure
  // translation. The rigid correction c + R(−ωΔt)(P − c − Δt v) makes the cloud exactly crisp
  // at the true (v, ω), so the estimate is the truth up to the patches' linearisation.
  const Vec3 v(8, 3, 0);
  const double omega = 0.5;
  const auto obj = sim::MakeSyntheticObject(1500, v, 4, 0.0, 0.1, omega);
  const LidarVelocity r = EstimateLidarVelocity(obj.points, obj.dt, WithYawRate(), Vec3(7, 2.5, 0), obj.centre);
  ASSERT_TRUE(r.valid) << r.reason;
  ASSERT_TRUE(r.yaw_rate_valid);
  EXPECT_NEAR(r.yaw_rate, omega, 0.005);
  EXPECT_LT((r.v - v).norm(), 0.02) << r.v.transpose();
  // Without ω the translation-only cost cannot make it crisp: the far corner's lever arm (2.4 m)
  // reads part of the rotation as a velocity of the centre.
  LidarVelocityOptions plain = WithYawRate();
  plain.yaw_rate = false;
  const LidarVelocity t = EstimateLidarVelocity(obj.points, obj.dt, plain, Vec3(7, 2.5, 0));
  ASSERT_TRUE(t.valid);
  EXPECT_GT((t.v - v).norm(), 10 * (r.v - v).norm()) << t.v.transpose();
  // The correction itself, hand-solved: a point 2 m ahead of the centre taken 0.1 s after t0 of a
  // body turning at π/2 rad/s: back by the translation, then 9° clockwise about the centre.
  const Vec3 c(1, 1, 0.5);
  const double a = -M_PI / 2 * 0.1;
  const Vec3 back = RigidCorrection(c + Vec3(2, 0, 0) + 0.1 * v, 0.1, v, M_PI / 2, c);
  EXPECT_NEAR((back - (c + Vec3(2 * std::cos(a), 2 * std::sin(a), 0))).norm(), 0.0, 1e-12);
}

TEST(YawRate, TheCovarianceIsTheEstimatesSensitivityToTheRangeNoise) {
  // Finite differences: push each return by ±ε along its face normal (the range-noise direction)
  // and re-estimate; Σ σ² g gᵀ over the returns (g = ∂(v, ω)/∂ε, σ = the 2 cm range noise the
  // residual floor holds) is the covariance the estimator should report for that noise.
  // One translation pass started at the truth, then the joint passes its ω calls for: their
  // patches and weights stay put under ±1 µm (the range noise keeps the returns off the voxel
  // boundaries), so the estimate is linear in the returns and the differences exact; σ is the
  // last pass's own residual σ̂.
  const Vec3 v(6, -2, 0);
  const auto obj = sim::MakeSyntheticObject(600, v, 9, 0.02, 0.1, 0.3);
  LidarVelocityOptions o = WithYawRate();
  o.passes = 1;
  const Vec3 guess = v;
  const LidarVelocity r = EstimateLidarVelocity(obj.points, obj.dt, o, guess, obj.centre);
  ASSERT_TRUE(r.valid && r.yaw_rate_valid) << r.reason;
  const double eps = 1e-6, sigma = r.rms_residual_m;
  Eigen::Matrix4d C_fd = Eigen::Matrix4d::Zero();
  for (size_t i = 0; i < obj.points.size(); ++i) {
    std::vector<Vec3> plus = obj.points, minus = obj.points;
    plus[i] += eps * obj.normals[i];
    minus[i] -= eps * obj.normals[i];
    const LidarVelocity a = EstimateLidarVelocity(plus, obj.dt, o, guess, obj.centre);
    const LidarVelocity b = EstimateLidarVelocity(minus, obj.dt, o, guess, obj.centre);
    Eigen::Vector4d g;
    g << (a.v - b.v) / (2 * eps), (a.yaw_rate - b.yaw_rate) / (2 * eps);
    C_fd += sigma * sigma * g * g.transpose();
  }
  std::printf("sigma reported / finite differences: vx %.4f / %.4f, vy %.4f / %.4f, w %.4f / %.4f rad/s\n", std::sqrt(r.covariance(0, 0)),
              std::sqrt(C_fd(0, 0)), std::sqrt(r.covariance(1, 1)), std::sqrt(C_fd(1, 1)), std::sqrt(r.yaw_rate_variance),
              std::sqrt(C_fd(3, 3)));
  // Horizontal velocity and ω (v_z sits on its ground prior), within 5 % (measured: 0.5 %).
  for (int k : {0, 1}) EXPECT_NEAR(std::sqrt(r.covariance(k, k)), std::sqrt(C_fd(k, k)), 0.05 * std::sqrt(C_fd(k, k))) << k;
  EXPECT_NEAR(std::sqrt(r.yaw_rate_variance), std::sqrt(C_fd(3, 3)), 0.05 * std::sqrt(C_fd(3, 3)));
  EXPECT_NEAR(r.joint.velocity_yaw_covariance.x(), C_fd(0, 3), 0.05 * std::sqrt(C_fd(0, 0) * C_fd(3, 3)));
}

TEST(YawRate, AStraightObjectIsNotGivenARotationAndItsSigmasHold) {
  // No rotation, 2 cm range noise, 24 seeds: ω consistent with 0 within its σ (mean ω²/σ² of a
  // χ²(1) variable: [0.39, 1.93], the χ²(24)/24 0.1–99.9 % range), v within the model's noise.
  double nees_w = 0, nees_v = 0;
  const int n = 24;
  int kept = 0;
  for (uint64_t seed = 1; seed <= n; ++seed) {
    const Vec3 v(7.0 - 0.3 * seed, 0.2 * seed - 2, 0);
    const auto obj = sim::MakeSyntheticObject(600, v, 100 + seed);
    const LidarVelocity r = EstimateLidarVelocity(obj.points, obj.dt, WithYawRate(), v + Vec3(0.8, -0.6, 0), obj.centre);
    ASSERT_TRUE(r.valid && r.yaw_rate_valid) << r.reason;
    EXPECT_LT(std::abs(r.yaw_rate), 4 * std::sqrt(r.yaw_rate_variance)) << seed;
    nees_w += r.yaw_rate * r.yaw_rate / r.yaw_rate_variance;
    LidarVelocityOptions gated = WithYawRate();
    gated.yaw_rate_significance_chi2 = LidarVelocityOptions().yaw_rate_significance_chi2;
    const LidarVelocity g = EstimateLidarVelocity(obj.points, obj.dt, gated, v + Vec3(0.8, -0.6, 0), obj.centre);
    kept += g.yaw_rate_valid ? 1 : 0;
    // The joint (v, ω) a turning filter takes is the ungated estimate whether or not ω was kept:
    // no selection by significance, no bias away from 0.
    ASSERT_TRUE(g.joint.valid);
    EXPECT_NEAR(g.joint.yaw_rate, r.yaw_rate, 1e-9);
    EXPECT_NEAR(g.joint.yaw_rate_variance, r.yaw_rate_variance, 1e-12);
    EXPECT_LT((g.joint.v - r.v).norm(), 1e-9);
    const Eigen::Vector2d e = (r.v - v).head<2>();
    nees_v += e.dot(r.covariance.topLeftCorner<2, 2>().inverse() * e);
  }
  EXPECT_GT(nees_w / n, 0.39);
  EXPECT_LT(nees_w / n, 1.93);
  // With the significance test (the default threshold k: an honest σ passes it with
  // p = P(χ²₁ > k) = erfc(√(k/2))) a straight object keeps ω only by chance: the number kept is
  // Binomial(24, p), bounded by its 99.9 % quantile.
  const double p = std::erfc(std::sqrt(LidarVelocityOptions().yaw_rate_significance_chi2 / 2));
  int bound = 0;
  for (double cdf = 0, term = std::pow(1 - p, n); bound <= n; ++bound) {
    cdf += term;
    if (cdf >= 0.999) break;
    term *= p / (1 - p) * (n - bound) / (bound + 1);
  }
  EXPECT_LE(kept, bound) << "p " << p;
  // The horizontal velocity's: χ²(2) per object, mean over 24 in [1.1, 3.2] (χ²(48)/24, 0.1–99.9 %).
  EXPECT_GT(nees_v / n, 1.1);
  EXPECT_LT(nees_v / n, 3.2);
}

TEST(Crispness, OccupiedVoxelsCountsTheCorrectedPoints) {
  // Three returns on the x axis, the second 0.1 s after the others: at rest they fill the 5 cm
  // voxels 0, 2 and 20; corrected with 1 m/s the second lands on the first (voxels 0 and 20).
  const std::vector<Vec3> P{Vec3(0.01, 0.01, 0.01), Vec3(0.11, 0.01, 0.01), Vec3(1.01, 0.01, 0.01)};
  const std::vector<double> dt{0, 0.1, 0};
  EXPECT_EQ(OccupiedVoxels(P, dt, Vec3::Zero(), 0.05), 3);
  EXPECT_EQ(OccupiedVoxels(P, dt, Vec3(1, 0, 0), 0.05), 2);
  EXPECT_EQ(OccupiedVoxels(P, dt, Vec3(1, 0, 0), 2.0), 1);
}

TEST(YoungTrackSearch, TakesTheSearchOnlyWhenItIsCrisperAndBetterConstrained) {
  LidarVelocityOptions o;
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const Vec3 v_true(9.0 - seed, 0.3 * seed, 0);
    const auto obj = sim::MakeSyntheticObject(600, v_true, seed);
    // A prediction 5 m/s off along the motion, as boxes of a growing view gave, and an estimate
    // that stayed with it: the search's correction is crisper by far, and it is taken.
    const Vec3 wrong = v_true + Vec3(5, 0, 0);
    LidarVelocity stuck;
    stuck.valid = true;
    stuck.v = wrong;
    bool taken = false;
    const LidarVelocity r = YoungTrackSearch(obj.points, obj.dt, o, stuck, wrong, std::nullopt, 8.0, 0.05, &taken);
    EXPECT_TRUE(taken) << "seed " << seed;
    EXPECT_LT((r.v - v_true).head<2>().norm(), 0.3) << "seed " << seed;   // ~4σ, as above
    // The same estimate claiming to be more precise than the search in every direction stands:
    // crispness alone does not overrule returns that constrain the velocity better.
    LidarVelocity precise = stuck;
    precise.covariance = Mat3::Identity() * 1e-6;
    EXPECT_EQ(YoungTrackSearch(obj.points, obj.dt, o, precise, wrong, std::nullopt, 8.0, 0.05, &taken).v, wrong);
    EXPECT_FALSE(taken) << "seed " << seed;
    // A right prediction and its estimate: the search is no crisper by 5 %, the estimate stands.
    const LidarVelocity good = EstimateLidarVelocity(obj.points, obj.dt, o, v_true);
    ASSERT_TRUE(good.valid) << good.reason;
    const LidarVelocity kept = YoungTrackSearch(obj.points, obj.dt, o, good, v_true, std::nullopt, 8.0, 0.05, &taken);
    EXPECT_FALSE(taken) << "seed " << seed;
    EXPECT_EQ(kept.v, good.v);
  }
}
