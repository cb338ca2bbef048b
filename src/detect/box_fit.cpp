#include "detect/box_fit.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace lidvel::detect {

namespace {

constexpr double kPi = 3.141592653589793;

// The rectangle with its length along the longer side.
Rectangle Oriented(const Eigen::Vector2d& centre, double a, double b, double yaw) {
  Rectangle r;
  r.centre = centre;
  r.length = a;
  r.width = b;
  r.yaw = yaw;
  if (b > a) {
    std::swap(r.length, r.width);
    r.yaw += 0.5 * kPi;
  }
  return r;
}

}  // namespace

Rectangle MinAreaRectangle(const std::vector<Eigen::Vector2d>& xy) {
  std::vector<cv::Point2f> pts;
  pts.reserve(xy.size());
  for (const auto& p : xy) pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  const cv::RotatedRect r = cv::minAreaRect(pts);
  return Oriented(Eigen::Vector2d(r.center.x, r.center.y), r.size.width, r.size.height, r.angle * kPi / 180.0);
}

Rectangle LShapeRectangle(const std::vector<Eigen::Vector2d>& xy, double step_deg, double d0_m) {
  if (xy.empty()) return {};
  const int steps = std::max(1, static_cast<int>(std::lround(90.0 / step_deg)));
  std::vector<double> c1(xy.size()), c2(xy.size());
  double best_score = -1, best_theta = 0;
  for (int k = 0; k < steps; ++k) {
    const double theta = k * (0.5 * kPi / steps);
    const Eigen::Vector2d e1(std::cos(theta), std::sin(theta)), e2(-std::sin(theta), std::cos(theta));
    for (size_t i = 0; i < xy.size(); ++i) {
      c1[i] = e1.dot(xy[i]);
      c2[i] = e2.dot(xy[i]);
    }
    const auto [a1, b1] = std::minmax_element(c1.begin(), c1.end());
    const auto [a2, b2] = std::minmax_element(c2.begin(), c2.end());
    double score = 0;
    for (size_t i = 0; i < xy.size(); ++i) {
      const double d1 = std::min(*b1 - c1[i], c1[i] - *a1), d2 = std::min(*b2 - c2[i], c2[i] - *a2);
      score += 1.0 / std::max(std::min(d1, d2), d0_m);
    }
    if (score > best_score) {
      best_score = score;
      best_theta = theta;
    }
  }
  const Rectangle r = RectangleAtHeading(xy, best_theta);
  return Oriented(r.centre, r.length, r.width, best_theta);
}

Rectangle RectangleAtHeading(const std::vector<Eigen::Vector2d>& xy, double yaw) {
  Rectangle r;
  r.yaw = yaw;
  if (xy.empty()) return r;
  const Eigen::Vector2d e1(std::cos(yaw), std::sin(yaw)), e2(-std::sin(yaw), std::cos(yaw));
  double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
  for (const Eigen::Vector2d& p : xy) {
    lo1 = std::min(lo1, e1.dot(p)), hi1 = std::max(hi1, e1.dot(p));
    lo2 = std::min(lo2, e2.dot(p)), hi2 = std::max(hi2, e2.dot(p));
  }
  r.centre = 0.5 * (lo1 + hi1) * e1 + 0.5 * (lo2 + hi2) * e2;
  r.length = hi1 - lo1;
  r.width = hi2 - lo2;
  return r;
}

}  // namespace lidvel::detect
