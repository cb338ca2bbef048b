#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

#include "geometry/assignment.hpp"
#include "track/kalman.hpp"
#include "track/tracker.hpp"

using namespace lidvel;
using namespace lidvel::track;

TEST(Hungarian, SolvesAHandWorkedCase) {
  // Greedy would take (0,0)=1 then (1,1)=7: total 8. Optimal: (0,1)+(1,0) = 2 + 3 = 5.
  Eigen::MatrixXd c(2, 2);
  c << 1, 2, 3, 7;
  const auto a = Hungarian(c, 1e6);
  EXPECT_EQ(a[0], 1);
  EXPECT_EQ(a[1], 0);
  // Rectangular, with a forbidden pair.
  Eigen::MatrixXd r(3, 2);
  r << 5, 1e6, 1e6, 1e6, 4, 2;
  const auto b = Hungarian(r, 1e6);
  EXPECT_EQ(b[0], 0);
  EXPECT_EQ(b[1], -1);
  EXPECT_EQ(b[2], 1);
}

namespace {
BoxMeasurement Box(double x, double y, double yaw = 0) {
  BoxMeasurement m;
  m.box.bottom_center = Vec3(x, y, 0);
  m.box.yaw = yaw;
  m.box.l = 4.5;
  m.box.w = 1.8;
  m.box.h = 1.5;
  m.score = 0.9;
  return m;
}
}  // namespace

TEST(Kalman, HandWorkedPredictAndVelocityUpdate) {
  KalmanOptions o;
  o.accel_sigma_mps2 = 0;  // no process noise: the hand computation below is exact
  o.init_velocity_sigma_mps = 2.0;
  KalmanBox kf(Box(0, 0), 0.0, o);
  kf.Predict(0.5);
  // x = 0 + 0.5·0; var(x) = 0.15² + 0.5²·2² = 1.0225.
  EXPECT_NEAR(kf.P()(0, 0), 0.15 * 0.15 + 0.25 * 4.0, 1e-12);
  EXPECT_NEAR(kf.P()(0, 8), 0.5 * 4.0, 1e-12);
  // A velocity measurement of 3 m/s with variance 4: the velocity gain is 4/(4+4) before the
  // position row couples in. With the box measurement too, solve the 2x2 (x, vx) block by hand:
  // prior P = [[1.0225, 2], [2, 4]], H = I, R = diag(0.0225, 4), z = (1.4, 3).
  BoxMeasurement m = Box(1.4, 0);
  m.velocity = Vec3(3, 0, 0);
  m.velocity_covariance = Mat3::Identity() * 4.0;
  kf.Update(m);
  Eigen::Matrix2d P, R;
  P << 1.0225, 2, 2, 4;
  R << 0.0225, 0, 0, 4;
  const Eigen::Matrix2d K = P * (P + R).inverse();
  const Eigen::Vector2d x = K * Eigen::Vector2d(1.4, 3);
  EXPECT_NEAR(kf.x()(0), x(0), 1e-9);
  EXPECT_NEAR(kf.x()(8), x(1), 1e-9);
  const Eigen::Matrix2d Pn = (Eigen::Matrix2d::Identity() - K) * P;
  EXPECT_NEAR(kf.P()(8, 8), Pn(1, 1), 1e-9);
}

TEST(Kalman, AVelocityInAPlaneUpdatesOnlyThatPlane) {
  // A new track: velocity σ 2 m/s per axis, uncorrelated with the position. A camera-like
  // measurement in the plane across x (rows y and z) of v = (9, 3, −1) with variance 1: along y
  // and z the gain is 4/(4+1) = 0.8, so v = (0, 2.4, −0.8), variance 0.8; along x (unmeasured)
  // the velocity and its variance 4 stay, and the position does not move.
  KalmanOptions o;
  o.init_velocity_sigma_mps = 2.0;
  KalmanBox kf(Box(0, 0), 0.0, o);
  Eigen::Matrix<double, 2, 3> B;
  B << 0, 1, 0, 0, 0, 1;
  kf.UpdateVelocityInPlane(B, Vec3(9, 3, -1), Mat3::Identity());
  EXPECT_NEAR(kf.x()(8), 0, 1e-12);
  EXPECT_NEAR(kf.x()(9), 2.4, 1e-12);
  EXPECT_NEAR(kf.x()(10), -0.8, 1e-12);
  EXPECT_NEAR(kf.P()(8, 8), 4, 1e-12);
  EXPECT_NEAR(kf.P()(9, 9), 0.8, 1e-12);
  EXPECT_NEAR(kf.P()(10, 10), 0.8, 1e-12);
  EXPECT_NEAR(kf.x().head<3>().norm(), 0, 1e-12);
}

