#include "track/kalman.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

namespace lidvel::track {

namespace {

using Model = KalmanBox::Model;

// Huber's inflation of a velocity innovation e: d/k beyond the gate (d² = eᵀ S_v⁻¹ e, k = √gate), else 1.
double HuberFactor(const Vec3& e, const Mat3& P_v, const Mat3& R_v, double gate_chi2) {
  if (gate_chi2 <= 0) return 1;
  const Mat3 S_v = P_v + R_v;
  const double d2 = e.dot(S_v.ldlt().solve(e));
  return d2 <= gate_chi2 ? 1.0 : std::sqrt(d2 / gate_chi2);
}

Model Initial(const BoxMeasurement& m, const KalmanOptions& o, bool turn) {
  Model f;
  f.turn = turn;
  State& x = f.x;
  StateCov& P = f.P;
  x.setZero();
  x.segment<3>(0) = m.box.bottom_center;
  x(3) = m.box.yaw;
  x(4) = m.box.l;
  x(5) = m.box.w;
  x(6) = m.box.h;
  x(7) = m.score;
  P.setZero();
  const double sc = m.center_sigma_m > 0 ? m.center_sigma_m : o.box_center_sigma_m;
  P.diagonal().segment<3>(0).setConstant(std::max(sc, m.center_sigma_along_m) * std::max(sc, m.center_sigma_along_m));
  P(3, 3) = std::pow(o.box_yaw_sigma_deg * std::numbers::pi / 180, 2);
  P.diagonal().segment<3>(4).setConstant(o.box_size_sigma_m * o.box_size_sigma_m);
  P(7, 7) = o.score_sigma * o.score_sigma;
  const std::optional<Vec3>& v = turn && m.turn_velocity ? m.turn_velocity : m.velocity;
  if (v) {
    x.segment<3>(8) = *v;
    P.block<3, 3>(8, 8) = turn && m.turn_velocity ? m.turn_velocity_covariance : m.velocity_covariance;
  } else {
    P.block<3, 3>(8, 8) = Mat3::Identity() * o.init_velocity_sigma_mps * o.init_velocity_sigma_mps;
  }
  if (!turn) return f;
  const double prior = o.init_turn_rate_sigma_radps * o.init_turn_rate_sigma_radps;
  P(kYawRateIndex, kYawRateIndex) = prior;
  if (!m.yaw_rate || !m.turn_velocity) return f;
  // A joint (v, ω) measurement with ω's prior N(0, σ₀²) — the prior taken as a measurement of ω = 0.
  const JointTurn j = JointTurnOf(m);
  Eigen::Vector4d xv = j.mean;
  Eigen::Matrix4d C = j.covariance;
  const Eigen::Vector4d k = C.col(3) / (C(3, 3) + prior);
  xv -= k * xv(3);
  C -= k * C.row(3);
  x.segment<3>(8) = xv.head<3>();
  x(kYawRateIndex) = xv(3);
  P.block<4, 4>(8, 8) = 0.5 * (C + C.transpose());
  return f;
}

void Predict(Model& f, double dt, const KalmanOptions& o) {
  State& x = f.x;
  StateCov F = StateCov::Identity();
  F.block<3, 3>(0, 8) = Mat3::Identity() * dt;
  if (f.turn) {
    // Along the arc: the centre moves by the velocity turned halfway (the chord), the velocity and
    // the heading turn by ω dt; F holds the Jacobians, ∂R(φ)v/∂φ = R(φ) J v with J = [0 −1; 1 0].
    const double w = x(kYawRateIndex);
    const Eigen::Matrix2d R = Eigen::Rotation2Dd(w * dt).toRotationMatrix();
    const Eigen::Matrix2d Rh = Eigen::Rotation2Dd(0.5 * w * dt).toRotationMatrix();
    const Eigen::Vector2d v = x.segment<2>(8), Jv(-v.y(), v.x());
    F.block<2, 2>(0, 8) = Rh * dt;
    F.block<2, 1>(0, kYawRateIndex) = 0.5 * dt * dt * Rh * Jv;
    F(3, kYawRateIndex) = dt;
    F.block<2, 2>(8, 8) = R;
    F.block<2, 1>(8, kYawRateIndex) = dt * R * Jv;
    x.segment<2>(0) += dt * Rh * v;
    x(2) += dt * x(10);
    x(3) += w * dt;
    x.segment<2>(8) = R * v;
  } else {
    x = F * x;
  }
  x(3) = WrapAngle(x(3));
  // Discrete white-acceleration noise, per axis [dt⁴/4 dt³/2; dt³/2 dt²] σ_a².
  const double adt = std::abs(dt), qa = o.accel_sigma_mps2 * o.accel_sigma_mps2;
  StateCov Q = StateCov::Zero();
  for (int k = 0; k < 3; ++k) {
    Q(k, k) = qa * adt * adt * adt * adt / 4;
    Q(k, 8 + k) = Q(8 + k, k) = qa * adt * adt * adt / 2 * (dt > 0 ? 1 : -1);
    Q(8 + k, 8 + k) = qa * adt * adt;
  }
  Q(3, 3) = o.yaw_rate_sigma_radps * o.yaw_rate_sigma_radps * adt;
  for (int k = 4; k < 7; ++k) Q(k, k) = o.size_sigma_mps * o.size_sigma_mps * adt;
  if (f.turn) Q(kYawRateIndex, kYawRateIndex) = o.turn_rate_sigma_radps2 * o.turn_rate_sigma_radps2 * adt;
  f.P = F * f.P * F.transpose() + Q;
  if (f.turn) {
    // ω's σ never beyond init_turn_rate_sigma_radps: its row and column scaled (P stays PSD).
    const double cap = o.init_turn_rate_sigma_radps * o.init_turn_rate_sigma_radps, var = f.P(kYawRateIndex, kYawRateIndex);
    if (var > cap) {
      const double k = std::sqrt(cap / var);
      f.P.row(kYawRateIndex) *= k;
      f.P.col(kYawRateIndex) *= k;
    }
  }
}

// Whether a box `dyaw` from the state's heading restarts it (box_reorient_deg): when the track's
// motion does not tell its axes (its horizontal speed within 3 σ of 0, χ²₂ 99 %: 9.21), or when
// the box lies along the motion (within box_reorient_deg of it, either way) — a moving car's
// fragment boxed across its motion is a bad box, not a new heading.
bool Reorients(const State& x, const StateCov& P, double dyaw, const KalmanOptions& o) {
  const double limit = o.box_reorient_deg * std::numbers::pi / 180;
  if (!(std::abs(dyaw) > limit)) return false;
  const Eigen::Vector2d v = x.segment<2>(8);
  const Eigen::LDLT<Eigen::Matrix2d> Pv(P.block<2, 2>(8, 8));
  if (Pv.info() != Eigen::Success || !(Pv.vectorD().minCoeff() > 0) || v.dot(Pv.solve(v)) < 9.21) return true;
  double off = WrapAngle(x(3) + dyaw - std::atan2(v.y(), v.x()));
  if (std::abs(off) > std::numbers::pi / 2) off = WrapAngle(off + std::numbers::pi);
  return std::abs(off) <= limit;
}

// A box grown from a kept face to more than the state's extent by 3 σ of their difference: the
// state's extent came from partial views. It restarts at the measured one, the state's centre
// moved with it so that its own face at the kept side stays where it was (the growth is no motion).
void RestartGrownExtents(Model& f, const BoxMeasurement& m, const KalmanOptions& o) {
  const double r = o.box_size_sigma_m * o.box_size_sigma_m;
  const struct {
    int k;   // the state's row: l, w
    double want;
    Eigen::Vector2d face;
  } axes[2] = {{4, m.box.l, m.kept_face_length.head<2>()}, {5, m.box.w, m.kept_face_width.head<2>()}};
  for (const auto& [k, want, face] : axes) {
    if (face.squaredNorm() == 0) continue;
    const double grow = want - f.x(k);
    if (!(grow > 3 * std::sqrt(f.P(k, k) + r))) continue;
    f.x.head<2>() -= 0.5 * grow * face;
    f.x(k) = want;
    f.P.row(k).setZero();
    f.P.col(k).setZero();
    f.P(k, k) = r;
  }
}

void Update(Model& f, const BoxMeasurement& m, const KalmanOptions& o) {
  State& x = f.x;
  StateCov& P = f.P;
  // Heading flip: a box reported facing backwards is the same box; keep within ±90° of the state.
  double dyaw = WrapAngle(m.box.yaw - x(3));
  if (std::abs(dyaw) > std::numbers::pi / 2) dyaw = WrapAngle(dyaw + std::numbers::pi);
  // A box turned this far from the state is another view of the object's axes (a fragment's face
  // taken for its length), not a turn: the heading restarts from it and tells nothing of ω.
  const bool reoriented = Reorients(x, P, dyaw, o);
  if (reoriented) {
    x(3) = WrapAngle(x(3) + dyaw);
    P.row(3).setZero();
    P.col(3).setZero();
    P(3, 3) = std::pow(o.box_yaw_sigma_deg * std::numbers::pi / 180, 2);
  }
  if (o.anchor_grown_boxes) RestartGrownExtents(f, m, o);
  // The turning filter takes the centre's velocity with ω when the lidar measured them together.
  const bool joint = f.turn && m.turn_velocity && m.yaw_rate;
  const std::optional<Vec3>& velocity = joint ? m.turn_velocity : m.velocity;
  const Mat3& velocity_covariance = joint ? m.turn_velocity_covariance : m.velocity_covariance;
  static_assert(kYawRateIndex == 11, "(v, ω) is the state's block 8…11");
  const int dim = (velocity ? 11 : 8) + (joint ? 1 : 0);
  Eigen::VectorXd z(dim), h(dim);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, State::RowsAtCompileTime), R = Eigen::MatrixXd::Zero(dim, dim);
  for (int k = 0; k < 8; ++k) H(k, k) = 1;
  z.head<3>() = m.box.bottom_center;
  if (o.anchor_grown_boxes) {
    // The kept faces: z = c + (l/2) a_l + (w/2) a_w, h = x + (x_l/2) a_l + (x_w/2) a_w.
    z.head<2>() += 0.5 * m.box.l * m.kept_face_length.head<2>() + 0.5 * m.box.w * m.kept_face_width.head<2>();
    H.block<2, 1>(0, 4) = 0.5 * m.kept_face_length.head<2>();
    H.block<2, 1>(0, 5) = 0.5 * m.kept_face_width.head<2>();
  }
  z(3) = x(3) + dyaw;
  z(4) = m.box.l;
  z(5) = m.box.w;
  z(6) = m.box.h;
  z(7) = m.score;
  const double sc = m.center_sigma_m > 0 ? m.center_sigma_m : o.box_center_sigma_m;
  R.topLeftCorner<2, 2>() = CenterCovarianceXY(m, o.box_center_sigma_m);
  R(2, 2) = sc * sc;
  R(3, 3) = std::pow(o.box_yaw_sigma_deg * std::numbers::pi / 180, 2);
  if (reoriented) {   // the heading row carries nothing: the state took it
    H(3, 3) = 0;
    z(3) = 0;
    R(3, 3) = 1;
  }
  R.diagonal().segment<3>(4).setConstant(o.box_size_sigma_m * o.box_size_sigma_m);
  R(7, 7) = o.score_sigma * o.score_sigma;
  if (velocity) {
    // The velocity in rows 8…10, and ω with it in row 11 (one joint measurement): state rows 8…8+n.
    const int n = joint ? 4 : 3;
    Eigen::MatrixXd Rv(n, n);
    if (joint) {
      const JointTurn j = JointTurnOf(m);
      z.segment<4>(8) = j.mean;
      Rv = j.covariance;
    } else {
      z.segment<3>(8) = *velocity;
      Rv = velocity_covariance;
    }
    for (int r = 0; r < n; ++r) H(8 + r, 8 + r) = 1;
    const Eigen::MatrixXd Pv = P.block(8, 8, n, n);
    // Heavy tails, Huber's M-estimator in the innovation's own metric: beyond the gate
    // (Mahalanobis distance d of the velocity above k = √χ²₃) the measurement's weight is k/d,
    // i.e. its innovation covariance S = P + R is inflated by d/k (R' = (d/k) S − P). The
    // velocity correction is then (k/d) of the plain one: its size stays that of a measurement at
    // the gate however far out the innovation lies — bounded, not redescending.
    const double g = HuberFactor(*velocity - x.segment<3>(8), P.block<3, 3>(8, 8), velocity_covariance, o.velocity_gate_chi2);
    R.block(8, 8, n, n) = g == 1 ? Rv : Eigen::MatrixXd(g * (Pv + Rv) - Pv);
  }
  h = H * x;
  const Eigen::MatrixXd S = H * P * H.transpose() + R;
  const Eigen::MatrixXd K = P * H.transpose() * S.ldlt().solve(Eigen::MatrixXd::Identity(dim, dim));
  x += K * (z - h);
  x(3) = WrapAngle(x(3));
  // Joseph form: stays symmetric positive definite with the small velocity covariances.
  const StateCov IKH = StateCov::Identity() - K * H;
  P = IKH * P * IKH.transpose() + K * R * K.transpose();
}

void UpdateInPlane(Model& f, const Eigen::Matrix<double, 2, 3>& B, const Vec3& v, const Mat3& covariance, const Vec3& lever) {
  Eigen::Matrix<double, 2, State::RowsAtCompileTime> H = Eigen::Matrix<double, 2, State::RowsAtCompileTime>::Zero();
  H.block<2, 3>(0, 8) = B;
  if (f.turn) H.col(kYawRateIndex) = B * Vec3::UnitZ().cross(Vec3(lever.x(), lever.y(), 0));
  const Eigen::Matrix2d R = B * covariance * B.transpose();
  const Eigen::Matrix2d S = H * f.P * H.transpose() + R;
  const Eigen::Matrix<double, State::RowsAtCompileTime, 2> K = f.P * H.transpose() * S.inverse();
  f.x += K * (B * v - H * f.x);
  f.x(3) = WrapAngle(f.x(3));
  const StateCov IKH = StateCov::Identity() - K * H;
  f.P = IKH * f.P * IKH.transpose() + K * R * K.transpose();
}

}  // namespace

