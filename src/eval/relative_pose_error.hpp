#pragma once
// The KITTI odometry metric (Geiger et al. 2012): for every start pose and a segment length L,
// the pose j at which the true path has covered L; the error of the relative motion over that
// segment, E = (T_gt,i⁻¹ T_gt,j)⁻¹ (T_est,i⁻¹ T_est,j), as translation ‖t_E‖ / L (in %) and
// rotation angle(R_E) / L (°/m), averaged over the segments. KITTI averages lengths
// 100…800 m; the simulated drives here are 15–40 m long, so one length, 10 m, is used.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::eval {

struct RelativePoseError {
  int segments = 0;
  double translation_pct = 0;     // mean ‖t_E‖ / L × 100
  double rotation_deg_per_m = 0;  // mean angle(R_E) / L in degrees per metre
  double max_translation_pct = 0;
};

// `estimate` and `truth` are the same instants' poses (e.g. every frame start), in time order.
RelativePoseError SegmentRelativePoseError(const std::vector<Iso3>& estimate, const std::vector<Iso3>& truth,
                                           double segment_m = 10.0);

}  // namespace lidvel::eval