TEST(Kalman, AVelocityFarBeyondTheGateGetsHubersWeight) {
  // As above, but the velocity measurement reads 12 m/s: d² = 12²/(4 + 4) = 18 > 11.34, so d = 4.243
  // against k = 3.367. Huber's weight k/d inflates the innovation covariance S_v = 8 by d/k:
  // R_v' = (d/k)·8 − 4 = 6.081, then the same hand-solved (x, vx) update.
  KalmanOptions o;
  o.accel_sigma_mps2 = 0;
  o.init_velocity_sigma_mps = 2.0;
  KalmanBox kf(Box(0, 0), 0.0, o);
  kf.Predict(0.5);
  BoxMeasurement m = Box(1.4, 0);
  m.velocity = Vec3(12, 0, 0);
  m.velocity_covariance = Mat3::Identity() * 4.0;
  kf.Update(m);
  const double d = std::sqrt(18.0), k = std::sqrt(11.34);
  Eigen::Matrix2d P, R;
  P << 1.0225, 2, 2, 4;
  R << 0.0225, 0, 0, d / k * 8 - 4;
  const Eigen::Matrix2d K = P * (P + R).inverse();
  const Eigen::Vector2d x = K * Eigen::Vector2d(1.4, 12);
  EXPECT_NEAR(kf.x()(0), x(0), 1e-9);
  EXPECT_NEAR(kf.x()(8), x(1), 1e-9);
}

TEST(Kalman, HubersInfluenceIsBoundedNotRedescending) {
  // A fresh track (velocity σ 2, uncorrelated with its box) and a velocity measurement of
  // variance 4 along x at distance e: the plain correction is P/(P + R)·e = e/2. Within the gate
  // (d = e/√8 ≤ k = √11.34) it stays e/2; beyond it Huber's correction is (k/d)·e/2 = k·√8/2 =
  // 4.763 m/s whatever e — a redescending estimator (the covariance scaled by d²/k²) would give
  // 4.763·k/d, falling like 1/e.
  KalmanOptions o;
  o.init_velocity_sigma_mps = 2.0;
  const double k = std::sqrt(o.velocity_gate_chi2);
  auto correction = [&](double e) {
    KalmanBox kf(Box(0, 0), 0.0, o);
    BoxMeasurement m = Box(0, 0);
    m.velocity = Vec3(e, 0, 0);
    m.velocity_covariance = Mat3::Identity() * 4.0;
    kf.Update(m);
    return kf.x()(8);
  };
  EXPECT_NEAR(correction(2.0), 1.0, 1e-9);
  EXPECT_NEAR(correction(8.0), 4.0, 1e-9);
  for (double e : {12.0, 20.0, 100.0, 1000.0}) EXPECT_NEAR(correction(e), k * std::sqrt(8.0) / 2, 1e-9) << "e " << e;
  EXPECT_NEAR(correction(-100.0), -k * std::sqrt(8.0) / 2, 1e-9);
}

TEST(Kalman, ProcessNoiseIsTheDiscreteWhiteAccelerationModel) {
  // A fresh track predicted 0.4 s with σ_a = 1.5 m/s²: per axis the position–velocity block grows
  // by σ_a² [dt⁴/4, dt³/2; dt³/2, dt²] on top of F P Fᵀ; heading and size random walks add σ² dt.
  KalmanOptions o;
  o.init_velocity_sigma_mps = 2.0;
  KalmanBox kf(Box(0, 0), 0.0, o);
  const double dt = 0.4, qa = 1.5 * 1.5, sc2 = 0.15 * 0.15, sv2 = 4.0;
  const StateCov P0 = kf.P();
  kf.Predict(dt);
  EXPECT_NEAR(kf.P()(0, 0), sc2 + dt * dt * sv2 + qa * std::pow(dt, 4) / 4, 1e-12);
  EXPECT_NEAR(kf.P()(1, 9), dt * sv2 + qa * std::pow(dt, 3) / 2, 1e-12);
  EXPECT_NEAR(kf.P()(10, 10), sv2 + qa * dt * dt, 1e-12);
  EXPECT_NEAR(kf.P()(3, 3) - P0(3, 3), o.yaw_rate_sigma_radps * o.yaw_rate_sigma_radps * dt, 1e-12);
  EXPECT_NEAR(kf.P()(4, 4) - P0(4, 4), o.size_sigma_mps * o.size_sigma_mps * dt, 1e-12);
  EXPECT_NEAR(kf.P()(7, 7), P0(7, 7), 1e-15);   // the score does not drift
  // Backwards in time (a measurement older than the state) the noise still grows.
  KalmanBox back(Box(0, 0), 0.0, o);
  back.Predict(-dt);
  EXPECT_NEAR(back.P()(0, 0), sc2 + dt * dt * sv2 + qa * std::pow(dt, 4) / 4, 1e-12);
  EXPECT_NEAR(back.P()(0, 8), -dt * sv2 - qa * std::pow(dt, 3) / 2, 1e-12);
}

