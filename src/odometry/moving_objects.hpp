#pragma once
// What the odometry leaves out: moving objects. A moving car registered as scene drags the ego
// estimate along with it; mapped, it leaves a trail the next frames register against.
#include <vector>

#include "geometry/box.hpp"
#include "odometry/odometry_options.hpp"

namespace lidvel::odometry {

// A tracked object as the tracker predicts it: world frame box at time t and its velocity.
struct MovingBox {
  Box3 box;
  Vec3 velocity = Vec3::Zero();
  double t = 0;
};

// For each point (world frame, at time t0 + dt_i), whether it lies inside a moving box carried
// to the point's own time and grown by the margin.
std::vector<char> InsideMovingBoxes(const std::vector<Vec3>& points_world, const std::vector<double>& dt, double t0,
                                    const std::vector<MovingBox>& boxes, const OdometryOptions& o);

}  // namespace lidvel::odometry
