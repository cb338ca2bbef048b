// Euclidean clustering without a search tree: voxel means hashed into cells as large as the
// tolerance (or half the largest range-stretched one), each compared with the means in its 27
// neighbouring cells (125 for a mean whose tolerance exceeds a cell), joined by union-find. At a fixed tolerance the same components
// as PCL's EuclideanClusterExtraction (the distances in float, as FLANN's), a fraction of its
// time (docs/benchmarks.md).
#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <unordered_map>

#include "detect/cluster.hpp"
#include "geometry/voxel_key.hpp"

namespace lidvel::detect {

namespace {

size_t Find(std::vector<size_t>& parent, size_t i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

}  // namespace

std::vector<std::vector<size_t>> EuclideanClusters(const std::vector<Vec3>& pts, double tolerance_m, double voxel_m,
                                                   const RangeTolerance& range) {
  // The voxels' means, each voxel's members in input order (voxel_m ≤ 0: one point a voxel).
  std::vector<size_t> order(pts.size());
  std::iota(order.begin(), order.end(), size_t{0});
  std::vector<uint64_t> keys(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) keys[i] = voxel_m > 0 ? VoxelKey(pts[i], voxel_m) : i;
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return keys[a] < keys[b]; });
  std::vector<Eigen::Vector3f> reps;
  std::vector<size_t> first{0};   // voxel v's members: order[first[v] .. first[v + 1])
  for (size_t k = 0; k < order.size(); ++k) {
    if (k + 1 < order.size() && keys[order[k + 1]] == keys[order[k]]) continue;
    Vec3 m = Vec3::Zero();
    for (size_t q = first.back(); q <= k; ++q) m += pts[order[q]];
    m /= static_cast<double>(k + 1 - first.back());
    reps.push_back(m.cast<float>());
    first.push_back(k + 1);
  }
  // Two means are joined within the smaller of their tolerances (a far return does not reach into
  // a near object further than the near one's tolerance); a mean looks as many cells out as its
  // own tolerance needs.
  std::vector<float> tol(reps.size(), static_cast<float>(tolerance_m));
  if (range.per_m > 0)
    for (size_t v = 0; v < reps.size(); ++v)
      tol[v] = static_cast<float>(std::max(tolerance_m, range.per_m * (reps[v].cast<double>() - range.sensor).norm()));
  // Cells of the fixed tolerance, or of half the largest one: a mean searches at most two cells
  // out (the components do not depend on the cells, only the work does).
  const double cell_m = std::max(tolerance_m, 0.5 * static_cast<double>(tol.empty() ? 0.f : *std::max_element(tol.begin(), tol.end())));
  const auto cell = [&](const Eigen::Vector3f& p, int k) { return static_cast<int64_t>(std::floor(p[k] / cell_m)); };
  std::unordered_map<uint64_t, std::vector<size_t>> cells;
  for (size_t v = 0; v < reps.size(); ++v) cells[VoxelKey(cell(reps[v], 0), cell(reps[v], 1), cell(reps[v], 2))].push_back(v);
  std::vector<size_t> parent(reps.size());
  std::iota(parent.begin(), parent.end(), size_t{0});
  for (size_t v = 0; v < reps.size(); ++v) {
    const auto reach = std::max<int64_t>(1, static_cast<int64_t>(std::ceil(tol[v] / cell_m - 1e-6)));
    const int64_t cx = cell(reps[v], 0), cy = cell(reps[v], 1), cz = cell(reps[v], 2);
    for (int64_t dx = -reach; dx <= reach; ++dx)
      for (int64_t dy = -reach; dy <= reach; ++dy)
        for (int64_t dz = -reach; dz <= reach; ++dz) {
          const auto it = cells.find(VoxelKey(cx + dx, cy + dy, cz + dz));
          if (it == cells.end()) continue;
          for (size_t u : it->second) {
            if (u <= v) continue;
            const float t = std::min(tol[u], tol[v]);
            const size_t a = Find(parent, v), b = Find(parent, u);
            if (a != b && (reps[u] - reps[v]).squaredNorm() <= t * t) parent[std::max(a, b)] = std::min(a, b);
          }
        }
  }
  std::map<size_t, std::vector<size_t>> by_root;
  for (size_t v = 0; v < reps.size(); ++v) {
    std::vector<size_t>& members = by_root[Find(parent, v)];
    for (size_t q = first[v]; q < first[v + 1]; ++q) members.push_back(order[q]);
  }
  std::vector<std::vector<size_t>> out;
  for (auto& [root, members] : by_root) {
    std::sort(members.begin(), members.end());
    out.push_back(std::move(members));
  }
  // Largest first (PCL's order), ties by the first member: the same input gives the same list.
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.size() != b.size() ? a.size() > b.size() : a[0] < b[0]; });
  return out;
}

}  // namespace lidvel::detect
