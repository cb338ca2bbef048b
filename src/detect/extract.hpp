#pragma once
// Object points (SPEC §3.2): the returns inside each box grown by a margin, each point compared
// with the box moved to the point's own time by the velocity guess (the track's prediction), so
// a smeared object is cut out whole. A point inside two boxes goes to the nearer centre.
#include <optional>
#include <vector>

#include "detect/detector.hpp"

namespace lidvel::detect {

struct ExtractOptions {
  double margin_m = 0.25;            // around the box, with a velocity guess
  double margin_no_velocity_m = 1.0; // around the box of a new object, whose smear is unknown
  double ground_clearance_m = 0.15;  // points lower above the box bottom are ground
};

struct ObjectQuery {
  Box3 box;
  double t_box = 0;                  // absolute time the box describes
  std::optional<Vec3> velocity;      // world-frame guess, m/s
};

// For each query, the indices of its points in `cloud` (t relative to t0).
std::vector<std::vector<int>> ExtractObjectPoints(const PointCloud& cloud_world, double t0,
                                                  const std::vector<ObjectQuery>& queries, const ExtractOptions& options);

}  // namespace lidvel::detect
