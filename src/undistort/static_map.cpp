#include "undistort/static_map.hpp"

#include "geometry/voxel_key.hpp"

#include <algorithm>
#include <cmath>

namespace lidvel::undistort {

double StaticShareIfMoving(double length_along_m, double speed_mps, const StaticMapOptions& o) {
  if (!(length_along_m > 0)) return 0;
  return std::max(0.0, 1 - speed_mps * o.min_span_s / length_along_m);
}

bool StandsStill(double share, double length_along_m, double speed_mps, const StaticMapOptions& o) {
  if (share < 0) return false;
  return share >= std::min(o.max_share, StaticShareIfMoving(length_along_m, speed_mps, o) + o.share_margin);
}

// Frame times are sums of floating-point steps: a span of exactly 7 frames may come out a hair
// short of 0.7 s. Time comparisons allow this much.
constexpr double kClockRounding = 1e-6;

double StaticMap::StaticShare(const std::vector<Vec3>& points_world, double t, int id, const std::vector<int>& present) const {
  if (static_cast<int>(points_world.size()) < o_.min_points) return -1;
  int in_static = 0;
  for (const Vec3& p : points_world) {
    const auto it = voxels_.find(VoxelKey(p, o_.voxel_m));
    if (it == voxels_.end()) continue;
    const Span& s = it->second;
    const bool other_here = s.id != id && std::binary_search(present.begin(), present.end(), s.id);
    in_static += t - s.last <= o_.forget_s + kClockRounding && s.last - s.first >= o_.min_span_s - kClockRounding &&
                 (!s.moved || s.id == id) && !other_here;
  }
  return static_cast<double>(in_static) / static_cast<double>(points_world.size());
}

void StaticMap::Add(const std::vector<Vec3>& points_world, double t, int id, bool moving) {
  for (const Vec3& p : points_world) {
    auto [it, fresh] = voxels_.try_emplace(VoxelKey(p, o_.voxel_m));
    Span& s = it->second;
    // A span with a moving occupant is its occupant's alone: another starts it afresh.
    if (fresh || t - s.last > o_.forget_s + kClockRounding || (s.id != id && (s.moved || moving))) s = Span{t, t, p, id, false};
    s.last = std::max(s.last, t);
    s.moved = s.moved || moving;
    s.id = id;
  }
}

void StaticMap::Prune(const Vec3& sensor_world, double t) {
  for (auto it = voxels_.begin(); it != voxels_.end();) {
    const Span& s = it->second;
    const bool gone = t - s.last > o_.forget_s + kClockRounding || (s.centre - sensor_world).norm() > o_.keep_range_m;
    it = gone ? voxels_.erase(it) : std::next(it);
  }
}

}  // namespace lidvel::undistort
