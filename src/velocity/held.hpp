#pragma once
// The `held` baseline (in the spirit of Held et al. 2014): the translation that best aligns an
// object's previous cloud with its current one, by a coarse-to-fine grid search, over the time
// between the frames. Each frame's points are taken as simultaneous: the intra-frame motion of an
// oscillating scan is ignored, which is what the paper's Table II shows costs it.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::velocity {

struct HeldOptions {
  double max_speed_mps = 30.0;   // search range
  double voxel_m = 0.2;          // occupancy cell of the alignment score
  double velocity_sigma_mps = 0.8;  // measurement noise handed to the Kalman filter
};

// The horizontal translation (z = 0) of `previous` that lands most of its points in cells the
// current cloud occupies (or their neighbours), divided by dt.
Vec3 HeldVelocity(const std::vector<Vec3>& previous, const std::vector<Vec3>& current, double dt_s, const HeldOptions& o);

}  // namespace lidvel::velocity
