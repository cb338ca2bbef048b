#pragma once
// SO(3) and SE(3) helpers over Eigen: the exponential/logarithm maps (Rodrigues), slerp, and the
// roll-pitch-yaw convention of SPEC §2 (R = Rz(yaw) Ry(pitch) Rx(roll)).
#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lidvel {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Iso3 = Eigen::Isometry3d;

Mat3 Hat(const Vec3& w);
Mat3 ExpSO3(const Vec3& w);       // Rodrigues' formula
Vec3 LogSO3(const Mat3& R);       // inverse of ExpSO3, angle in [0, pi]
// R_a exp(s log(R_a^T R_b)): constant-rate rotation from R_a (s = 0) to R_b (s = 1).
Mat3 Slerp(const Mat3& R_a, const Mat3& R_b, double s);
// Translation linear, rotation slerp.
Iso3 Interpolate(const Iso3& T_a, const Iso3& T_b, double s);

Mat3 RotationFromRpyDeg(double roll_deg, double pitch_deg, double yaw_deg);
Iso3 MakePose(const Vec3& xyz, const Mat3& R);
// 16 numbers of a row-major 4x4; the rotation block's rounding is re-orthonormalised, a mirror
// throws std::invalid_argument.
Iso3 PoseFromRowMajor(const double* m16);
void PoseToRowMajor(const Iso3& T, double* m16);
double YawOf(const Mat3& R);                  // heading of the x axis in the world xy plane
double WrapAngle(double a);                   // to (-pi, pi]

constexpr double kDegToRad = 0.017453292519943295;

}  // namespace lidvel
