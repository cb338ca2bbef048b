#include "detect/extract.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidvel::detect {

// The quick-reject radius allows for a velocity guess off by its whole value over this long a
// frame (10 Hz frames are 0.1 s; this leaves room for 5 Hz).
constexpr double kReachSlack_s = 0.2;

namespace {

// Point i moved to the query box's time along the query's velocity guess.
Vec3 AtBoxTime(const ObjectQuery& Q, const PointCloud& c, size_t i, double t0) {
  return Q.velocity ? Vec3(c.xyz[i] - (t0 + c.t[i] - Q.t_box) * *Q.velocity) : c.xyz[i];
}

// The box growth: narrow with a track's velocity guess, wide for a new object or a two-box guess.
double Margin(const ObjectQuery& Q, const ExtractOptions& o) {
  return Q.velocity && !Q.velocity_rough ? o.margin_m : o.margin_no_velocity_m;
}

// Height above the local ground below which a return is ground.
double Clearance(const Vec3& p, const Vec3& sensor, const ExtractOptions& o) {
  return o.ground_clearance_m + o.ground_clearance_per_m * (p - sensor).norm();
}

// The ground under each object: the low returns in a ring around its box (the box's own bottom
// is only as good as the detector's centre noise, a tenth of a metre), their lower third (returns
// of low clutter or of the object's own skirt sit above the ground).
std::vector<double> LocalGround(const PointCloud& c, double t0, const std::vector<ObjectQuery>& qs, const std::vector<double>& reach,
                                const ExtractOptions& o) {
  std::vector<std::vector<double>> ring(qs.size());
  for (size_t i = 0; i < c.size(); ++i)
    for (size_t q = 0; q < qs.size(); ++q) {
      const ObjectQuery& Q = qs[q];
      const Vec3& p = c.xyz[i];
      if (std::abs(p.z() - Q.box.bottom_center.z()) > o.ground_search_m) continue;
      if ((p - Q.box.bottom_center).head<2>().norm() > reach[q] + o.ground_ring_m) continue;
      const Vec3 pm = AtBoxTime(Q, c, i, t0);
      if (!Q.box.Contains(Vec3(pm.x(), pm.y(), Q.box.bottom_center.z() + 0.5 * Q.box.h), o.margin_m + o.ground_ring_m) ||
          Q.box.Contains(Vec3(pm.x(), pm.y(), Q.box.bottom_center.z() + 0.5 * Q.box.h), o.margin_m))
        continue;
      ring[q].push_back(p.z());
    }
  std::vector<double> ground(qs.size());
  for (size_t q = 0; q < qs.size(); ++q) {
    ground[q] = qs[q].box.bottom_center.z();
    auto& z = ring[q];
    if (static_cast<int>(z.size()) < o.ground_min_points) continue;
    std::nth_element(z.begin(), z.begin() + static_cast<long>(z.size() / 3), z.end());
    ground[q] = z[z.size() / 3];
  }
  return ground;
}

// The footprint an object's own returns span, in its box's axes (motion-compensated).
struct Span {
  double x0 = 1e18, x1 = -1e18, y0 = 1e18, y1 = -1e18;
  bool empty() const { return x0 > x1; }
};

Span ReturnsSpan(const PointCloud& c, double t0, const Vec3& c_sensor, const ObjectQuery& Q, const std::vector<int>& points,
                 const ExtractOptions& o) {
  Span span;
  if (!Q.velocity || static_cast<int>(points.size()) < o.low_min_points) return span;
  for (int i : points) {
    const Vec3 l = Q.box.ToLocal(AtBoxTime(Q, c, static_cast<size_t>(i), t0));
    span.x0 = std::min(span.x0, l.x()), span.x1 = std::max(span.x1, l.x());
    span.y0 = std::min(span.y0, l.y()), span.y1 = std::max(span.y1, l.y());
  }
  if (span.empty()) return span;
  // Beyond a visible face, seen from the sensor, the object's body shadows the ground up to its
  // far side: the span reaches the box's far edge there (a face seen from the sensor's side).
  const Vec3 s = Q.box.ToLocal(c_sensor);
  const double hl = 0.5 * Q.box.l, hw = 0.5 * Q.box.w;
  if (s.x() > span.x1) span.x0 = std::min(span.x0, -hl);
  if (s.x() < span.x0) span.x1 = std::max(span.x1, hl);
  if (s.y() > span.y1) span.y0 = std::min(span.y0, -hw);
  if (s.y() < span.y0) span.y1 = std::max(span.y1, hw);
  return span;
}

// Returns at ground height under the object itself (tyres, sills): the object hides the ground
// there, so a low return inside the footprint its own returns span is the object's. The visible
// ground ends at the object's faces, outside that span; the span is grown by the range noise (a
// face seen edge-on spans no width at all).
std::vector<std::vector<int>> ClaimLowPoints(const PointCloud& c, double t0, const Vec3& c_sensor, const std::vector<ObjectQuery>& qs,
                                             const std::vector<std::vector<int>>& out, const std::vector<char>& assigned,
                                             const std::vector<double>& ground, const ExtractOptions& o) {
  std::vector<Span> span(qs.size());
  for (size_t q = 0; q < qs.size(); ++q) span[q] = ReturnsSpan(c, t0, c_sensor, qs[q], out[q], o);
  std::vector<std::vector<int>> low(qs.size());
  for (size_t i = 0; i < c.size(); ++i) {
    if (assigned[i]) continue;
    for (size_t q = 0; q < qs.size(); ++q) {
      if (span[q].empty()) continue;
      const Vec3 p = AtBoxTime(qs[q], c, i, t0);
      const Vec3 l = qs[q].box.ToLocal(p);
      const double e = o.low_span_margin_m;
      if (l.x() < span[q].x0 - e || l.x() > span[q].x1 + e || l.y() < span[q].y0 - e || l.y() > span[q].y1 + e) continue;
      const double above = p.z() - ground[q];
      if (above < -o.low_below_ground_m || above >= Clearance(p, c_sensor, o)) continue;
      low[q].push_back(static_cast<int>(i));
      break;
    }
  }
  return low;
}

}  // namespace

