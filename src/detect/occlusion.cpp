#include "detect/occlusion.hpp"

#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <unordered_map>

namespace lidvel::detect {

namespace {

// The nearest return in a cell, and the nearest of a different label than that one's: with both,
// the nearest return of any label but L is one of the two.
struct Cell {
  double r1 = std::numeric_limits<double>::infinity(), r2 = std::numeric_limits<double>::infinity();
  int l1 = -2, l2 = -2;
  void Add(double r, int l) {
    if (r < r1) {
      if (l != l1) r2 = r1, l2 = l1;
      r1 = r, l1 = l;
    } else if (l != l1 && r < r2) {
      r2 = r, l2 = l;
    }
  }
  double NearestNotOf(int l) const { return l1 != l ? r1 : r2; }
};

}  // namespace

std::vector<double> OccludedClusters(const std::vector<Vec3>& points, const std::vector<int>& label, int n_clusters,
                                     const Vec3& sensor, const OcclusionOptions& o) {
  std::vector<double> occluded(static_cast<size_t>(std::max(0, n_clusters)), 0.0);
  if (n_clusters <= 0 || o.cell_deg <= 0) return occluded;
  const double cell = o.cell_deg * std::numbers::pi / 180.0;
  // Bearing cells wrap around the full circle (a spinning lidar's frame has no edge).
  const auto bearing_cells = static_cast<int64_t>(std::ceil(2 * std::numbers::pi / cell - 1e-9));
  auto key = [&](int64_t b, int64_t e) { return ((b % bearing_cells + bearing_cells) % bearing_cells) * 1000003 + e; };
  struct At {
    int64_t b, e;
    double r;
  };
  std::vector<At> at(points.size());
  std::unordered_map<int64_t, Cell> cells;
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3 d = points[i] - sensor;
    const double r = d.norm();
    const double bearing = std::atan2(d.y(), d.x()) + std::numbers::pi;
    const double elevation = std::atan2(d.z(), d.head<2>().norm()) + 0.5 * std::numbers::pi;
    at[i] = {static_cast<int64_t>(bearing / cell), static_cast<int64_t>(elevation / cell), r};
    cells[key(at[i].b, at[i].e)].Add(r, label[i]);
  }
  std::vector<std::vector<size_t>> members(occluded.size());
  for (size_t i = 0; i < points.size(); ++i)
    if (label[i] >= 0 && label[i] < n_clusters) members[static_cast<size_t>(label[i])].push_back(i);
  // Each cluster's nearest return per cell, against the others' nearest in that cell and its
  // neighbours.
  std::unordered_map<int64_t, double> own;
  for (size_t c = 0; c < members.size(); ++c) {
    own.clear();
    for (size_t i : members[c]) {
      auto [it, fresh] = own.try_emplace(key(at[i].b, at[i].e), at[i].r);
      if (!fresh) it->second = std::min(it->second, at[i].r);
    }
    const int l = static_cast<int>(c);
    int cells_hidden = 0;
    const double cells_own = static_cast<double>(own.size());
    for (size_t i : members[c]) {
      // Each cell once, at the cluster's nearest return in it.
      double& nearest = own.at(key(at[i].b, at[i].e));
      if (nearest != at[i].r) continue;
      nearest = -1;
      bool hidden = false;
      for (int64_t db = -1; db <= 1 && !hidden; ++db)
        for (int64_t de = -1; de <= 1 && !hidden; ++de) {
          const auto it = cells.find(key(at[i].b + db, at[i].e + de));
          hidden = it != cells.end() && it->second.NearestNotOf(l) < at[i].r - o.range_gap_m;
        }
      cells_hidden += hidden;
    }
    occluded[c] = cells_own > 0 ? static_cast<double>(cells_hidden) / cells_own : 0.0;
  }
  return occluded;
}

}  // namespace lidvel::detect
