#include "eval/metrics.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace lidvel::eval {

double ObjectFrameRecord::nees() const {
  const Vec3 e = error();
  // The covariance is symmetric positive definite by construction; LDLT tolerates tiny asymmetry.
  return e.dot(covariance.ldlt().solve(e));
}

Summary Summarize(const std::vector<ObjectFrameRecord>& records, const std::function<bool(const ObjectFrameRecord&)>& keep) {
  Summary s;
  std::vector<double> errs;
  double sq = 0, sq_r = 0, sq_t = 0;
  for (const auto& r : records) {
    if (keep && !keep(r)) continue;
    ++s.n;
    const double e = r.error().norm();
    errs.push_back(e);
    sq += e * e;
    sq_r += r.radial_error() * r.radial_error();
    sq_t += r.tangential_error() * r.tangential_error();
    s.mpe += r.mpe;
    s.mpe_raw += r.mpe_raw;
    s.cde += r.cde;
    s.nees += r.nees();
    s.iou += r.iou;
  }
  if (s.n == 0) return s;
  const double n = s.n;
  s.v_rmse = std::sqrt(sq / n);
  s.v_rmse_radial = std::sqrt(sq_r / n);
  s.v_rmse_tangential = std::sqrt(sq_t / n);
  std::nth_element(errs.begin(), errs.begin() + errs.size() / 2, errs.end());
  s.v_median = errs[errs.size() / 2];
  s.mpe /= n;
  s.mpe_raw /= n;
  s.cde /= n;
  s.nees /= n;
  s.iou /= n;
  return s;
}

TrackingCounts& TrackingCounts::operator+=(const TrackingCounts& o) {
  gt_object_frames += o.gt_object_frames;
  matched += o.matched;
  misses += o.misses;
  false_positives += o.false_positives;
  id_switches += o.id_switches;
  near_moving += o.near_moving;
  near_moving_found += o.near_moving_found;
  moving_claims += o.moving_claims;
  moving_claims_false += o.moving_claims_false;
  moving_claims_fragment += o.moving_claims_fragment;
  return *this;
}

CrispSummary SummarizeObjects(const std::vector<ObjectSummary>& objects, const std::function<bool(const ObjectSummary&)>& keep) {
  CrispSummary s;
  for (const auto& o : objects) {
    if ((keep && !keep(o)) || o.frames_tracked < 2) continue;
    ++s.n;
    s.raw += o.crisp_raw;
    s.corrected += o.crisp_corrected;
    s.truth += o.crisp_truth;
    s.track_aligned += o.crisp_track_aligned;
    s.distance_error += o.integrated_distance_error();
  }
  if (s.n > 0) {
    s.raw /= s.n;
    s.corrected /= s.n;
    s.truth /= s.n;
    s.track_aligned /= s.n;
    s.distance_error /= s.n;
  }
  return s;
}

}  // namespace lidvel::eval
