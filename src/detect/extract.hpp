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
  // Returns lower than this above the local ground are ground (range noise, road roughness),
  // plus an optional share of the range for sensors whose ground returns spread with distance.
  // The object hides the ground under itself, so only the margin's ground is at stake; every
  // centimetre of clearance drops the object's lowest returns, left smeared.
  double ground_clearance_m = 0.05;
  double ground_clearance_per_m = 0.0;
  double ground_ring_m = 1.5;        // the local ground: returns this far around the box ...
  double ground_search_m = 0.4;      // ... and this close in height to its bottom
  int ground_min_points = 8;         // fewer: the box bottom is the ground
};

struct ObjectQuery {
  Box3 box;
  double t_box = 0;                  // absolute time the box describes
  std::optional<Vec3> velocity;      // world-frame guess, m/s
};

// For each query, the indices of its points in `cloud` (t relative to t0).
std::vector<std::vector<int>> ExtractObjectPoints(const PointCloud& cloud_world, double t0, const Vec3& sensor_world,
                                                  const std::vector<ObjectQuery>& queries, const ExtractOptions& options);

}  // namespace lidvel::detect