namespace {

// A turn-model filter whose prediction is exact arithmetic: no process noise.
KalmanOptions NoiselessTurnModel() {
  KalmanOptions o;
  o.turn_model = true;
  o.accel_sigma_mps2 = 0;
  o.yaw_rate_sigma_radps = 0;
  o.size_sigma_mps = 0;
  o.turn_rate_sigma_radps2 = 0;
  o.init_turn_rate_sigma_radps = 1.0;
  return o;
}

// A new track from a box at (x, y, yaw) with velocity v (σ 0.5) and turn rate w (σ 0.1).
KalmanBox TurningTrack(const Eigen::Matrix<double, 8, 1>& s, const KalmanOptions& o) {
  BoxMeasurement m;
  m.box.bottom_center = s.head<3>();
  m.box.yaw = s(3);
  m.box.l = 4.5;
  m.box.w = 1.8;
  m.box.h = 1.5;
  m.turn_velocity = m.velocity = s.segment<3>(4);
  m.turn_velocity_covariance = Mat3::Identity() * 0.25;
  m.turn_velocity_covariance(0, 1) = m.turn_velocity_covariance(1, 0) = 0.05;
  m.velocity_covariance = m.turn_velocity_covariance;
  m.yaw_rate = s(7);
  m.yaw_rate_variance = 0.01;
  m.velocity_yaw_covariance = Vec3(0.01, -0.02, 0);
  return KalmanBox(m, 0.0, o);
}

}  // namespace

TEST(TurnModel, TheJointMeasurementMeetsTheTurnRatesPriorAsAHandSolvedGaussian) {
  // (v, ω) measured together with the prior ω ~ N(0, σ₀²): conditioning on "ω = 0 with variance
  // σ₀²" gives k = C[:, ω]/(C_ωω + σ₀²), x = x_m − k ω_m, C = C_m − k C[ω, :].
  const KalmanOptions o = NoiselessTurnModel();
  Eigen::Matrix<double, 8, 1> s;
  s << 2, 1, 0, 0.3, 6, 2, 0.1, 0.4;
  const KalmanBox kf = TurningTrack(s, o);
  ASSERT_TRUE(kf.turning());   // ω²/σ² = 0.396²/0.0099 ≈ 16: the turning filter speaks
  const double denom = 0.01 + 1.0;
  EXPECT_NEAR(kf.yaw_rate(), 0.4 - 0.01 / denom * 0.4, 1e-12);
  EXPECT_NEAR(kf.yaw_rate_variance(), 0.01 - 0.01 * 0.01 / denom, 1e-12);
  EXPECT_NEAR(kf.x()(8), 6 - 0.01 / denom * 0.4, 1e-12);
  EXPECT_NEAR(kf.x()(9), 2 + 0.02 / denom * 0.4, 1e-12);
  EXPECT_NEAR(kf.P()(8, 9), 0.05 - 0.01 * -0.02 / denom, 1e-12);
  EXPECT_NEAR(kf.P()(9, kYawRateIndex), -0.02 - 0.01 * -0.02 / denom, 1e-12);
}

