#pragma once
// The lidar's inertial unit (SPEC §9): body-frame angular rate and specific force. The odometry
// uses the gyro only: integrated over a frame it gives the rotation that the constant-velocity
// guess gets wrong in a fast turn, and the 81.7° field of view of a Horizon holds too little
// structure across the direction of travel to pin the yaw by registration alone.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::odometry {

struct ImuSample {
  double t = 0;                   // seconds, the lidar frames' clock
  Vec3 gyro = Vec3::Zero();       // rad/s, body frame
  Vec3 accel = Vec3::Zero();      // m/s², body frame, specific force (reads +9.81 up at rest)
};

// R_B(t_a)ᵀ R_B(t_b): the body rotation from t_a to t_b, integrating (ω − bias) over the samples
// with the rate linearly interpolated between them (piecewise-linear ω, each sub-interval's
// increment exp(ω̄ dt) with ω̄ the sub-interval's mean rate: exact for a constant rate, second
// order otherwise). Throws RangeError when the samples do not bracket [t_a, t_b].
Mat3 IntegrateGyro(const std::vector<ImuSample>& samples, double t_a, double t_b, const Vec3& gyro_bias = Vec3::Zero());

// The samples' angular rate interpolated at t (RangeError outside them).
Vec3 GyroAt(const std::vector<ImuSample>& samples, double t);

bool ImuCovers(const std::vector<ImuSample>& samples, double t_a, double t_b);

}  // namespace lidvel::odometry
