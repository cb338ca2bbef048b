#pragma once
// Which clusters something nearer hides part of (issue 18). A cluster's outline is the object's
// only where it ends against free space; where a nearer object hides the rest (a car seen over
// the roof of the car in front, a pedestrian behind a parked van), the outline is the occluder's
// shadow, and it moves with the occluder and the sensor, not with the object. Such a cluster's
// box centre is no better across than along.
#include <vector>

#include "geometry/point_cloud.hpp"

namespace lidvel::detect {

struct OcclusionOptions {
  double cell_deg = 0.4;       // the bearing × elevation cells: about a Horizon frame's point spacing
  double range_gap_m = 0.0;    // nearer than the cluster's return in a cell by this much: an occluder (0: off)
  double min_fraction = 0.3;   // occluded: at least this share of the cluster's cells beside an occluder
};

// For each cluster (label ≥ 0 of `points`, labels 0 … n_clusters − 1; −1: a return that is in
// no cluster, an occluder all the same), the share of its bearing × elevation cells beside
// something nearer: a return of another label in the cell or one of its eight neighbours, nearer
// to `sensor` than the cluster's own nearest return in that cell by more than
// options.range_gap_m.
std::vector<double> OccludedClusters(const std::vector<Vec3>& points, const std::vector<int>& label, int n_clusters,
                                     const Vec3& sensor, const OcclusionOptions& options);

}  // namespace lidvel::detect