TEST(TurnModel, ThePredictedCovarianceIsTheArcsJacobianSandwich) {
  // Without process noise the prediction is P' = F P Fᵀ with F the arc's Jacobian; F here by
  // central differences of the predicted mean over (x, y, z, θ, vx, vy, vz, ω).
  const KalmanOptions o = NoiselessTurnModel();
  Eigen::Matrix<double, 8, 1> s;
  s << 2, 1, 0, 0.3, 6, 2, 0.1, 0.4;
  const int idx[8] = {0, 1, 2, 3, 8, 9, 10, kYawRateIndex};
  const double dt = 0.3, eps = 1e-6;
  KalmanBox kf = TurningTrack(s, o);
  // The inputs set the state through the prior (ω shrunk, v moved with it): with D = ∂state₀/∂input
  // and G = ∂state₁/∂input, both by central differences, the arc's Jacobian is G D⁻¹.
  Eigen::Matrix<double, 8, 8> G, D;
  for (int j = 0; j < 8; ++j) {
    Eigen::Matrix<double, 8, 1> sp = s, sm = s;
    sp(j) += eps;
    sm(j) -= eps;
    KalmanBox a = TurningTrack(sp, o), b = TurningTrack(sm, o);
    for (int i = 0; i < 8; ++i) D(i, j) = (a.x()(idx[i]) - b.x()(idx[i])) / (2 * eps);
    a.Predict(dt);
    b.Predict(dt);
    for (int i = 0; i < 8; ++i) G(i, j) = (a.x()(idx[i]) - b.x()(idx[i])) / (2 * eps);
  }
  const Eigen::Matrix<double, 8, 8> J = G * D.inverse();
  Eigen::Matrix<double, 8, 8> P0, P1;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) P0(i, j) = kf.P()(idx[i], idx[j]);
  kf.Predict(dt);
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) P1(i, j) = kf.P()(idx[i], idx[j]);
  const Eigen::Matrix<double, 8, 8> expected = J * P0 * J.transpose();
  EXPECT_LT((P1 - expected).cwiseAbs().maxCoeff(), 1e-6 * expected.cwiseAbs().maxCoeff()) << P1 << "\n\n" << expected;
  // The mean follows the arc: heading +ω dt, the velocity turned by ω dt.
  const double w = kf.yaw_rate(), phi = w * dt;
  EXPECT_NEAR(kf.x()(3), 0.3 + phi, 1e-12);
  EXPECT_NEAR(std::atan2(kf.x()(9), kf.x()(8)) - std::atan2(TurningTrack(s, o).x()(9), TurningTrack(s, o).x()(8)), phi, 1e-12);
}

TEST(TurnModel, TheVelocitySequenceMeasuresTheTurnRateAndAStraightCarKeepsNone) {
  // A car on a circle at ω (8 m/s), measured every 0.1 s for 4 s — box centre σ 0.1 m, heading σ
  // 2°, velocity σ 0.15 m/s per axis — and never the turn rate itself: the filter's ω comes from
  // the headings and the velocity's turning. 30 seeds each of ω = 0.3 and ω = 0: the final ω is
  // unbiased, its NEES is not overconfident (mean below 1.99, χ²(30)/30's 99.9 %; the random walk on a constant ω
  // makes it conservative), and the turning car's velocity is closer with the turn model than
  // without (the constant-velocity filter lags the turn).
  for (const double omega : {0.3, 0.0}) {
    double nees = 0, sq_turn = 0, sq_cv = 0, mean_w = 0, sigma_w = 0;
    int turning = 0, turning_frames = 0;
    const int seeds = 30;
    for (int seed = 1; seed <= seeds; ++seed) {
      std::mt19937_64 rng(static_cast<uint64_t>(seed));
      std::normal_distribution<double> n01(0, 1);
      const double speed = 8, radius = omega != 0 ? speed / omega : 0;
      const auto truth = [&](double t, Vec3& p, double& yaw, Vec3& v) {
        yaw = omega * t;
        v = Vec3(speed * std::cos(yaw), speed * std::sin(yaw), 0);
        p = omega != 0 ? Vec3(radius * std::sin(yaw), radius * (1 - std::cos(yaw)), 0) : Vec3(speed * t, 0, 0);
      };
      const auto measure = [&](double t) {
        Vec3 p, v;
        double yaw;
        truth(t, p, yaw, v);
        BoxMeasurement m = Box(p.x() + 0.1 * n01(rng), p.y() + 0.1 * n01(rng), yaw + 2 * std::numbers::pi / 180 * n01(rng));
        m.center_sigma_m = 0.1;
        m.velocity = v + 0.15 * Vec3(n01(rng), n01(rng), n01(rng));
        m.velocity_covariance = Mat3::Identity() * 0.15 * 0.15;
        return m;
      };
      KalmanOptions o;
      o.box_yaw_sigma_deg = 2;
      o.turn_model = true;
      KalmanOptions cv = o;
      cv.turn_model = false;
      const BoxMeasurement first = measure(0);
      KalmanBox kf(first, 0, o), kf_cv(first, 0, cv);
      for (int k = 1; k <= 40; ++k) {
        const double t = 0.1 * k;
        const BoxMeasurement m = measure(t);
        kf.Predict(t);
        kf_cv.Predict(t);
        if (k > 10) {
          Vec3 p, v;
          double yaw;
          truth(t, p, yaw, v);
          sq_turn += (kf.velocity() - v).squaredNorm();
          sq_cv += (kf_cv.velocity() - v).squaredNorm();
        }
        kf.Update(m);
        kf_cv.Update(m);
        // While the turning filter does not speak the track is the constant-velocity filter's.
        if (!kf.turning()) {
          EXPECT_EQ(kf.velocity(), kf_cv.velocity());
          EXPECT_EQ(kf.yaw_rate_variance(), 0.0);
        }
        turning_frames += kf.turning() ? 1 : 0;
      }
      nees += std::pow(kf.turn_filter_yaw_rate() - omega, 2) / kf.turn_filter_yaw_rate_variance();
      mean_w += kf.turn_filter_yaw_rate() / seeds;
      sigma_w = std::sqrt(kf.turn_filter_yaw_rate_variance());
      turning += kf.turning() ? 1 : 0;
    }
    EXPECT_LT(nees / seeds, 1.99) << "ω " << omega;
    // Unbiased: the mean over the seeds within 4 standard errors of the truth.
    EXPECT_LT(std::abs(mean_w - omega), 4 * sigma_w / std::sqrt(seeds)) << "mean ω " << mean_w << " σ " << sigma_w;
    std::printf("omega %.2f: mean %.4f sigma %.4f NEES %.2f, predicted velocity RMSE turn / constant %.3f / %.3f m/s\n", omega, mean_w,
                sigma_w, nees / seeds, std::sqrt(sq_turn / (30 * seeds)), std::sqrt(sq_cv / (30 * seeds)));
    if (omega != 0) {
      EXPECT_LT(sq_turn, 0.8 * sq_cv) << "predicted velocity error with / without the turn model";
      EXPECT_EQ(turning, seeds);   // a 17°/s turn is significant in every seed
    } else {
      // The straight car: the constant-velocity filter speaks unless ω is significant by chance —
      // P(χ²₁ > 4) = 4.6 % of the frames with an honest σ, fewer with this conservative one.
      EXPECT_LE(turning_frames, 0.046 * 40 * seeds) << turning_frames;
      EXPECT_LT(sq_turn, 1.05 * sq_cv);
    }
  }
}

