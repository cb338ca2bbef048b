#include "fusion/fusion.hpp"

#include <Eigen/Dense>

namespace lidvel::fusion {

Eigen::Matrix<double, 2, 3> TangentBasis(const Vec3& r_in) {
  const Vec3 r = r_in.normalized();
  // Any vector not parallel to r seeds the basis; z is safe unless r is near vertical.
  const Vec3 seed = std::abs(r.z()) < 0.9 ? Vec3::UnitZ() : Vec3::UnitX();
  const Vec3 e1 = r.cross(seed).normalized();
  const Vec3 e2 = r.cross(e1);
  Eigen::Matrix<double, 2, 3> B;
  B.row(0) = e1.transpose();
  B.row(1) = e2.transpose();
  return B;
}

Gaussian3 FuseInformation(const Gaussian3& l, const Gaussian3& c, const Vec3& radial) {
  const Eigen::Matrix<double, 2, 3> B = TangentBasis(radial);
  const Eigen::Matrix2d Sc = B * c.covariance * B.transpose();
  const Mat3 info_c = B.transpose() * Sc.inverse() * B;
  const Mat3 info_l = l.covariance.inverse();
  Gaussian3 f;
  f.covariance = (info_l + info_c).inverse();
  f.covariance = 0.5 * (f.covariance + f.covariance.transpose());
  f.mean = f.covariance * (info_l * l.mean + info_c * c.mean);
  return f;
}

Gaussian3 AcrossTheLineOfSight(const Gaussian3& c, const Vec3& radial, double radial_sigma_mps) {
  const Eigen::Matrix<double, 2, 3> B = TangentBasis(radial);
  const Vec3 r = radial.normalized();
  Gaussian3 f;
  f.mean = c.mean;
  f.covariance = B.transpose() * (B * c.covariance * B.transpose()) * B + radial_sigma_mps * radial_sigma_mps * r * r.transpose();
  return f;
}

Gaussian4 FuseWithYawRate(const Gaussian4& l, const Gaussian3& c, const Vec3& radial, const Vec3& lever) {
  const Eigen::Matrix<double, 2, 3> B = TangentBasis(radial);
  Eigen::Matrix<double, 2, 4> H;
  H.leftCols<3>() = B;
  H.col(3) = B * Vec3::UnitZ().cross(Vec3(lever.x(), lever.y(), 0));
  const Eigen::Matrix2d Sc_inv = (B * c.covariance * B.transpose()).inverse();
  const Eigen::Matrix4d info_l = l.covariance.inverse();
  Gaussian4 f;
  f.covariance = (info_l + H.transpose() * Sc_inv * H).inverse();
  f.covariance = 0.5 * (f.covariance + f.covariance.transpose());
  f.mean = f.covariance * (info_l * l.mean + H.transpose() * Sc_inv * (B * c.mean));
  return f;
}

Gaussian3 FusePaper(const Gaussian3& l, const Gaussian3& c, const Vec3& radial) {
  const Vec3 r = radial.normalized();
  const Eigen::Matrix<double, 2, 3> B = TangentBasis(r);
  const Eigen::Matrix2d Sl = B * l.covariance * B.transpose(), Sc = B * c.covariance * B.transpose();
  const Eigen::Matrix2d K = Sl * (Sl + Sc).inverse();
  const Eigen::Vector2d vl = B * l.mean, vc = B * c.mean;
  const Eigen::Vector2d vt = vl + K * (vc - vl);
  const Eigen::Matrix2d St = (Eigen::Matrix2d::Identity() - K) * Sl;
  Gaussian3 f;
  f.mean = r * r.dot(l.mean) + B.transpose() * vt;
  // Radial variance from the lidar, tangential from the gain; no cross terms (the paper's model).
  f.covariance = r * (r.transpose() * l.covariance * r) * r.transpose() + B.transpose() * St * B;
  return f;
}

}  // namespace lidvel::fusion
