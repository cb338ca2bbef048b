#include "detect/detection2d.hpp"

#include <Eigen/Core>
#include <algorithm>

#include "geometry/assignment.hpp"

namespace lidvel::detect {

double Iou2D(const Box2D& a, const Box2D& b) {
  const double iw = std::min(a.x2, b.x2) - std::max(a.x1, b.x1);
  const double ih = std::min(a.y2, b.y2) - std::max(a.y1, b.y1);
  if (iw <= 0 || ih <= 0) return 0;
  const double inter = iw * ih;
  return inter / (a.area() + b.area() - inter);
}

std::optional<Box2D> ProjectBox(const Box3& box_world, const Iso3& T_W_C, const CameraIntrinsics& K, double min_depth_m) {
  const Iso3 T_C_W = T_W_C.inverse();
  Box2D r{1e18, 1e18, -1e18, -1e18};
  for (const Vec3& c : box_world.Corners()) {
    const Vec3 p = T_C_W * c;
    if (p.z() < min_depth_m) return std::nullopt;
    const double u = K.fx * p.x() / p.z() + K.cx, v = K.fy * p.y() / p.z() + K.cy;
    r.x1 = std::min(r.x1, u);
    r.x2 = std::max(r.x2, u);
    r.y1 = std::min(r.y1, v);
    r.y2 = std::max(r.y2, v);
  }
  r.x1 = std::max(r.x1, 0.0);
  r.y1 = std::max(r.y1, 0.0);
  r.x2 = std::min(r.x2, static_cast<double>(K.width));
  r.y2 = std::min(r.y2, static_cast<double>(K.height));
  if (r.x2 <= r.x1 || r.y2 <= r.y1) return std::nullopt;
  return r;
}

std::vector<int> AssociateByIou(const std::vector<std::optional<Box2D>>& projected, const std::vector<Box2D>& boxes,
                                double min_iou) {
  std::vector<int> out(projected.size(), -1);
  if (projected.empty() || boxes.empty()) return out;
  constexpr double kForbidden = 1e6;
  Eigen::MatrixXd cost = Eigen::MatrixXd::Constant(static_cast<int>(projected.size()), static_cast<int>(boxes.size()), kForbidden);
  for (size_t i = 0; i < projected.size(); ++i) {
    if (!projected[i]) continue;
    for (size_t j = 0; j < boxes.size(); ++j) {
      const double iou = Iou2D(*projected[i], boxes[j]);
      if (iou >= min_iou) cost(static_cast<int>(i), static_cast<int>(j)) = 1.0 - iou;
    }
  }
  return Hungarian(cost, kForbidden);
}

std::string CanonicalClass(const std::string& name) {
  std::string s = name;
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (s == "person" || s == "pedestrian") return "pedestrian";
  if (s == "bicycle" || s == "motorcycle" || s == "motorbike" || s == "rider" || s == "cyclist") return "cyclist";
  if (s == "bus" || s == "truck" || s == "trailer") return "truck";
  if (s == "car") return "car";
  return s;
}

}  // namespace lidvel::detect
