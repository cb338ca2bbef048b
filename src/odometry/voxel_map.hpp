#pragma once
// The local map: a hash of voxels, each holding at most a fixed number of world points and the
// plane fitted to them (KISS-ICP's VoxelHashMap, plus a per-voxel normal for point-to-plane).
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::odometry {

struct MapNeighbour {
  Vec3 point = Vec3::Zero();
  Vec3 normal = Vec3::Zero();    // unit normal of the voxel's plane when planar
  bool planar = false;
  double distance = 0;           // from the query point to `point`
};

class VoxelHashMap {
 public:
  VoxelHashMap(double voxel_m, int max_points_per_voxel, double planarity, int min_plane_points);

  // Adds the points to their voxels until each is full; refits the planes of the voxels touched.
  void Add(const std::vector<Vec3>& points_world);
  // Drops every voxel whose first point is farther than max_distance from origin.
  void RemoveFarFrom(const Vec3& origin, double max_distance);
  // The nearest map point within max_distance, searched in the 27 voxels around p.
  std::optional<MapNeighbour> Nearest(const Vec3& p, double max_distance) const;
  // Points held in p's voxel.
  int PointsInVoxel(const Vec3& p) const;
  // Removes the points inside `inside` (a predicate over world points); returns how many.
  template <typename Pred>
  int RemoveIf(Pred inside);

  bool empty() const { return voxels_.empty(); }
  size_t voxel_count() const { return voxels_.size(); }
  size_t point_count() const;

 private:
  struct Voxel {
    std::vector<Vec3> points;
    Vec3 normal = Vec3::Zero();
    bool planar = false;
  };
  static uint64_t Key(int64_t ix, int64_t iy, int64_t iz);
  int64_t Cell(double x) const;
  void FitPlane(Voxel& v) const;

  double voxel_;
  int max_points_;
  double planarity_;
  int min_plane_points_;
  std::unordered_map<uint64_t, Voxel> voxels_;
};

template <typename Pred>
int VoxelHashMap::RemoveIf(Pred inside) {
  int removed = 0;
  for (auto it = voxels_.begin(); it != voxels_.end();) {
    auto& pts = it->second.points;
    const size_t before = pts.size();
    pts.erase(std::remove_if(pts.begin(), pts.end(), inside), pts.end());
    removed += static_cast<int>(before - pts.size());
    if (pts.empty()) {
      it = voxels_.erase(it);
      continue;
    }
    if (pts.size() != before) FitPlane(it->second);
    ++it;
  }
  return removed;
}

// One point per occupied voxel of size h (the first to arrive: the input order decides, so the
// result is deterministic).
std::vector<Vec3> VoxelDownsample(const std::vector<Vec3>& points, double h);

}  // namespace lidvel::odometry
