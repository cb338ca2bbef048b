#pragma once
// Object points (SPEC §3.2): the returns inside each box grown by a margin, each point compared
// with the box moved to the point's own time by the velocity guess (the track's prediction), so
// a smeared object is cut out whole. A point inside two boxes goes to the nearer centre. An
// established track's predicted box is a second opinion: a point inside either the detection's
// box or the track's belongs to the object (one detection off by 2–3 σ would otherwise leave a
// whole face of the car behind, uncorrected).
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
  // Low returns (below the clearance) inside the footprint the object's own returns span are the
  // object's: it hides the ground under itself. Needs a velocity guess and this many points.
  bool claim_low_points = true;
  int low_min_points = 10;
  double low_below_ground_m = 0.1;   // ... but not returns this far below the local ground
  double low_span_margin_m = 0.05;   // the span grown by this (≈ 2.5 σ of the range noise)
};

struct ObjectQuery {
  Box3 box;
  double t_box = 0;                  // absolute time the box describes
  std::optional<Vec3> velocity;      // world-frame guess, m/s
  bool velocity_rough = false;       // a guess from two boxes only: the wide margin still applies
  std::optional<Box3> track_box;     // the track's prediction at t_box, when it has one
};

// For each query, the indices of its points in `cloud` (t relative to t0). With `low_points`, the
// claimed low returns go there instead (per query, sorted): they carry little shape and are
// kept out of the velocity estimate, but are corrected with the object.
std::vector<std::vector<int>> ExtractObjectPoints(const PointCloud& cloud_world, double t0, const Vec3& sensor_world,
                                                  const std::vector<ObjectQuery>& queries, const ExtractOptions& options,
                                                  std::vector<std::vector<int>>* low_points = nullptr);

}  // namespace lidvel::detect
