#include "track/kalman.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <numbers>

namespace lidvel::track {

KalmanBox::KalmanBox(const BoxMeasurement& m, double t, const KalmanOptions& o) : t_(t), o_(o) {
  x_.setZero();
  x_.segment<3>(0) = m.box.bottom_center;
  x_(3) = m.box.yaw;
  x_(4) = m.box.l;
  x_(5) = m.box.w;
  x_(6) = m.box.h;
  x_(7) = m.score;
  P_.setZero();
  const double sc = m.center_sigma_m > 0 ? m.center_sigma_m : o.box_center_sigma_m;
  P_.diagonal().segment<3>(0).setConstant(std::max(sc, m.center_sigma_along_m) * std::max(sc, m.center_sigma_along_m));
  P_(3, 3) = std::pow(o.box_yaw_sigma_deg * std::numbers::pi / 180, 2);
  P_.diagonal().segment<3>(4).setConstant(o.box_size_sigma_m * o.box_size_sigma_m);
  P_(7, 7) = o.score_sigma * o.score_sigma;
  if (o.turn_model) {
    omega_var_ = o.init_turn_rate_sigma_radps * o.init_turn_rate_sigma_radps;
    if (m.yaw_rate) {
      const double k = omega_var_ / (omega_var_ + m.yaw_rate_variance);
      omega_ = k * *m.yaw_rate;
      omega_var_ *= 1 - k;
      omega_measured_ = true;
    }
  }
  if (m.velocity) {
    x_.segment<3>(8) = *m.velocity;
    P_.block<3, 3>(8, 8) = m.velocity_covariance;
  } else {
    P_.block<3, 3>(8, 8) = Mat3::Identity() * o.init_velocity_sigma_mps * o.init_velocity_sigma_mps;
  }
}

void KalmanBox::Predict(double t) {
  const double dt = t - t_;
  t_ = t;
  if (dt == 0) return;
  StateCov F = StateCov::Identity();
  F.block<3, 3>(0, 8) = Mat3::Identity() * dt;
  if (o_.turn_model && omega_ != 0) {
    // Along the arc: the centre moves by the velocity turned halfway (the chord), the velocity and
    // the heading turn by ω dt.
    const Eigen::Matrix2d R = Eigen::Rotation2Dd(omega_ * dt).toRotationMatrix();
    const Eigen::Matrix2d Rh = Eigen::Rotation2Dd(0.5 * omega_ * dt).toRotationMatrix();
    F.block<2, 2>(0, 8) = Rh * dt;
    F.block<2, 2>(8, 8) = R;
    F(3, 3) = 1;
  }
  x_ = F * x_;
  if (o_.turn_model) x_(3) += omega_ * dt;
  x_(3) = WrapAngle(x_(3));
  // Discrete white-acceleration noise, per axis [dt⁴/4 dt³/2; dt³/2 dt²] σ_a².
  const double adt = std::abs(dt), qa = o_.accel_sigma_mps2 * o_.accel_sigma_mps2;
  StateCov Q = StateCov::Zero();
  for (int k = 0; k < 3; ++k) {
    Q(k, k) = qa * adt * adt * adt * adt / 4;
    Q(k, 8 + k) = Q(8 + k, k) = qa * adt * adt * adt / 2 * (dt > 0 ? 1 : -1);
    Q(8 + k, 8 + k) = qa * adt * adt;
  }
  Q(3, 3) = o_.yaw_rate_sigma_radps * o_.yaw_rate_sigma_radps * adt;
  for (int k = 4; k < 7; ++k) Q(k, k) = o_.size_sigma_mps * o_.size_sigma_mps * adt;
  if (o_.turn_model && omega_measured_) {
    // ω's uncertainty: the heading by σ_ω dt, the velocity across itself by σ_ω dt |v| — once ω
    // is measured; before, the white acceleration's noise stands for an unknown turn, as without
    // the turn model.
    const Eigen::Vector2d across(-x_(9), x_(8));
    Q(3, 3) += omega_var_ * dt * dt;
    Q.block<2, 2>(8, 8) += omega_var_ * dt * dt * across * across.transpose();
    Q.block<2, 2>(0, 0) += 0.25 * omega_var_ * dt * dt * dt * dt * across * across.transpose();
    omega_var_ = std::min(omega_var_ + o_.turn_rate_sigma_radps2 * o_.turn_rate_sigma_radps2 * adt,
                          o_.init_turn_rate_sigma_radps * o_.init_turn_rate_sigma_radps);
  }
  P_ = F * P_ * F.transpose() + Q;
}

Eigen::Matrix2d CenterCovarianceXY(const BoxMeasurement& m, double default_sigma_m) {
  const double sc = m.center_sigma_m > 0 ? m.center_sigma_m : default_sigma_m;
  const double along = m.refined_sigma_along_m > 0 ? m.refined_sigma_along_m : std::max(sc, m.center_sigma_along_m);
  const double across = m.refined_sigma_across_m > 0 ? m.refined_sigma_across_m : sc;
  const Eigen::Vector2d a = m.box.LengthAxis().head<2>(), b = m.box.WidthAxis().head<2>();
  return along * along * a * a.transpose() + across * across * b * b.transpose();
}

Mat3 HuberVelocityCovariance(const Vec3& e, const Mat3& P_v, const Mat3& R_v, double gate_chi2) {
  if (gate_chi2 <= 0) return R_v;
  const Mat3 S_v = P_v + R_v;
  const double d2 = e.dot(S_v.ldlt().solve(e));
  if (d2 <= gate_chi2) return R_v;
  const double d = std::sqrt(d2), k = std::sqrt(gate_chi2);
  return d / k * S_v - P_v;
}

void KalmanBox::Update(BoxMeasurement m) {
  if (o_.turn_model && m.yaw_rate) {
    const double k = omega_var_ / (omega_var_ + m.yaw_rate_variance);
    omega_ += k * (*m.yaw_rate - omega_);
    omega_var_ *= 1 - k;
    omega_measured_ = true;
  }
  // Heading flip: a box reported facing backwards is the same box; keep within ±90° of the state.
  double dyaw = WrapAngle(m.box.yaw - x_(3));
  if (std::abs(dyaw) > std::numbers::pi / 2) dyaw = WrapAngle(dyaw + std::numbers::pi);
  const int dim = m.velocity ? 11 : 8;
  Eigen::VectorXd z(dim), h(dim);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(dim, 11), R = Eigen::MatrixXd::Zero(dim, dim);
  for (int k = 0; k < 8; ++k) H(k, k) = 1;
  z.head<3>() = m.box.bottom_center;
  z(3) = x_(3) + dyaw;
  z(4) = m.box.l;
  z(5) = m.box.w;
  z(6) = m.box.h;
  z(7) = m.score;
  const double sc = m.center_sigma_m > 0 ? m.center_sigma_m : o_.box_center_sigma_m;
  R.topLeftCorner<2, 2>() = CenterCovarianceXY(m, o_.box_center_sigma_m);
  R(2, 2) = sc * sc;
  R(3, 3) = std::pow(o_.box_yaw_sigma_deg * std::numbers::pi / 180, 2);
  R.diagonal().segment<3>(4).setConstant(o_.box_size_sigma_m * o_.box_size_sigma_m);
  R(7, 7) = o_.score_sigma * o_.score_sigma;
  if (m.velocity) {
    for (int k = 0; k < 3; ++k) H(8 + k, 8 + k) = 1;
    z.tail<3>() = *m.velocity;
    R.bottomRightCorner<3, 3>() = m.velocity_covariance;
    // Heavy tails, Huber's M-estimator in the innovation's own metric: beyond the gate
    // (Mahalanobis distance d above k = √χ²₃) the measurement's weight is k/d, i.e. the velocity
    // innovation covariance S_v = P_v + R_v is inflated by d/k (R_v' = (d/k) S_v − P_v). The
    // velocity correction is then (k/d) of the plain one: its size stays that of a measurement at
    // the gate however far out the innovation lies — bounded, not redescending.
    R.bottomRightCorner<3, 3>() = HuberVelocityCovariance(*m.velocity - x_.segment<3>(8), P_.block<3, 3>(8, 8),
                                                          m.velocity_covariance, o_.velocity_gate_chi2);
  }
  h = H * x_;
  const Eigen::MatrixXd S = H * P_ * H.transpose() + R;
  const Eigen::MatrixXd K = P_ * H.transpose() * S.ldlt().solve(Eigen::MatrixXd::Identity(dim, dim));
  x_ += K * (z - h);
  x_(3) = WrapAngle(x_(3));
  // Joseph form: stays symmetric positive definite with the small velocity covariances.
  const StateCov IKH = StateCov::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
}

void KalmanBox::UpdateVelocityInPlane(const Eigen::Matrix<double, 2, 3>& B, const Vec3& v, const Mat3& covariance) {
  Eigen::Matrix<double, 2, 11> H = Eigen::Matrix<double, 2, 11>::Zero();
  H.block<2, 3>(0, 8) = B;
  const Eigen::Matrix2d R = B * covariance * B.transpose();
  const Eigen::Matrix2d S = H * P_ * H.transpose() + R;
  const Eigen::Matrix<double, 11, 2> K = P_ * H.transpose() * S.inverse();
  x_ += K * (B * v - H * x_);
  x_(3) = WrapAngle(x_(3));
  const StateCov IKH = StateCov::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * R * K.transpose();
}

Box3 KalmanBox::box() const {
  Box3 b;
  b.bottom_center = x_.segment<3>(0);
  b.yaw = x_(3);
  b.l = x_(4);
  b.w = x_(5);
  b.h = x_(6);
  return b;
}

KalmanBox UpdatedInPlaneAt(KalmanBox k, double t_measurement, const Eigen::Matrix<double, 2, 3>& B, const Vec3& v,
                           const Mat3& covariance, double t_now) {
  k.Predict(t_measurement);
  k.UpdateVelocityInPlane(B, v, covariance);
  k.Predict(t_now);
  return k;
}

}  // namespace lidvel::track