KalmanBox::KalmanBox(const BoxMeasurement& m, double t, const KalmanOptions& o) : cv_(Initial(m, o, false)), t_(t), o_(o) {
  if (o.turn_model) ct_ = Initial(m, o, true);
  Select();
}

void KalmanBox::Select() {
  turning_ = ct_ && ct_->x(kYawRateIndex) * ct_->x(kYawRateIndex) >= o_.turn_significance_chi2 * ct_->P(kYawRateIndex, kYawRateIndex) &&
             ct_->P(kYawRateIndex, kYawRateIndex) > 0;
}

void KalmanBox::Predict(double t) {
  const double dt = t - t_;
  t_ = t;
  if (dt == 0) return;
  track::Predict(cv_, dt, o_);
  if (ct_) track::Predict(*ct_, dt, o_);
  Select();
}

void KalmanBox::Update(BoxMeasurement m) {
  track::Update(cv_, m, o_);
  if (ct_) track::Update(*ct_, m, o_);
  Select();
}

void KalmanBox::UpdateVelocityInPlane(const Eigen::Matrix<double, 2, 3>& B, const Vec3& v, const Mat3& covariance,
                                      const std::optional<SurfaceVelocity>& surface) {
  UpdateInPlane(cv_, B, v, covariance, Vec3::Zero());
  if (ct_) UpdateInPlane(*ct_, B, surface ? surface->v : v, covariance, surface ? surface->lever : Vec3::Zero());
  Select();
}

