#include "eval/relative_pose_error.hpp"

#include <algorithm>
#include <stdexcept>

namespace lidvel::eval {

RelativePoseError SegmentRelativePoseError(const std::vector<Iso3>& est, const std::vector<Iso3>& gt, double L) {
  if (est.size() != gt.size()) throw std::invalid_argument("relative pose error: estimate and truth differ in length");
  std::vector<double> dist(gt.size(), 0.0);
  for (size_t k = 1; k < gt.size(); ++k) dist[k] = dist[k - 1] + (gt[k].translation() - gt[k - 1].translation()).norm();
  RelativePoseError r;
  double sum_t = 0, sum_r = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    const auto it = std::lower_bound(dist.begin() + static_cast<long>(i), dist.end(), dist[i] + L);
    if (it == dist.end()) break;
    const size_t j = static_cast<size_t>(it - dist.begin());
    const Iso3 E = (gt[i].inverse() * gt[j]).inverse() * (est[i].inverse() * est[j]);
    // Normalised by the segment's own length (≥ L), as KITTI's devkit does with L itself; the
    // frames are 0.1 s apart so the two differ by under one frame's travel.
    const double len = dist[j] - dist[i];
    const double t_pct = 100.0 * E.translation().norm() / len;
    sum_t += t_pct;
    sum_r += LogSO3(E.linear()).norm() / kDegToRad / len;
    r.max_translation_pct = std::max(r.max_translation_pct, t_pct);
    ++r.segments;
  }
  if (r.segments > 0) {
    r.translation_pct = sum_t / r.segments;
    r.rotation_deg_per_m = sum_r / r.segments;
  }
  return r;
}

}  // namespace lidvel::eval
