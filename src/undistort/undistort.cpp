#include "undistort/undistort.hpp"

#include <algorithm>
#include <cmath>

#include "velocity/lidar_velocity.hpp"

namespace lidvel::undistort {

bool FastEnough(const Eigen::Vector2d& v, const Eigen::Matrix2d& P, const UndistortOptions& o) {
  const double speed = v.norm();
  if (!(speed > 0)) return false;
  const double sigma = std::sqrt(std::max(0.0, v.dot(P * v))) / speed;
  const Eigen::LDLT<Eigen::Matrix2d> ldlt(P);
  const double significance = ldlt.info() == Eigen::Success ? v.dot(ldlt.solve(v)) : 0.0;
  return speed - o.moving_speed_margin_sigma * sigma >= o.moving_speed_mps && significance >= o.moving_significance_chi2;
}

double ReferenceTime(const UndistortOptions& o, double t0, double t1) {
  switch (o.reference) {
    case UndistortOptions::Reference::kFrameStart: return t0;
    case UndistortOptions::Reference::kFrameEnd: return t1;
    case UndistortOptions::Reference::kCamera: return t0 + o.camera_time_offset_s;
  }
  return t0;
}

void UndistortPoints(PointCloud& c, const std::vector<int>& idx, double t0, double t_ref, const Vec3& v, double yaw_rate,
                     const Vec3& centre) {
  if (yaw_rate == 0) {
    for (int i : idx) c.xyz[i] -= (t0 + c.t[i] - t_ref) * v;
    return;
  }
  for (int i : idx) c.xyz[i] = velocity::RigidCorrection(c.xyz[i], t0 + c.t[i] - t_ref, v, yaw_rate, centre);
}

Box3 RefitBox(const Box3& prior, const std::vector<Vec3>& points) {
  if (points.empty()) return prior;
  Vec3 lo = Vec3::Constant(1e18), hi = Vec3::Constant(-1e18);
  for (const Vec3& p : points) {
    const Vec3 q = prior.ToLocal(p);
    lo = lo.cwiseMin(q);
    hi = hi.cwiseMax(q);
  }
  const double half[2] = {0.5 * prior.l, 0.5 * prior.w};
  Vec3 shift = Vec3::Zero();
  Box3 out = prior;
  for (int k = 0; k < 2; ++k) {
    if (hi[k] - lo[k] >= 2 * half[k]) {
      shift[k] = 0.5 * (hi[k] + lo[k]);
    } else if (hi[k] > half[k]) {
      shift[k] = hi[k] - half[k];
    } else if (lo[k] < -half[k]) {
      shift[k] = lo[k] + half[k];
    }
  }
  out.l = std::max(prior.l, hi.x() - lo.x());
  out.w = std::max(prior.w, hi.y() - lo.y());
  const double c = std::cos(prior.yaw), s = std::sin(prior.yaw);
  out.bottom_center += Vec3(c * shift.x() - s * shift.y(), s * shift.x() + c * shift.y(), 0);
  out.h = std::max(prior.h, hi.z());
  return out;
}

std::vector<int> InsideSweptBox(const PointCloud& cloud_world, const std::vector<int>& indices, double t0, double t_ref,
                                const Box3& box, const Vec3& v, double margin, double ground_clear) {
  Box3 along = box;
  if (v.head<2>().norm() > 0) {
    along.yaw = std::atan2(v.y(), v.x());
    along.l = std::max(box.l, box.w);
    along.w = std::min(box.l, box.w);
  }
  std::vector<int> inside;
  for (int i : indices) {
    const size_t k = static_cast<size_t>(i);
    Box3 at = along;
    at.bottom_center += (t0 + cloud_world.t[k] - t_ref) * v;
    const Vec3& p = cloud_world.xyz[k];
    if (p.z() >= at.bottom_center.z() + ground_clear && at.Contains(p, margin)) inside.push_back(i);
  }
  return inside;
}

}  // namespace lidvel::undistort
