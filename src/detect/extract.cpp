#include "detect/extract.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidvel::detect {

// The quick-reject radius allows for a velocity guess off by its whole value over this long a
// frame (10 Hz frames are 0.1 s; this leaves room for 5 Hz).
constexpr double kReachSlack_s = 0.2;

std::vector<std::vector<int>> ExtractObjectPoints(const PointCloud& c, double t0, const Vec3& c_sensor, const std::vector<ObjectQuery>& qs,
                                                  const ExtractOptions& o) {
  std::vector<std::vector<int>> out(qs.size());
  std::vector<double> reach(qs.size());
  for (size_t q = 0; q < qs.size(); ++q) {
    const double m = qs[q].velocity ? o.margin_m : o.margin_no_velocity_m;
    const double smear = qs[q].velocity ? qs[q].velocity->norm() * kReachSlack_s : 0.0;
    reach[q] = 0.5 * std::hypot(qs[q].box.l, qs[q].box.w) + m + smear;
  }
  // The ground under each object: the low returns in a ring around its box (the box's own
  // bottom is only as good as the detector's centre noise, a tenth of a metre).
  std::vector<std::vector<double>> ring(qs.size());
  for (size_t i = 0; i < c.size(); ++i)
    for (size_t q = 0; q < qs.size(); ++q) {
      const ObjectQuery& Q = qs[q];
      const Vec3& p = c.xyz[i];
      if (std::abs(p.z() - Q.box.bottom_center.z()) > o.ground_search_m) continue;
      if ((p - Q.box.bottom_center).head<2>().norm() > reach[q] + o.ground_ring_m) continue;
      Vec3 pm = p;
      if (Q.velocity) pm -= (t0 + c.t[i] - Q.t_box) * *Q.velocity;
      if (!Q.box.Contains(Vec3(pm.x(), pm.y(), Q.box.bottom_center.z() + 0.5 * Q.box.h), o.margin_m + o.ground_ring_m) ||
          Q.box.Contains(Vec3(pm.x(), pm.y(), Q.box.bottom_center.z() + 0.5 * Q.box.h), o.margin_m))
        continue;
      ring[q].push_back(p.z());
    }
  std::vector<double> ground(qs.size());
  for (size_t q = 0; q < qs.size(); ++q) {
    ground[q] = qs[q].box.bottom_center.z();
    auto& z = ring[q];
    if (static_cast<int>(z.size()) < o.ground_min_points) continue;
    // The lower third: returns of low clutter or of the object's own skirt sit above the ground.
    std::nth_element(z.begin(), z.begin() + static_cast<long>(z.size() / 3), z.end());
    ground[q] = z[z.size() / 3];
  }
  for (size_t i = 0; i < c.size(); ++i) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (size_t q = 0; q < qs.size(); ++q) {
      const ObjectQuery& Q = qs[q];
      Vec3 p = c.xyz[i];
      if (Q.velocity) p -= (t0 + c.t[i] - Q.t_box) * *Q.velocity;
      const double d = (p - Q.box.bottom_center).head<2>().norm();
      if (d > reach[q] || d >= best_d) continue;
      const double m = Q.velocity ? o.margin_m : o.margin_no_velocity_m;
      const double clearance = o.ground_clearance_m + o.ground_clearance_per_m * (p - c_sensor).norm();
      if (p.z() - ground[q] < clearance || !Q.box.Contains(p, m)) continue;
      best = static_cast<int>(q);
      best_d = d;
    }
    if (best >= 0) out[static_cast<size_t>(best)].push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace lidvel::detect
