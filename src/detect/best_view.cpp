#include "detect/best_view.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

namespace lidvel::detect {

namespace {

double RobustLargest(const std::deque<double>& v) {
  if (v.empty()) return 0;
  std::vector<double> s(v.begin(), v.end());
  std::sort(s.begin(), s.end(), std::greater<>());
  return s.size() >= 3 ? s[1] : s[0];
}

}  // namespace

void ViewSizes::Add(double l, double w, int keep) {
  length.push_back(l);
  width.push_back(w);
  while (static_cast<int>(length.size()) > std::max(1, keep)) {
    length.pop_front();
    width.pop_front();
  }
}

double ViewSizes::Length() const { return RobustLargest(length); }
double ViewSizes::Width() const { return RobustLargest(width); }

Extents GrownExtents(const ViewSizes& views, double height, const BestViewOptions& o) {
  Extents e{views.Length(), views.Width()};
  if (o.vehicle_min_length_m > 0 && e.width >= o.vehicle_min_width_m && height >= o.vehicle_min_height_m)
    e.length = std::max(e.length, o.vehicle_min_length_m);
  return e;
}

Box3 AlignedToHeading(const Box3& box, double track_yaw) {
  Box3 best = box;
  double best_diff = 1e9;
  for (int k = 0; k < 4; ++k) {
    const double yaw = WrapAngle(box.yaw + k * 0.5 * std::numbers::pi);
    const double diff = std::abs(WrapAngle(yaw - track_yaw));
    if (diff < best_diff) {
      best_diff = diff;
      best = box;
      best.yaw = yaw;
      if (k % 2) std::swap(best.l, best.w);
    }
  }
  return best;
}

Placement PlaceByVisibleFaces(const Box3& box, double length, double width, const Vec3& sensor,
                              const HiddenFaces& hidden) {
  Placement out{box, true};
  const Vec3 to_sensor = sensor - box.bottom_center;
  auto grow = [&](const Vec3& axis, double have, double want, double& extent, Vec3& kept) {
    if (want <= have) return;
    double side = axis.dot(to_sensor) >= 0 ? 1.0 : -1.0;   // the face towards the sensor
    const bool near_hidden = hidden.Hidden(std::atan2(side * axis.y(), side * axis.x()));
    const bool far_hidden = hidden.Hidden(std::atan2(-side * axis.y(), -side * axis.x()));
    if (near_hidden) side = far_hidden ? 0.0 : -side;   // neither end seen: grown both ways alike
    out.anchored = out.anchored && side != 0;
    out.box.bottom_center -= side * 0.5 * (want - have) * axis;
    extent = want;
    kept = side * axis;
  };
  grow(box.LengthAxis(), box.l, length, out.box.l, out.kept_face_length);
  grow(box.WidthAxis(), box.w, width, out.box.w, out.kept_face_width);
  return out;
}

void PlaceDetection(Detection& d, const Extents& e, const Vec3& sensor, const BestViewOptions& o) {
  const Placement p = PlaceByVisibleFaces(d.box, e.length, e.width, sensor, d.hidden_faces);
  d.box = p.box;
  d.kept_face_length = p.kept_face_length;
  d.kept_face_width = p.kept_face_width;
  if (o.trust_placed_centre && p.anchored) d.center_sigma_along_m = -1;
}

}  // namespace lidvel::detect
