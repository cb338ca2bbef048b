#pragma once
// Closed-form planar kinematics: speed v(t) = v0 + a t (held at 0 once it stops), heading
// θ(t) = θ0 + ω t. Integrating (v0 + a s)(cos θ, sin θ) in closed form avoids any step-size error
// in the ground truth that the estimators are scored against.
#include "sim/scenario.hpp"

namespace lidvel::sim {

struct PlanarState {
  Vec3 xyz = Vec3::Zero();      // bottom-face centre (objects) or vehicle origin (ego)
  double yaw = 0;
  Vec3 velocity = Vec3::Zero();
  double yaw_rate = 0;
  Iso3 T() const;               // object/vehicle frame to world
};

PlanarState Evaluate(const Motion& m, double t);

}  // namespace lidvel::sim
