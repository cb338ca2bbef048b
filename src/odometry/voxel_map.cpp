#include "odometry/voxel_map.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "geometry/voxel_key.hpp"

namespace lidvel::odometry {

VoxelHashMap::VoxelHashMap(double voxel_m, int max_points, double planarity, int min_plane_points)
    : voxel_(voxel_m), max_points_(max_points), planarity_(planarity), min_plane_points_(min_plane_points) {}

uint64_t VoxelHashMap::Key(int64_t ix, int64_t iy, int64_t iz) {
  // 21 bits a coordinate: ±1e6 voxels, ±1000 km at 1 m.
  constexpr int64_t kOffset = 1 << 20;
  auto q = [](int64_t c) { return static_cast<uint64_t>(c + kOffset) & 0x1FFFFF; };
  return (q(ix) << 42) | (q(iy) << 21) | q(iz);
}

// The grid is offset by half a voxel: the world frame is the body frame at the start, whose
// origin is on the road, so the road would otherwise lie exactly on a voxel boundary and be cut
// into two half-thickness slabs whose planes sit half a noise σ above and below it.
int64_t VoxelHashMap::Cell(double x) const { return static_cast<int64_t>(std::floor(x / voxel_ + 0.5)); }

void VoxelHashMap::FitPlane(Voxel& v) const {
  v.planar = false;
  if (static_cast<int>(v.points.size()) < min_plane_points_) return;
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : v.points) mean += p;
  mean /= static_cast<double>(v.points.size());
  v.centroid = mean;
  Mat3 C = Mat3::Zero();
  for (const Vec3& p : v.points) C += (p - mean) * (p - mean).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  // Eigenvalues ascending: a plane has one small and two large ones. The points of one scan line
  // crossing a voxel are a line, whose two small eigenvalues are both noise: its "normal" would
  // be any direction across it. A plane must spread over a tenth of the voxel in its second
  // direction too (standard deviation).
  const Vec3 ev = es.eigenvalues() / static_cast<double>(v.points.size());
  const double min_spread = 0.1 * voxel_;
  if (ev(1) < min_spread * min_spread || ev(0) > planarity_ * ev(1)) return;
  v.normal = es.eigenvectors().col(0);
  v.planar = true;
}

void VoxelHashMap::Add(const std::vector<Vec3>& points) {
  std::unordered_set<uint64_t> touched;
  for (const Vec3& p : points) {
    const uint64_t k = Key(Cell(p.x()), Cell(p.y()), Cell(p.z()));
    Voxel& v = voxels_[k];
    if (static_cast<int>(v.points.size()) >= max_points_) continue;
    v.points.push_back(p);
    touched.insert(k);
  }
  for (uint64_t k : touched) FitPlane(voxels_[k]);
}

void VoxelHashMap::RemoveFarFrom(const Vec3& origin, double max_distance) {
  const double d2 = max_distance * max_distance;
  for (auto it = voxels_.begin(); it != voxels_.end();)
    it = (it->second.points.front() - origin).squaredNorm() > d2 ? voxels_.erase(it) : std::next(it);
}

void VoxelHashMap::Neighbourhood(const Vec3& p, std::vector<const Voxel*>& out) const {
  out.clear();
  const int64_t cx = Cell(p.x()), cy = Cell(p.y()), cz = Cell(p.z());
  for (int64_t dx = -1; dx <= 1; ++dx)
    for (int64_t dy = -1; dy <= 1; ++dy)
      for (int64_t dz = -1; dz <= 1; ++dz) {
        const auto it = voxels_.find(Key(cx + dx, cy + dy, cz + dz));
        if (it != voxels_.end()) out.push_back(&it->second);
      }
}

std::optional<MapNeighbour> VoxelHashMap::BestIn(const Vec3& p, const std::vector<const Voxel*>& voxels, double max_distance) const {
  const double reach2 = 2.25 * voxel_ * voxel_;
  std::optional<MapNeighbour> best;
  double best_d = max_distance;
  for (const Voxel* v : voxels) {
    if (!v->planar || (p - v->centroid).squaredNorm() > reach2) continue;
    const double d = std::abs(v->normal.dot(p - v->centroid));
    if (d < best_d) {
      best_d = d;
      best = MapNeighbour{v->centroid, v->normal, true, d};
    }
  }
  // A plane within reach is the better model of the surface: the points of the non-planar
  // voxels (edges, poles, clutter) are searched only where no plane is (and they cost 20 point
  // distances a voxel against one plane distance).
  if (best) return best;
  double best2 = max_distance * max_distance;
  for (const Voxel* v : voxels) {
    if (v->planar) continue;
    for (const Vec3& q : v->points) {
      const double d2 = (q - p).squaredNorm();
      if (d2 < best2) {
        best2 = d2;
        best = MapNeighbour{q, Vec3::Zero(), false, 0.0};
      }
    }
  }
  if (best) best->distance = std::sqrt(best2);
  return best;
}

std::optional<MapNeighbour> VoxelHashMap::Correspondence(const Vec3& p, double max_distance) const {
  std::vector<const Voxel*> voxels;
  Neighbourhood(p, voxels);
  return BestIn(p, voxels, max_distance);
}

std::optional<MapNeighbour> CorrespondenceSearch::Find(const Vec3& p, double max_distance) {
  auto [it, inserted] = cells_.try_emplace(map_.CellKey(p));
  if (inserted) map_.Neighbourhood(p, it->second);
  return map_.BestIn(p, it->second, max_distance);
}

int VoxelHashMap::PointsInVoxel(const Vec3& p) const {
  const auto it = voxels_.find(Key(Cell(p.x()), Cell(p.y()), Cell(p.z())));
  return it == voxels_.end() ? 0 : static_cast<int>(it->second.points.size());
}

size_t VoxelHashMap::point_count() const {
  size_t n = 0;
  for (const auto& [k, v] : voxels_) n += v.points.size();
  return n;
}

std::vector<Vec3> VoxelDownsample(const std::vector<Vec3>& points, double h) {
  std::unordered_set<uint64_t> seen;
  seen.reserve(points.size());
  std::vector<Vec3> out;
  for (const Vec3& p : points)
    if (seen.insert(VoxelKey(p, h)).second) out.push_back(p);
  return out;
}

}  // namespace lidvel::odometry