TEST(TurnModel, TheCamerasSurfaceVelocityMovesTheTurningFiltersYawRate) {
  // A turning-filter track at ω = 0 (σ_ω 1 rad/s) moving at (5, 0, 0); the camera looks along x at
  // a surface 1 m nearer than the centre (r = (−1, 0, 0)) and sees it move at (5, −0.5, 0): for the
  // turning filter that is v + ω ẑ×r = (5, −ω, 0), so ω moves towards 0.5 (and v_y stays near 0
  // in proportion to its variance); the constant-velocity filter, given the centre's velocity
  // (5, 0, 0), does not move at all.
  KalmanOptions o = NoiselessTurnModel();
  BoxMeasurement m = Box(10, 0);
  m.velocity = m.turn_velocity = Vec3(5, 0, 0);
  m.velocity_covariance = m.turn_velocity_covariance = Mat3::Identity() * 1e-8;
  KalmanBox kf(m, 0.0, o);
  ASSERT_NEAR(kf.turn_filter_yaw_rate_variance(), 1.0, 1e-12);
  const Eigen::Matrix<double, 2, 3> B = (Eigen::Matrix<double, 2, 3>() << 0, 1, 0, 0, 0, 1).finished();
  kf.UpdateVelocityInPlane(B, Vec3(5, 0, 0), Mat3::Identity() * 0.01, SurfaceVelocity{Vec3(5, -0.5, 0), Vec3(-1, 0, 0)});
  // Scalar: y = −ω + noise (σ² 0.01), prior ω ~ N(0, 1): ω = 50/101, variance 1/101.
  EXPECT_NEAR(kf.turn_filter_yaw_rate(), 50.0 / 101, 1e-6);
  EXPECT_NEAR(kf.turn_filter_yaw_rate_variance(), 1.0 / 101, 1e-6);
  ASSERT_TRUE(kf.turning());   // 0.495² / (1/101) ≈ 25
  // The constant-velocity filter took (5, 0, 0) against its own (5, 0, 0): nothing moved.
  KalmanOptions cv = o;
  cv.turn_model = false;
  KalmanBox ref(m, 0.0, cv);
  ref.UpdateVelocityInPlane(B, Vec3(5, 0, 0), Mat3::Identity() * 0.01);
  EXPECT_NEAR(ref.velocity().y(), 0, 1e-9);
}

