#pragma once
// The vehicle's motion inside one frame, T_W_B(t) for t in [t0, t1], from its two end poses:
// translation linear in time; rotation at a constant rate (slerp) or, with the lidar's IMU, the
// gyro-integrated rotation G(t0, t) with the residual to the end pose spread linearly,
//   R(t) = R0 G(t0, t) exp(s log(G(t0, t1)ᵀ R0ᵀ R1)),  s = (t − t0)/(t1 − t0),
// so that R(t1) = R1 exactly and the gyro shapes what happens in between (its bias only tilts
// the shape by bias × frame time, which the residual absorbs at the end).
#include <vector>

#include "geometry/pose_stream.hpp"
#include "odometry/imu.hpp"

namespace lidvel::odometry {

class FrameMotion {
 public:
  // Constant rate between the end poses.
  FrameMotion(double t0, double t1, const Iso3& T_W_B0, const Iso3& T_W_B1);
  // Gyro-shaped: `gyro_increments[j]` is G(t0, t0 + j (t1 − t0)/n), j = 0..n (n ≥ 1).
  FrameMotion(double t0, double t1, const Iso3& T_W_B0, const Iso3& T_W_B1, std::vector<Mat3> gyro_increments);

  Iso3 At(double t) const;   // clamped to [t0, t1]
  double t0() const { return t0_; }
  double t1() const { return t1_; }
  const Iso3& start() const { return T0_; }
  const Iso3& end() const { return T1_; }
  // The same frame with another end pose (the gyro shape kept).
  FrameMotion WithEnd(const Iso3& T_W_B1) const;

 private:
  Mat3 Shape(double s) const;   // G(t0, t), interpolated between the increments
  double t0_, t1_;
  Iso3 T0_, T1_;
  std::vector<Mat3> G_;         // empty: constant rate
  std::vector<Vec3> G_step_;    // log(G_jᵀ G_{j+1})
  Vec3 residual_ = Vec3::Zero();
};

// The gyro increments a FrameMotion takes, n sub-intervals over [t0, t1] (RangeError when the
// samples miss the frame).
std::vector<Mat3> GyroIncrements(const std::vector<ImuSample>& imu, double t0, double t1, int n, const Vec3& gyro_bias);

// Each point p_i (body frame, time t0 + dt_i) to the body frame at the frame end:
// T_W_B(t1)⁻¹ T_W_B(t_i) p_i.
std::vector<Vec3> Deskew(const std::vector<Vec3>& points_body, const std::vector<double>& dt, const FrameMotion& motion);

}  // namespace lidvel::odometry
