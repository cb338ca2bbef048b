#include "geometry/so3.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace lidvel {

// Below this angle the series expansions replace sin(θ)/θ and (1 − cos θ)/θ², whose direct
// evaluation loses all digits; 1e-8 rad keeps the truncation error under 1e-16.
constexpr double kSmallAngle = 1e-8;

Mat3 Hat(const Vec3& w) {
  Mat3 W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return W;
}

Mat3 ExpSO3(const Vec3& w) {
  const double theta = w.norm();
  const Mat3 W = Hat(w);
  if (theta < kSmallAngle) return Mat3::Identity() + W + 0.5 * W * W;
  return Mat3::Identity() + (std::sin(theta) / theta) * W +
         ((1.0 - std::cos(theta)) / (theta * theta)) * W * W;
}

Vec3 LogSO3(const Mat3& R) {
  const double c = std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0);
  const double theta = std::acos(c);
  const Vec3 v(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  if (theta < kSmallAngle) return 0.5 * v;
  if (std::numbers::pi - theta < 1e-6) {
    // Near pi the antisymmetric part vanishes; take the axis from the symmetric part.
    const Mat3 B = 0.5 * (R + Mat3::Identity());
    int k = 0;
    B.diagonal().maxCoeff(&k);
    Vec3 axis = B.col(k) / std::sqrt(std::max(B(k, k), 1e-300));
    if (axis.dot(v) < 0) axis = -axis;
    return theta * axis.normalized();
  }
  return (theta / (2.0 * std::sin(theta))) * v;
}

Mat3 Slerp(const Mat3& R_a, const Mat3& R_b, double s) {
  return R_a * ExpSO3(s * LogSO3(R_a.transpose() * R_b));
}

Iso3 Interpolate(const Iso3& T_a, const Iso3& T_b, double s) {
  return MakePose((1.0 - s) * T_a.translation() + s * T_b.translation(),
                  Slerp(T_a.linear(), T_b.linear(), s));
}

Mat3 RotationFromRpyDeg(double roll_deg, double pitch_deg, double yaw_deg) {
  return (Eigen::AngleAxisd(yaw_deg * kDegToRad, Vec3::UnitZ()) *
          Eigen::AngleAxisd(pitch_deg * kDegToRad, Vec3::UnitY()) *
          Eigen::AngleAxisd(roll_deg * kDegToRad, Vec3::UnitX()))
      .toRotationMatrix();
}

Iso3 MakePose(const Vec3& xyz, const Mat3& R) {
  Iso3 T = Iso3::Identity();
  T.linear() = R;
  T.translation() = xyz;
  return T;
}

Iso3 PoseFromRowMajor(const double* m) {
  Mat4 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m[4 * r + c];
  Iso3 T = Iso3::Identity();
  // Re-orthonormalise: files carry printed decimals, and slerp needs a true rotation.
  Eigen::JacobiSVD<Mat3> svd(M.block<3, 3>(0, 0), Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Mat3 R = svd.matrixU() * svd.matrixV().transpose();
  // An improper block (a mirror) has no nearest rotation worth the name: negating it would turn a
  // z-flip into a 180° yaw. Readers validate their matrices first; this is the last guard.
  if (R.determinant() < 0) throw std::invalid_argument("PoseFromRowMajor: the rotation block is a mirror (determinant < 0)");
  T.linear() = R;
  T.translation() = M.block<3, 1>(0, 3);
  return T;
}

void PoseToRowMajor(const Iso3& T, double* m) {
  const Mat4 M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m[4 * r + c] = M(r, c);
}

double YawOf(const Mat3& R) { return std::atan2(R(1, 0), R(0, 0)); }

double WrapAngle(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a <= 0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

}  // namespace lidvel