TEST(TurnModel, AFragmentsBoxTurnedByItsAxesRestartsTheHeadingAndReadsNoTurn) {
  // A car driving straight along x at 9 m/s, first boxed as a fragment whose face is taken for its
  // length: heading 80° (l and w swapped); from the next frame on its true heading 0. Exact boxes
  // and velocities, the default filter (heading σ 4°): the jump is no turn. Read as one (the
  // restart off, box_reorient_deg ≥ 90), 80° in 0.1 s drives the turning filter's ω: with ω's
  // prior σ 0.2 rad/s, the first update alone moves it by over 0.1, significant against its σ.
  const auto run = [](double reorient_deg) {
    KalmanOptions o;
    o.box_reorient_deg = reorient_deg;
    BoxMeasurement m = Box(0, 0, 80 * std::numbers::pi / 180);
    std::swap(m.box.l, m.box.w);
    KalmanBox kf(m, 0.0, o);
    double max_w = 0;
    for (int k = 1; k <= 10; ++k) {
      const double t = 0.1 * k;
      kf.Predict(t);
      BoxMeasurement b = Box(9 * t, 0, 0);
      b.velocity = Vec3(9, 0, 0);
      b.velocity_covariance = Mat3::Identity() * 0.01;
      kf.Update(b);
      max_w = std::max(max_w, std::abs(kf.turn_filter_yaw_rate()));
    }
    return std::make_pair(max_w, kf);
  };
  const auto [w_restart, restarted] = run(45);
  EXPECT_LT(w_restart, 1e-9);   // the restart leaves ω untouched: the boxes' headings never change after it
  EXPECT_FALSE(restarted.turning());
  EXPECT_NEAR(restarted.x()(3), 0, 1e-9);
  EXPECT_NEAR(restarted.velocity().y(), 0, 1e-6);
  const auto [w_read, read] = run(90);
  EXPECT_GT(w_read, 0.1);
  // The car established along x, a later fragment boxed across its motion (80°, l and w swapped)
  // is a bad box: the heading is not restarted (set to 80°), only pulled by the plain update,
  // whose gain P/(P + R) is below 1 (here ≈ 0.7: the heading's random walk against σ 4°).
  KalmanBox moving = restarted;
  moving.Predict(1.1);
  BoxMeasurement across = Box(9.9, 0, 80 * std::numbers::pi / 180);
  std::swap(across.box.l, across.box.w);
  across.velocity = Vec3(9, 0, 0);
  across.velocity_covariance = Mat3::Identity() * 0.01;
  moving.Update(across);
  EXPECT_LT(moving.x()(3), 70 * std::numbers::pi / 180);
  EXPECT_GT(moving.x()(3), 0.0);
}

TEST(Kalman, ABoxGrownFromItsKeptFaceTellsTheSizeNotAMotion) {
  // A car along x at 10 m/s seen first by its front face: 1 m long boxes whose front is the car's
  // (x = 10 t + 2.25). Then its box is grown to 4.5 m from that face (best_view.hpp), which stays
  // where the track predicts its own front: every row's innovation is nil once the length
  // restarts (4.5 against the state's ~1 m, far beyond 3 σ), so the velocity is the prediction's
  // to rounding. Read as a centre instead (anchor_grown_boxes off), the centre jumps 1.75 m back
  // and the velocity drops.
  const auto run = [](bool anchor) {
    KalmanOptions o;
    o.anchor_grown_boxes = anchor;
    o.turn_model = false;
    const auto partial = [](double t) {
      BoxMeasurement m = Box(10 * t + 2.25 - 0.5, 0);
      m.box.l = 1.0;
      return m;
    };
    KalmanBox kf(partial(0), 0.0, o);
    for (int k = 1; k <= 10; ++k) {
      kf.Predict(0.1 * k);
      kf.Update(partial(0.1 * k));
    }
    kf.Predict(1.1);
    const Box3 pred = kf.box();
    BoxMeasurement grown;
    grown.box = pred;
    grown.box.l = 4.5;
    grown.box.bottom_center.x() = pred.bottom_center.x() + 0.5 * pred.l - 0.5 * grown.box.l;
    grown.score = kf.x()(7);
    grown.kept_face_length = Vec3(1, 0, 0);
    const Vec3 v_pred = kf.velocity();
    kf.Update(grown);
    return std::make_tuple(v_pred, kf.velocity(), kf.box());
  };
  const auto [v_pred, v_anchored, box_anchored] = run(true);
  EXPECT_GT(v_pred.x(), 9.5);   // the partial boxes' face moves at the car's speed
  EXPECT_NEAR(v_anchored.x(), v_pred.x(), 1e-9);
  EXPECT_NEAR(box_anchored.l, 4.5, 1e-9);
  const auto [v_pred_off, v_off, box_off] = run(false);
  EXPECT_LT(v_off.x(), v_pred_off.x() - 1.0);   // part of a 1.75 m jump read as motion, over 0.1 s
  EXPECT_LT(box_off.l, 4.0);                      // and the length follows its small σ slowly
}

