#include "velocity/centroid.hpp"

#include <Eigen/LU>

namespace lidvel::velocity {

Vec3 CentroidVelocity(const Vec3& c_prev, double t_prev, const Vec3& c, double t) { return (c - c_prev) / (t - t_prev); }

void CombineWithCentroid(const Vec3& v_lidar, const Mat3& cov_lidar, const Vec3& v_centroid, double sigma, Vec3* v, Mat3* cov) {
  const Mat3 info_c = Mat3::Identity() / (sigma * sigma);
  const Mat3 info_l = cov_lidar.inverse();
  *cov = (info_l + info_c).inverse();
  *v = *cov * (info_l * v_lidar + info_c * v_centroid);
}

}  // namespace lidvel::velocity