Eigen::Matrix2d CenterCovarianceXY(const BoxMeasurement& m, double default_sigma_m) {
  const double sc = m.center_sigma_m > 0 ? m.center_sigma_m : default_sigma_m;
  const double along = m.refined_sigma_along_m > 0 ? m.refined_sigma_along_m : std::max(sc, m.center_sigma_along_m);
  const double across = m.refined_sigma_across_m > 0 ? m.refined_sigma_across_m : sc;
  const Eigen::Vector2d a = m.box.LengthAxis().head<2>(), b = m.box.WidthAxis().head<2>();
  return along * along * a * a.transpose() + across * across * b * b.transpose();
}

JointTurn JointTurnOf(const BoxMeasurement& m) {
  JointTurn j;
  j.mean << *m.turn_velocity, *m.yaw_rate;
  j.covariance << m.turn_velocity_covariance, m.velocity_yaw_covariance, m.velocity_yaw_covariance.transpose(), m.yaw_rate_variance;
  return j;
}

void SetJointTurn(BoxMeasurement& m, const JointTurn& j) {
  m.turn_velocity = j.mean.head<3>();
  m.turn_velocity_covariance = j.covariance.topLeftCorner<3, 3>();
  m.yaw_rate = j.mean(3);
  m.yaw_rate_variance = j.covariance(3, 3);
  m.velocity_yaw_covariance = j.covariance.block<3, 1>(0, 3);
}

Mat3 HuberVelocityCovariance(const Vec3& e, const Mat3& P_v, const Mat3& R_v, double gate_chi2) {
  const double f = HuberFactor(e, P_v, R_v, gate_chi2);
  if (f == 1) return R_v;
  return f * (P_v + R_v) - P_v;
}

Box3 KalmanBox::box() const {
  const State& s = x();
  Box3 b;
  b.bottom_center = s.segment<3>(0);
  b.yaw = s(3);
  b.l = s(4);
  b.w = s(5);
  b.h = s(6);
  return b;
}

KalmanBox UpdatedInPlaneAt(KalmanBox k, double t_measurement, const Eigen::Matrix<double, 2, 3>& B, const Vec3& v,
                           const Mat3& covariance, double t_now, const std::optional<SurfaceVelocity>& surface) {
  k.Predict(t_measurement);
  k.UpdateVelocityInPlane(B, v, covariance, surface);
  k.Predict(t_now);
  return k;
}

}  // namespace lidvel::track
