#include <algorithm>
#include <cmath>
#include <numeric>

#include "detect/box_fit.hpp"
#include "detect/cluster.hpp"

namespace lidvel::detect {

namespace {

struct RayExtent {
  double bearing_lo, bearing_hi;   // relative to a reference bearing, rad
  double range_lo, range_hi;       // horizontal range from the sensor, m
};

RayExtent Extent(const std::vector<Vec3>& pts, const Vec3& s, double ref) {
  RayExtent e{1e9, -1e9, 1e18, -1e18};
  for (const Vec3& p : pts) {
    const Eigen::Vector2d d = (p - s).head<2>();
    const double b = WrapAngle(std::atan2(d.y(), d.x()) - ref), r = d.norm();
    e.bearing_lo = std::min(e.bearing_lo, b), e.bearing_hi = std::max(e.bearing_hi, b);
    e.range_lo = std::min(e.range_lo, r), e.range_hi = std::max(e.range_hi, r);
  }
  return e;
}

// Length and width of the minimum-area rectangle of the footprint.
std::pair<double, double> FootprintSize(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(a.size() + b.size());
  for (const auto* v : {&a, &b})
    for (const Vec3& p : *v) xy.emplace_back(p.x(), p.y());
  const Rectangle r = MinAreaRectangle(xy);
  return {r.length, r.width};
}

}  // namespace

std::vector<Vec3> DeskewedCluster(const PointCloud& cloud, const std::vector<size_t>& idx, double t_mid_rel,
                                  const FrameContext& frame) {
  std::vector<Vec3> pts;
  pts.reserve(idx.size());
  Vec3 centroid = Vec3::Zero();
  for (size_t i : idx) centroid += cloud.xyz[i];
  if (!idx.empty()) centroid /= static_cast<double>(idx.size());
  const Vec3 v = PredictedVelocityAt(frame, centroid);
  for (size_t i : idx) pts.push_back(cloud.xyz[i] + (t_mid_rel - cloud.t[i]) * v);
  return pts;
}

void MergeAlongRays(std::vector<std::vector<Vec3>>& clusters, const Vec3& sensor, const ClusterOptions& o,
                    std::vector<std::vector<size_t>>* members, const FrameContext* frame) {
  if (o.merge_gap_m <= 0) return;
  // Greedy, nearest pairs first, until no pair qualifies: a union the size gates refuse is not made.
  for (bool merged = true; merged;) {
    merged = false;
    std::vector<Vec3> centre(clusters.size(), Vec3::Zero());
    for (size_t i = 0; i < clusters.size(); ++i) {
      for (const Vec3& p : clusters[i]) centre[i] += p;
      centre[i] /= static_cast<double>(std::max<size_t>(1, clusters[i].size()));
    }
    std::vector<int> track(clusters.size(), -1);
    if (frame && o.merge_apart_speed_mps > 0)
      for (size_t i = 0; i < clusters.size(); ++i) track[i] = NearestPredicted(*frame, centre[i]);
    auto apart = [&](size_t i, size_t j) {
      if (track[i] < 0 || track[j] < 0 || track[i] == track[j]) return false;
      const Vec3 dv = frame->predicted[static_cast<size_t>(track[i])].velocity - frame->predicted[static_cast<size_t>(track[j])].velocity;
      return dv.head<2>().norm() >= o.merge_apart_speed_mps;
    };
    double best = 1e18;
    size_t bi = 0, bj = 0;
    for (size_t i = 0; i < clusters.size(); ++i)
      for (size_t j = i + 1; j < clusters.size(); ++j) {
        const double dc = (centre[i] - centre[j]).head<2>().norm();
        if (dc > o.merge_max_length_m + o.merge_gap_m || dc >= best || apart(i, j)) continue;
        const Eigen::Vector2d d = (centre[i] - sensor).head<2>();
        const double ref = std::atan2(d.y(), d.x());
        const RayExtent a = Extent(clusters[i], sensor, ref), b = Extent(clusters[j], sensor, ref);
        // The same bearings (the smaller interval mostly inside the other), one behind the other.
        const double overlap = std::min(a.bearing_hi, b.bearing_hi) - std::max(a.bearing_lo, b.bearing_lo);
        const double smaller = std::min(a.bearing_hi - a.bearing_lo, b.bearing_hi - b.bearing_lo);
        if (overlap < o.merge_bearing_overlap * std::max(smaller, 1e-3)) continue;
        const double gap = std::max(b.range_lo - a.range_hi, a.range_lo - b.range_hi);
        if (gap > o.merge_gap_m) continue;
        const auto [l, w] = FootprintSize(clusters[i], clusters[j]);
        if (l > o.merge_max_length_m || w > o.merge_max_width_m) continue;
        best = dc, bi = i, bj = j;
      }
    if (best < 1e18) {
      clusters[bi].insert(clusters[bi].end(), clusters[bj].begin(), clusters[bj].end());
      clusters.erase(clusters.begin() + static_cast<long>(bj));
      if (members) {
        auto& m = *members;
        m[bi].insert(m[bi].end(), m[bj].begin(), m[bj].end());
        m.erase(m.begin() + static_cast<long>(bj));
      }
      merged = true;
    }
  }
}

}  // namespace lidvel::detect
