#include "sim/overlaps.hpp"

#include <cmath>

#include <fmt/format.h>

#include "geometry/box.hpp"
#include "sim/motion.hpp"

namespace lidvel::sim {

namespace {

Box3 BoxAt(const ObjectSpec& o, double t) {
  const PlanarState p = Evaluate(o.motion, t);
  return Box3{p.xyz, p.yaw, o.size.x(), o.size.y(), o.size.z()};
}

bool Intersect(const Box3& a, const Box3& b) {
  // The circumscribed circles first: most pairs are far apart most of the time.
  const double ra = 0.5 * std::hypot(a.l, a.w), rb = 0.5 * std::hypot(b.l, b.w);
  if ((a.bottom_center - b.bottom_center).head<2>().norm() >= ra + rb) return false;
  return Iou3d(a, b) > 0;
}

}  // namespace

std::vector<Overlap> Overlaps(const Scenario& s, double step_s) {
  std::vector<Overlap> out;
  step_s = std::max(step_s, 1e-3);
  const int steps = std::max(1, static_cast<int>(std::ceil(s.duration_s / step_s)));
  for (size_t i = 0; i < s.objects.size(); ++i)
    for (size_t j = i + 1; j < s.objects.size(); ++j) {
      bool found = false;
      Overlap o;
      for (int k = 0; k <= steps; ++k) {
        const double t = std::min(s.duration_s, k * step_s);
        if (!Intersect(BoxAt(s.objects[i], t), BoxAt(s.objects[j], t))) continue;
        if (!found) o.t_first = t;
        o.t_last = t, found = true;
      }
      if (!found) continue;
      o.id_a = std::min(s.objects[i].id, s.objects[j].id), o.id_b = std::max(s.objects[i].id, s.objects[j].id);
      out.push_back(o);
    }
  return out;
}

std::string Describe(const Overlap& o) {
  return fmt::format("objects {} and {} pass through each other from t = {:.2f} s to {:.2f} s", o.id_a, o.id_b,
                     o.t_first, o.t_last);
}

}  // namespace lidvel::sim
