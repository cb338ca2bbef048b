#include "sim/motion.hpp"

#include <cmath>

namespace lidvel::sim {

// Below this yaw rate (rad/s) the turning formulas divide by ~0; over 10 s the straight-line
// formula then differs from the exact arc by less than a micrometre.
constexpr double kStraightYawRate = 1e-9;

Iso3 PlanarState::T() const {
  return MakePose(xyz, Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix());
}

PlanarState Evaluate(const Motion& m, double t) {
  const double v0 = m.speed_mps, a = m.accel_mps2, w = m.yaw_rate_dps * kDegToRad;
  const double th0 = m.start_yaw_deg * kDegToRad;
  // Motion stops where the speed would cross zero (a braking object stays put, heading too).
  double tm = t;
  bool stopped = false;
  if (a < 0 && v0 + a * t < 0) {
    tm = -v0 / a;
    stopped = true;
  }
  const double th = th0 + w * tm, v = v0 + a * tm;
  PlanarState s;
  if (std::abs(w) < kStraightYawRate) {
    const double d = v0 * tm + 0.5 * a * tm * tm;
    s.xyz = m.start_xyz + Vec3(d * std::cos(th0), d * std::sin(th0), 0);
  } else {
    // ∫(v0+as)cos(θ0+ωs)ds = [(v0+as)sinθ/ω + a cosθ/ω²], ∫(v0+as)sinθ ds = [−(v0+as)cosθ/ω + a sinθ/ω²]
    const double fx = v * std::sin(th) / w + a * std::cos(th) / (w * w) -
                      (v0 * std::sin(th0) / w + a * std::cos(th0) / (w * w));
    const double fy = -v * std::cos(th) / w + a * std::sin(th) / (w * w) -
                      (-v0 * std::cos(th0) / w + a * std::sin(th0) / (w * w));
    s.xyz = m.start_xyz + Vec3(fx, fy, 0);
  }
  s.yaw = WrapAngle(th);
  s.velocity = stopped ? Vec3::Zero() : Vec3(v * std::cos(th), v * std::sin(th), 0);
  s.yaw_rate = stopped ? 0.0 : w;
  return s;
}

}  // namespace lidvel::sim