std::vector<std::vector<int>> ExtractObjectPoints(const PointCloud& c, double t0, const Vec3& c_sensor, const std::vector<ObjectQuery>& qs,
                                                  const ExtractOptions& o, std::vector<std::vector<int>>* low_out) {
  std::vector<std::vector<int>> out(qs.size());
  std::vector<double> reach(qs.size());
  for (size_t q = 0; q < qs.size(); ++q) {
    const double m = Margin(qs[q], o);
    const double smear = qs[q].velocity ? qs[q].velocity->norm() * kReachSlack_s : 0.0;
    reach[q] = 0.5 * std::hypot(qs[q].box.l, qs[q].box.w) + m + smear;
  }
  const std::vector<double> ground = LocalGround(c, t0, qs, reach, o);
  // Each return to the nearest box (centre to centre, at its own time) that holds it above the
  // local ground.
  std::vector<char> assigned(c.size(), 1);
  for (size_t i = 0; i < c.size(); ++i) {
    int best = -1;
    double best_d = std::numeric_limits<double>::infinity();
    for (size_t q = 0; q < qs.size(); ++q) {
      const ObjectQuery& Q = qs[q];
      const Vec3 p = AtBoxTime(Q, c, i, t0);
      const double d = (p - Q.box.bottom_center).head<2>().norm();
      if (d > reach[q] || d >= best_d) continue;
      const double m = Margin(Q, o);
      if (p.z() - ground[q] < Clearance(p, c_sensor, o) || !(Q.box.Contains(p, m) || (Q.track_box && Q.track_box->Contains(p, m))))
        continue;
      best = static_cast<int>(q);
      best_d = d;
    }
    if (best >= 0) out[static_cast<size_t>(best)].push_back(static_cast<int>(i));
    else assigned[i] = 0;
  }
  if (low_out) low_out->assign(qs.size(), {});
  if (!o.claim_low_points) return out;
  std::vector<std::vector<int>> low = ClaimLowPoints(c, t0, c_sensor, qs, out, assigned, ground, o);
  if (low_out) {
    *low_out = std::move(low);
    return out;
  }
  for (size_t q = 0; q < qs.size(); ++q) {
    if (low[q].empty()) continue;
    out[q].insert(out[q].end(), low[q].begin(), low[q].end());
    std::sort(out[q].begin(), out[q].end());
  }
  return out;
}

}  // namespace lidvel::detect