TEST(Kalman, HeadingFlipIsCorrected) {
  KalmanOptions o;
  KalmanBox kf(Box(0, 0, 0.1), 0.0, o);
  kf.Predict(0.1);
  kf.Update(Box(0, 0, 0.1 + std::numbers::pi));  // the same box reported backwards
  EXPECT_NEAR(kf.x()(3), 0.1, 1e-6);
}

TEST(Tracker, BirthAssociationAndDeath) {
  TrackerOptions o;
  o.min_hits = 2;
  o.max_age = 1;
  Tracker tr(o);
  auto det = [](double x, double y, double t) {
    Detection d;
    d.box = Box(x, y).box;
    d.t = t;
    return d;
  };
  std::vector<int> ids;
  for (int k = 0; k < 5; ++k) {
    const double t = 0.1 * k;
    std::vector<Detection> dets = {det(10 + 1.0 * k, 0, t), det(30, 5 - 0.8 * k, t)};
    if (k >= 3) dets.pop_back();  // the second object leaves
    tr.Predict(t);
    const auto a = tr.Associate(dets);
    if (k > 0) {
      EXPECT_GE(a[0], 0) << "frame " << k;
      if (dets.size() > 1) {
        EXPECT_GE(a[1], 0) << "frame " << k;
      }
    }
    std::vector<BoxMeasurement> meas;
    for (const auto& d : dets) {
      BoxMeasurement m;
      m.box = d.box;
      meas.push_back(m);
    }
    tr.Update(a, meas, dets);
  }
  // One track left alive per object still seen (the other died after max_age misses), no new ids.
  ASSERT_EQ(tr.tracks().size(), 1u);
  EXPECT_EQ(tr.tracks()[0].id, 1);
  EXPECT_TRUE(tr.Reportable(tr.tracks()[0]));
  EXPECT_NEAR(tr.tracks()[0].kf.velocity().x(), 10.0, 1.0);  // 1 m per 0.1 s
}

namespace {
Detection Det(double x, double y, double l, double w) {
  Detection d;
  d.box = Box(x, y).box;
  d.box.l = l;
  d.box.w = w;
  return d;
}

// Tracks of 4.5 × 1.8 m cars at the given centres, seen once at t = 0 and predicted to t = 0.1.
Tracker ConfirmedTracks(const TrackerOptions& o, const std::vector<std::pair<double, double>>& centres) {
  Tracker tr(o);
  tr.Predict(0);
  std::vector<Detection> dets;
  std::vector<BoxMeasurement> meas;
  for (const auto& [x, y] : centres) {
    dets.push_back(Det(x, y, 4.5, 1.8));
    meas.push_back(Box(x, y));
  }
  tr.Update(tr.Associate(dets), meas, dets);
  tr.Predict(0.1);
  return tr;
}
}  // namespace

TEST(Tracker, TwoPartsOfAConfirmedTrackMergeIntoOneDetectionButAStrangerDoesNot) {
  // A confirmed car track at (10, 0), heading along x, 4.5 × 1.8 m. This frame the cluster
  // detector returns its front and rear halves (2 m boxes centred at x = 11.2 and 8.8, both inside
  // the predicted box) and, 3 m to the side, a pedestrian: the halves become one box spanning
  // x 7.8 … 12.2 (their union, 4.4 m long), the pedestrian stays.
  TrackerOptions o;
  o.min_hits = 1;
  Tracker tr = ConfirmedTracks(o, {{10, 0}});
  const auto out = tr.MergeSplitDetections({Det(11.2, 0.1, 2.0, 1.6), Det(10, 3, 0.6, 0.6), Det(8.8, -0.1, 2.0, 1.6)});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[0].box.bottom_center.y(), 3.0, 1e-12);   // the pedestrian, first and unchanged
  const Box3& m = out[1].box;
  EXPECT_NEAR(m.l, 4.4, 1e-9);
  EXPECT_NEAR(m.w, 1.8, 1e-9);   // y from −0.9 to 0.9
  EXPECT_NEAR(m.bottom_center.x(), 10.0, 1e-9);
  EXPECT_NEAR(m.bottom_center.y(), 0.0, 1e-9);
  // Two boxes whose union would be far longer than the track's are two objects: left alone.
  EXPECT_EQ(tr.MergeSplitDetections({Det(11.9, 0, 4.5, 1.8), Det(8.1, 0, 4.5, 1.8)}).size(), 2u);
  o.merge_split_detections = false;
  Tracker off(o);
  EXPECT_EQ(off.MergeSplitDetections({Det(11.2, 0.1, 2.0, 1.6), Det(8.8, -0.1, 2.0, 1.6)}).size(), 2u);
}

