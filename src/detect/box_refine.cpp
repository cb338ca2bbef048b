#include "detect/box_refine.hpp"

#include <algorithm>
#include <cmath>

namespace lidvel::detect {

CentreRefinement RefineBoxCentre(const Box3& box, const std::vector<Vec3>& points, const BoxRefineOptions& o) {
  CentreRefinement out;
  if (!o.enabled || static_cast<int>(points.size()) < o.min_points) return out;
  const Vec3 axis[2] = {box.LengthAxis(), box.WidthAxis()};
  const double size[2] = {box.l, box.w};
  std::vector<double> s(points.size());
  for (int a = o.along ? 0 : 1; a < 2; ++a) {
    for (size_t i = 0; i < points.size(); ++i) s[i] = axis[a].dot(points[i] - box.bottom_center);
    std::sort(s.begin(), s.end());
    const size_t k = std::min(static_cast<size_t>(std::max(0, o.edge_rank)), s.size() / 4);
    const double lo = s[k], hi = s[s.size() - 1 - k];
    if (std::abs((hi - lo) - size[a]) > o.extent_tolerance_m) continue;
    out.shift += 0.5 * (lo + hi) * axis[a];
    (a == 0 ? out.sigma_along_m : out.sigma_across_m) = o.centre_sigma_m;
  }
  return out;
}

bool ApplyCentreRefinement(Box3& box, const std::vector<Vec3>& points, const BoxRefineOptions& o, CentreOffsetMemory& mem,
                           double* sigma_along_m, double* sigma_across_m) {
  const CentreRefinement cr = RefineBoxCentre(box, points, o);
  const Vec3 axes[2] = {box.LengthAxis(), box.WidthAxis()};
  const double sigmas[2] = {cr.sigma_along_m, cr.sigma_across_m};
  double* refined[2] = {sigma_along_m, sigma_across_m};
  for (int a = 0; a < 2; ++a) {
    if (sigmas[a] <= 0) continue;
    const double offset = axes[a].dot(cr.shift);
    mem.n[a] = std::min(mem.n[a] + 1, o.offset_frames);
    mem.mean_offset_m[a] += (offset - mem.mean_offset_m[a]) / mem.n[a];
    box.bottom_center += (offset - mem.mean_offset_m[a]) * axes[a];
    *refined[a] = sigmas[a];
  }
  return cr.sigma_along_m > 0 || cr.sigma_across_m > 0;
}

}  // namespace lidvel::detect
