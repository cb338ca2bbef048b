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
  Vec3 point = Vec3::Zero();     // planar: the voxel's centroid (a point of its plane); else the nearest map point
  Vec3 normal = Vec3::Zero();    // unit normal of the voxel's plane when planar
  bool planar = false;
  double distance = 0;           // planar: from the query point to the plane; else to `point`
};

class VoxelHashMap {
 public:
  VoxelHashMap(double voxel_m, int max_points_per_voxel, double planarity, int min_plane_points);

  // Adds the points to their voxels until each is full; refits the planes of the voxels touched.
  void Add(const std::vector<Vec3>& points_world);
  // Drops every voxel whose first point is farther than max_distance from origin.
  void RemoveFarFrom(const Vec3& origin, double max_distance);
  // The correspondence for registration: among the 27 voxels around p, the planar voxel whose
  // plane is nearest to p (p within 1.5 voxels of its centroid, so the plane's extent is
  // respected), or where no plane is within max_distance the nearest point of a non-planar
  // voxel; none within max_distance: null.
  // A voxel's plane, fitted to up to max_points_per_voxel points over a whole voxel, is a far
  // better surface estimate than the nearest of a few points half a frame voxel apart.
  std::optional<MapNeighbour> Correspondence(const Vec3& p, double max_distance) const;
  // Points held in p's voxel.
  int PointsInVoxel(const Vec3& p) const;
  bool empty() const { return voxels_.empty(); }
  size_t voxel_count() const { return voxels_.size(); }
  size_t point_count() const;

  struct Voxel {
    std::vector<Vec3> points;
    Vec3 centroid = Vec3::Zero();
    Vec3 normal = Vec3::Zero();
    bool planar = false;
  };
  // The occupied voxels among the 27 around the cell holding p, and that cell's key.
  uint64_t CellKey(const Vec3& p) const { return Key(Cell(p.x()), Cell(p.y()), Cell(p.z())); }
  void Neighbourhood(const Vec3& p, std::vector<const Voxel*>& out) const;
  // Correspondence() over a given neighbourhood.
  std::optional<MapNeighbour> BestIn(const Vec3& p, const std::vector<const Voxel*>& voxels, double max_distance) const;

 private:
  static uint64_t Key(int64_t ix, int64_t iy, int64_t iz);
  int64_t Cell(double x) const;
  void FitPlane(Voxel& v) const;

  double voxel_;
  int max_points_;
  double planarity_;
  int min_plane_points_;
  std::unordered_map<uint64_t, Voxel> voxels_;
};

// Correspondence() with each cell's neighbourhood looked up once: a registration queries the
// same few thousand cells at every iteration, and 27 hash look-ups a query were most of its time.
// Valid while the map is unchanged.
class CorrespondenceSearch {
 public:
  explicit CorrespondenceSearch(const VoxelHashMap& map) : map_(map) {}
  std::optional<MapNeighbour> Find(const Vec3& p, double max_distance);

 private:
  const VoxelHashMap& map_;
  std::unordered_map<uint64_t, std::vector<const VoxelHashMap::Voxel*>> cells_;
};

// One point per occupied voxel of size h (the first to arrive: the input order decides, so the
// result is deterministic).
std::vector<Vec3> VoxelDownsample(const std::vector<Vec3>& points, double h);

}  // namespace lidvel::odometry
