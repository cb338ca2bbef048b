#include "odometry/moving_objects.hpp"

namespace lidvel::odometry {

std::vector<char> InsideMovingBoxes(const std::vector<Vec3>& points, const std::vector<double>& dt, double t0,
                                    const std::vector<MovingBox>& boxes, const OdometryOptions& o) {
  std::vector<char> inside(points.size(), 0);
  for (const MovingBox& mb : boxes) {
    if (mb.velocity.head<2>().norm() < o.exclusion_min_speed_mps) continue;
    // A quick reject: the box's bounding circle at the frame's start, grown by a frame's travel.
    const double reach = 0.5 * std::hypot(mb.box.l, mb.box.w) + o.exclusion_margin_m + 0.2 * mb.velocity.norm() + 1.0;
    for (size_t i = 0; i < points.size(); ++i) {
      if (inside[i]) continue;
      Box3 b = mb.box;
      b.bottom_center += (t0 + dt[i] - mb.t) * mb.velocity;
      if ((points[i] - b.bottom_center).head<2>().norm() > reach) continue;
      if (b.Contains(points[i], o.exclusion_margin_m)) inside[i] = 1;
    }
  }
  return inside;
}

}  // namespace lidvel::odometry
