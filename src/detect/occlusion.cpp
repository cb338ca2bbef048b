#include "detect/occlusion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace lidvel::detect {

void OcclusionGrid::Cell::Add(double r, int l) {
  if (r < r1) {
    if (l != l1) r2 = r1;
    r1 = r, l1 = l;
  } else if (l != l1 && r < r2) {
    r2 = r;
  }
}

int64_t OcclusionGrid::Key(int64_t b, int64_t e) const {
  return ((b % bearing_cells_ + bearing_cells_) % bearing_cells_) * 1000003 + e;
}

OcclusionGrid::OcclusionGrid(const std::vector<Vec3>& points, const std::vector<int>& label, const Vec3& sensor,
                             const OcclusionOptions& options)
    : options_(options), b_(points.size()), e_(points.size()), r_(points.size()) {
  const double cell = std::max(options.cell_deg, 1e-3) * std::numbers::pi / 180.0;
  // Bearing cells wrap around the full circle (a spinning lidar's frame has no edge).
  bearing_cells_ = static_cast<int64_t>(std::ceil(2 * std::numbers::pi / cell - 1e-9));
  constexpr double kInf = std::numeric_limits<double>::infinity();
  cells_.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3 d = points[i] - sensor;
    r_[i] = d.norm();
    b_[i] = static_cast<int64_t>((std::atan2(d.y(), d.x()) + std::numbers::pi) / cell);
    e_[i] = static_cast<int64_t>((std::atan2(d.z(), d.head<2>().norm()) + 0.5 * std::numbers::pi) / cell);
    cells_.try_emplace(Key(b_[i], e_[i]), Cell{kInf, kInf, -2}).first->second.Add(r_[i], label[i]);
  }
}

double OcclusionGrid::HiddenShare(const std::vector<size_t>& idx, int l) const {
  // Each cell once, at the returns' nearest in it.
  std::unordered_map<int64_t, double> own;
  for (size_t i : idx) {
    auto [it, fresh] = own.try_emplace(Key(b_[i], e_[i]), r_[i]);
    if (!fresh) it->second = std::min(it->second, r_[i]);
  }
  int hidden_cells = 0;
  for (size_t i : idx) {
    const auto at = own.find(Key(b_[i], e_[i]));
    if (at->second != r_[i]) continue;
    at->second = -1;   // done
    bool hidden = false;
    for (int64_t db = -1; db <= 1 && !hidden; ++db)
      for (int64_t de = -1; de <= 1 && !hidden; ++de) {
        const auto it = cells_.find(Key(b_[i] + db, e_[i] + de));
        hidden = it != cells_.end() && it->second.NearestNotOf(l) < r_[i] - options_.range_gap_m;
      }
    hidden_cells += hidden;
  }
  return own.empty() ? 0.0 : static_cast<double>(hidden_cells) / static_cast<double>(own.size());
}

std::vector<double> OccludedClusters(const std::vector<Vec3>& points, const std::vector<int>& label, int n_clusters,
                                     const Vec3& sensor, const OcclusionOptions& o) {
  std::vector<double> occluded(static_cast<size_t>(std::max(0, n_clusters)), 0.0);
  if (n_clusters <= 0 || o.cell_deg <= 0) return occluded;
  const OcclusionGrid grid(points, label, sensor, o);
  std::vector<std::vector<size_t>> members(occluded.size());
  for (size_t i = 0; i < points.size(); ++i)
    if (label[i] >= 0 && label[i] < n_clusters) members[static_cast<size_t>(label[i])].push_back(i);
  for (size_t c = 0; c < members.size(); ++c) occluded[c] = grid.HiddenShare(members[c], static_cast<int>(c));
  return occluded;
}

HiddenFaces TestFaces(const OcclusionGrid& grid, const Box3& box, const std::vector<Vec3>& pts,
                      const std::vector<size_t>& idx, int l, const OcclusionOptions& o, const std::vector<double>& heights) {
  HiddenFaces faces{box.yaw, 0};
  const Vec3 c = box.bottom_center, u = box.LengthAxis(), v = box.WidthAxis();
  // Face k's outward normal at yaw + k × 90°: +length, +width, −length, −width.
  const Vec3 normal[4] = {u, v, -u, -v};
  const double half[4] = {0.5 * box.l, 0.5 * box.w, 0.5 * box.l, 0.5 * box.w};
  std::vector<size_t> band;
  for (unsigned k = 0; k < 4; ++k) {
    band.clear();
    double lowest = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < pts.size() && j < idx.size(); ++j)
      if (normal[k].dot(pts[j] - c) >= half[k] - o.face_band_m) {
        band.push_back(idx[j]);
        lowest = std::min(lowest, j < heights.size() ? heights[j] : pts[j].z() - c.z());
      }
    if (band.empty()) continue;
    const bool top_only = o.face_min_low_share > 0 && lowest > o.face_min_low_share * box.h;
    if (top_only || grid.HiddenShare(band, l) >= o.min_fraction) faces.mask |= 1u << k;
  }
  return faces;
}

}  // namespace lidvel::detect
