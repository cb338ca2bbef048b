#pragma once
// The state of one object at one time, as the ground truth, the detectors and the tracker
// report it (SPEC §6 gt/objects.csv and tracks.csv share these fields).
#include <string>

#include "geometry/box.hpp"

namespace lidvel {

struct ObjectState {
  double t = 0;
  int id = 0;
  std::string cls;
  Box3 box;
  Vec3 velocity = Vec3::Zero();  // world frame, m/s
  double yaw_rate = 0;           // rad/s
};

}  // namespace lidvel
