#pragma once
// The box centre refined from the object's corrected returns (beyond the paper), and the
// per-track memory that keeps the detector's level while taking the returns' changes.
#include <vector>

#include "geometry/box.hpp"

namespace lidvel::detect {

// A box centre refined from the object's corrected returns (beyond the paper): along an axis of
// the box whose both edges the returns reach (their spread matches the box's size there), the
// midpoint of the returns' edges is a far better centre than the detector's; the other axis
// keeps the detector's. Each edge is the second outermost return along the axis.
struct BoxRefineOptions {
  bool enabled = true;
  bool along = false;                // also along the length (a side seen end to end)
  int min_points = 30;
  int edge_rank = 1;                 // each edge at the (k+1)-th outermost return: one stray return does not move it,
                                     // and unlike a quantile it does not creep inwards where the returns are sparse
  double extent_tolerance_m = 0.25;  // the returns' spread must be the box's size ± this
  int offset_frames = 10;            // the pipeline keeps the detector's level: the offset's running mean over this many frames is removed
  double centre_sigma_m = 0.08;      // σ of a refined centre coordinate (edge sampling, mirrors, smear left over)
};

struct CentreRefinement {
  Vec3 shift = Vec3::Zero();         // to add to the box's bottom centre
  double sigma_along_m = -1;         // > 0: the centre along the box's length is refined, with this σ
  double sigma_across_m = -1;        // > 0: ... across it
};

// points: the object's returns at the box's time (motion-corrected).
CentreRefinement RefineBoxCentre(const Box3& box, const std::vector<Vec3>& points, const BoxRefineOptions& options);

// Per track, the running mean of the refined centre's offset from the detector's, along and
// across the box: the refinement's frame-to-frame changes are precise, its level may be biased
// (the returns need not reach the box's edges evenly), so the level stays the detector's.
struct CentreOffsetMemory {
  double mean_offset_m[2] = {0, 0};
  int n[2] = {0, 0};
};

// RefineBoxCentre on `box` (the detection, moved in place) with the points at the box's time:
// per refined axis the offset less its running mean over `options.offset_frames`. The σ of each
// refined axis goes to *sigma_along_m / *sigma_across_m (untouched where it is not refined).
// True when either axis was refined.
bool ApplyCentreRefinement(Box3& box, const std::vector<Vec3>& points_at_box_time, const BoxRefineOptions& options,
                           CentreOffsetMemory& memory, double* sigma_along_m, double* sigma_across_m);

}  // namespace lidvel::detect
