#pragma once
// Where the scene has stood still: a hash of world voxels, each with the span of time over which
// returns of objects have kept it occupied (those of one reported moving only for itself: it
// would leave a trail for the next to stand in). A moving object's returns lie in voxels it has only just reached: one whose length
// exceeds speed × min_span keeps a share of 1 − speed·min_span / length of them in voxels it has
// itself occupied that long, and one that moves farther none. A track with a larger share stands
// where something already stood: a parked car, a pole, a wall; its velocity, however significant,
// is then not taken as motion (issue 18's moving-versus-static evidence from the map).
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::undistort {

struct StaticMapOptions {
  bool enabled = true;
  double voxel_m = 0.5;
  double min_span_s = 0.7;      // a voxel occupied over at least this long is static
  double forget_s = 0.5;        // ... and one not occupied for longer than this starts afresh
  double min_height_m = 0.3;    // only returns this high above the object's box bottom (none of the road's)
  int min_points = 8;           // fewer such returns: no evidence either way
  // The object is static when the share of its returns in static voxels exceeds what its own
  // claimed motion leaves, 1 − speed·min_span_s / length (StaticShareIfMoving), by this margin
  // (a voxel at each end, and returns missing from a voxel in a frame) ...
  double share_margin = 0.2;
  double max_share = 0.95;      // ... or is at least this (a slow claim on a long object)
  double keep_range_m = 120;    // voxels farther than this from the sensor are dropped
};

// The share of an object's returns a moving object keeps in static voxels: its length along its
// motion less the distance it moves in min_span_s, over that length (0 when it moves farther).
double StaticShareIfMoving(double length_along_m, double speed_mps, const StaticMapOptions& o);
// Static: the share measured (≥ 0) beyond what the claimed motion leaves (share_margin, max_share).
bool StandsStill(double share, double length_along_m, double speed_mps, const StaticMapOptions& o);

class StaticMap {
 public:
  explicit StaticMap(const StaticMapOptions& o) : o_(o) {}
  // The share of the points of object `id` in voxels that were static at time t (before this
  // frame's Add); −1 with fewer than min_points points. A voxel an object reported moving has
  // occupied is static only to that object itself (a car's trail is no place to stand for the
  // next), and one last occupied by another object still `present` (sorted ids) is that object's
  // (a pedestrian passing a parked car does not stand where the car stands).
  double StaticShare(const std::vector<Vec3>& points_world, double t, int id = -1, const std::vector<int>& present = {}) const;
  // Marks the points' voxels occupied at time t by object `id`, reported moving or not.
  void Add(const std::vector<Vec3>& points_world, double t, int id = -1, bool moving = false);
  // Drops the voxels forgotten by time t or farther than keep_range_m from the sensor.
  void Prune(const Vec3& sensor_world, double t);
  size_t voxel_count() const { return voxels_.size(); }

 private:
  struct Span {
    double first = 0, last = 0;
    Vec3 centre = Vec3::Zero();
    int id = -1;          // its last occupant
    bool moved = false;   // occupied by an object reported moving during the span
  };

  StaticMapOptions o_;
  std::unordered_map<uint64_t, Span> voxels_;
};

}  // namespace lidvel::undistort