TEST(Tracker, APartAtTheEndOfAConfirmedTrackMergesWhenItsCentreIsWithinHalfTheSlack) {
  // The car track at (10, 0), 4.5 m long (x 7.75 … 12.25). A cyclist in front splits its cluster:
  // the rear 3 m (centre 8.9) and the front 0.6 m, centred at 12.4, 0.15 m beyond the predicted
  // box, well inside half the 1 m slack. Merged: x 7.4 … 12.7, 5.3 m ≤ 4.5 + 1 m. The same front
  // part 0.6 m beyond the box (centre 12.85) is not part of the car.
  TrackerOptions o;
  o.min_hits = 1;
  Tracker tr = ConfirmedTracks(o, {{10, 0}});
  const auto out = tr.MergeSplitDetections({Det(8.9, 0, 3.0, 1.8), Det(12.4, 0, 0.6, 1.6)});
  ASSERT_EQ(out.size(), 1u);
  EXPECT_NEAR(out[0].box.l, 5.3, 1e-9);
  EXPECT_NEAR(out[0].box.bottom_center.x(), 10.05, 1e-9);
  EXPECT_EQ(tr.MergeSplitDetections({Det(8.9, 0, 3.0, 1.8), Det(12.85, 0, 0.6, 1.6)}).size(), 2u);
  // A 0.1 m part centred at 12.8, 0.55 m past the end: its union (7.4 … 12.85, 5.45 m) would fit,
  // its centre does not.
  EXPECT_EQ(tr.MergeSplitDetections({Det(8.9, 0, 3.0, 1.8), Det(12.8, 0, 0.1, 1.6)}).size(), 2u);
  // Nor a cyclist just clear of its side: a box 0.6 m wide centred 1.3 m from the car's axis
  // (0.4 m past its side, within half the slack; union 2.5 m wide ≤ 1.8 + 1) that does not
  // overlap it. Nudged 0.15 m in, overlapping the car's side, it is taken as a part of the car.
  EXPECT_EQ(tr.MergeSplitDetections({Det(10, 0, 4.5, 1.8), Det(10.5, 1.3, 1.8, 0.6)}).size(), 2u);
  EXPECT_EQ(tr.MergeSplitDetections({Det(10, 0, 4.5, 1.8), Det(10.5, 1.15, 1.8, 0.6)}).size(), 1u);
  // Without the slack only centres inside the box itself merge.
  o.merge_slack_m = 0;
  EXPECT_EQ(ConfirmedTracks(o, {{10, 0}}).MergeSplitDetections({Det(8.9, 0, 3.0, 1.8), Det(12.4, 0, 0.6, 1.6)}).size(), 2u);
}

TEST(Tracker, OneClusterOverTwoConfirmedTracksIsSplitIntoTheirPredictions) {
  // Two confirmed cars 2.6 m apart (centres (10, 0) and (12.6, 2.6)); this frame one 7 × 5 m box
  // covers both predicted centres: it becomes the two predicted boxes. A box little larger than
  // one car that merely reaches the other's centre stays as it is.
  TrackerOptions o;
  o.min_hits = 1;
  Tracker tr = ConfirmedTracks(o, {{10, 0}, {12.6, 2.6}});
  const auto out = tr.MergeSplitDetections({Det(11.3, 1.3, 7.0, 5.0)});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[0].box.bottom_center.x(), 10.0, 1e-9);
  EXPECT_NEAR(out[1].box.bottom_center.y(), 2.6, 1e-9);
  EXPECT_NEAR(out[1].box.l, 4.5, 1e-9);
  EXPECT_EQ(tr.MergeSplitDetections({Det(11.0, 1.2, 4.5, 2.4)}).size(), 1u);   // 10.8 m² < 1.5 × 8.1 m²
}


TEST(Kalman, RefinedCentreCovarianceIsRotatedIntoTheWorld) {
  // A box heading along +y (yaw 90°): along its length is world y, across it world x.
  track::BoxMeasurement m;
  m.box.yaw = std::numbers::pi / 2;
  m.center_sigma_along_m = 0.5;
  Eigen::Matrix2d C = track::CenterCovarianceXY(m, 0.15);
  EXPECT_NEAR(C(0, 0), 0.15 * 0.15, 1e-12);
  EXPECT_NEAR(C(1, 1), 0.25, 1e-12);
  EXPECT_NEAR(C(0, 1), 0.0, 1e-12);
  m.refined_sigma_across_m = 0.08;   // both side edges seen
  C = track::CenterCovarianceXY(m, 0.15);
  EXPECT_NEAR(C(0, 0), 0.0064, 1e-12);
  EXPECT_NEAR(C(1, 1), 0.25, 1e-12);
}
