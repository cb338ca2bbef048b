#include "detect/extract.hpp"

#include <limits>

namespace lidvel::detect {

// The quick-reject radius allows for a velocity guess off by its whole value over this long a
// frame (10 Hz frames are 0.1 s; this leaves room for 5 Hz).
constexpr double kReachSlack_s = 0.2;

std::vector<std::vector<int>> ExtractObjectPoints(const PointCloud& c, double t0, const std::vector<ObjectQuery>& qs,
                                                  const ExtractOptions& o) {
  std::vector<std::vector<int>> out(qs.size());
  std::vector<double> reach(qs.size());
  for (size_t q = 0; q < qs.size(); ++q) {
    const double m = qs[q].velocity ? o.margin_m : o.margin_no_velocity_m;
    const double smear = qs[q].velocity ? qs[q].velocity->norm() * kReachSlack_s : 0.0;
    reach[q] = 0.5 * std::hypot(qs[q].box.l, qs[q].box.w) + m + smear;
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
      const Vec3 local = Q.box.ToLocal(p);
      if (local.z() < o.ground_clearance_m || !Q.box.Contains(p, m)) continue;
      best = static_cast<int>(q);
      best_d = d;
    }
    if (best >= 0) out[static_cast<size_t>(best)].push_back(static_cast<int>(i));
  }
  return out;
}

}  // namespace lidvel::detect
