#pragma once
// The footprint rectangle of a cluster's points (x, y in the world frame): the minimum-area
// rectangle (OpenCV), or the search-based L-shape fit of Zhang et al., "Efficient L-Shape Fitting
// for Vehicle Detection Using Laser Scanners" (IV 2017), closeness criterion: over headings θ in
// [0°, 90°), each point scores 1 / max(d, d0) for its distance d to the nearer of the two nearest
// rectangle edges, and the heading with the largest sum wins — a car seen from a corner is boxed
// by its two visible faces, where the minimum area ties the faces with the hypotenuse.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::detect {

struct Rectangle {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double length = 0, width = 0;   // length ≥ width
  double yaw = 0;                 // heading of the length axis, rad
};

Rectangle MinAreaRectangle(const std::vector<Eigen::Vector2d>& xy);
// `step_deg`: the heading search's step; `d0_m`: the closeness floor (the paper's 0.01 m).
Rectangle LShapeRectangle(const std::vector<Eigen::Vector2d>& xy, double step_deg = 1.0, double d0_m = 0.01);
// The bounding rectangle of `xy` with its length axis at heading `yaw` (rad): length along yaw,
// width across it, whichever of the two is longer (this one alone may have length < width).
Rectangle RectangleAtHeading(const std::vector<Eigen::Vector2d>& xy, double yaw);

}  // namespace lidvel::detect
