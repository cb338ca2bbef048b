#include "geometry/box.hpp"

#include <algorithm>
#include <boost/geometry.hpp>
#include <boost/geometry/geometries/point_xy.hpp>
#include <boost/geometry/geometries/polygon.hpp>
#include <cmath>

namespace lidvel {
namespace bg = boost::geometry;
using BgPoint = bg::model::d2::point_xy<double>;
using BgPolygon = bg::model::polygon<BgPoint>;

Vec3 Box3::ToLocal(const Vec3& p) const {
  const Vec3 d = p - bottom_center;
  const double c = std::cos(yaw), s = std::sin(yaw);
  return Vec3(c * d.x() + s * d.y(), -s * d.x() + c * d.y(), d.z());
}

bool Box3::Contains(const Vec3& p, double margin) const {
  const Vec3 q = ToLocal(p);
  return std::abs(q.x()) <= 0.5 * l + margin && std::abs(q.y()) <= 0.5 * w + margin &&
         q.z() >= -margin && q.z() <= h + margin;
}

std::array<Vec3, 8> Box3::Corners() const {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double xs[4] = {0.5 * l, 0.5 * l, -0.5 * l, -0.5 * l};
  const double ys[4] = {0.5 * w, -0.5 * w, -0.5 * w, 0.5 * w};
  std::array<Vec3, 8> out;
  for (int i = 0; i < 4; ++i) {
    const Vec3 d(c * xs[i] - s * ys[i], s * xs[i] + c * ys[i], 0);
    out[i] = bottom_center + d;
    out[i + 4] = bottom_center + d + Vec3(0, 0, h);
  }
  return out;
}

static BgPolygon Footprint(const Box3& b) {
  const auto c = b.Corners();
  BgPolygon poly;
  for (int i = 0; i < 4; ++i) bg::append(poly.outer(), BgPoint(c[i].x(), c[i].y()));
  bg::append(poly.outer(), BgPoint(c[0].x(), c[0].y()));
  bg::correct(poly);
  return poly;
}

static double FootprintOverlap(const Box3& a, const Box3& b) {
  if (a.l <= 0 || a.w <= 0 || b.l <= 0 || b.w <= 0) return 0.0;
  // Cheap reject: footprints farther apart than their half diagonals cannot overlap.
  const double ra = 0.5 * std::hypot(a.l, a.w), rb = 0.5 * std::hypot(b.l, b.w);
  if ((a.bottom_center.head<2>() - b.bottom_center.head<2>()).norm() > ra + rb) return 0.0;
  std::vector<BgPolygon> inter;
  bg::intersection(Footprint(a), Footprint(b), inter);
  double area = 0;
  for (const auto& p : inter) area += bg::area(p);
  return area;
}

double IouBev(const Box3& a, const Box3& b) {
  const double inter = FootprintOverlap(a, b);
  const double uni = a.l * a.w + b.l * b.w - inter;
  return uni > 0 ? inter / uni : 0.0;
}

Box3 Transformed(const Iso3& T, const Box3& b) {
  Box3 out = b;
  out.bottom_center = T * b.bottom_center;
  out.yaw = WrapAngle(b.yaw + YawOf(T.linear()));
  return out;
}

double Iou3d(const Box3& a, const Box3& b) {
  const double z0 = std::max(a.bottom_center.z(), b.bottom_center.z());
  const double z1 = std::min(a.bottom_center.z() + a.h, b.bottom_center.z() + b.h);
  if (z1 <= z0) return 0.0;
  const double inter = FootprintOverlap(a, b) * (z1 - z0);
  const double uni = a.Volume() + b.Volume() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace lidvel
