#include "odometry/frame_motion.hpp"

#include <algorithm>

namespace lidvel::odometry {

FrameMotion::FrameMotion(double t0, double t1, const Iso3& T0, const Iso3& T1) : t0_(t0), t1_(t1), T0_(T0), T1_(T1) {}

FrameMotion::FrameMotion(double t0, double t1, const Iso3& T0, const Iso3& T1, std::vector<Mat3> G)
    : t0_(t0), t1_(t1), T0_(T0), T1_(T1), G_(std::move(G)) {
  for (size_t j = 0; j + 1 < G_.size(); ++j) G_step_.push_back(LogSO3(G_[j].transpose() * G_[j + 1]));
  residual_ = LogSO3(G_.back().transpose() * T0_.linear().transpose() * T1_.linear());
}

FrameMotion FrameMotion::WithEnd(const Iso3& T1) const {
  return G_.empty() ? FrameMotion(t0_, t1_, T0_, T1) : FrameMotion(t0_, t1_, T0_, T1, G_);
}

Mat3 FrameMotion::Shape(double s) const {
  const double x = s * static_cast<double>(G_.size() - 1);
  const size_t j = std::min(static_cast<size_t>(x), G_.size() - 2);
  return G_[j] * ExpSO3((x - static_cast<double>(j)) * G_step_[j]);
}

Iso3 FrameMotion::At(double t) const {
  const double s = std::clamp((t - t0_) / (t1_ - t0_), 0.0, 1.0);
  const Vec3 p = (1 - s) * T0_.translation() + s * T1_.translation();
  if (G_.empty()) return MakePose(p, Slerp(T0_.linear(), T1_.linear(), s));
  return MakePose(p, T0_.linear() * Shape(s) * ExpSO3(s * residual_));
}

std::vector<Mat3> GyroIncrements(const std::vector<ImuSample>& imu, double t0, double t1, int n, const Vec3& bias) {
  std::vector<Mat3> G{Mat3::Identity()};
  for (int j = 1; j <= n; ++j) {
    const double a = t0 + (t1 - t0) * (j - 1) / n, b = t0 + (t1 - t0) * j / n;
    G.push_back(G.back() * IntegrateGyro(imu, a, b, bias));
  }
  return G;
}

std::vector<Vec3> Deskew(const std::vector<Vec3>& points, const std::vector<double>& dt, const FrameMotion& motion) {
  const Iso3 T1_inv = motion.end().inverse();
  std::vector<Vec3> out(points.size());
  // A Horizon frame holds ~24k points, each at its own time: one pose per point would be 24k
  // Rodrigues evaluations. Poses every 1/1000 of the frame, a point blended between the two
  // bracketing ones: exact for the translation (linear), and off by the square of the tiny
  // rotation step (20 °/s: 3.5e-5 rad a step, ~1e-8 m at 100 m) for the rotation.
  constexpr int kPoseSteps = 1000;
  std::vector<Iso3> table(kPoseSteps + 1);
  const double span = motion.t1() - motion.t0();
  for (int j = 0; j <= kPoseSteps; ++j) table[j] = T1_inv * motion.At(motion.t0() + span * j / kPoseSteps);
  for (size_t i = 0; i < points.size(); ++i) {
    const double x = std::clamp(dt[i] / span, 0.0, 1.0) * kPoseSteps;
    const int j = std::min(static_cast<int>(x), kPoseSteps - 1);
    const double u = x - j;
    // Between table entries the pose changes by a tiny increment: blending the two transformed
    // points is second order in it.
    out[i] = (1 - u) * (table[j] * points[i]) + u * (table[j + 1] * points[i]);
  }
  return out;
}

}  // namespace lidvel::odometry
