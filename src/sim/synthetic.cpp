#include "sim/synthetic.hpp"

#include <cmath>

#include "common/rng.hpp"

namespace lidvel::sim {

SyntheticObject MakeSyntheticObject(int n, const Vec3& v, uint64_t seed, double noise, double frame_s, double yaw_rate) {
  const CounterRng rng(seed, 99);
  SyntheticObject o;
  // A 4.5 × 1.8 × 1.5 m box 20 m ahead and 6 m to the side: its rear (normal −x), its side
  // (normal −y) and its roof (normal +z) face the sensor.
  const Vec3 c(20, 6, 0.75), half(2.25, 0.9, 0.75);
  o.centre = c;
  for (int i = 0; i < n; ++i) {
    const uint64_t k = static_cast<uint64_t>(i);
    const double face = rng.Uniform(k, 0);
    const double a = rng.Uniform(k, 1, -1, 1), b = rng.Uniform(k, 2, -1, 1);
    Vec3 p;
    Vec3 nrm;
    if (face < 0.4) {
      p = c + Vec3(-half.x(), a * half.y(), b * half.z());
      nrm = -Vec3::UnitX();
    } else if (face < 0.85) {
      p = c + Vec3(a * half.x(), -half.y(), b * half.z());
      nrm = -Vec3::UnitY();
    } else {
      p = c + Vec3(a * half.x(), b * half.y(), half.z());
      nrm = Vec3::UnitZ();
    }
    const double t = rng.Uniform(k, 3, 0, frame_s);
    const Eigen::AngleAxisd turn(yaw_rate * t, Vec3::UnitZ());
    const Vec3 n_t = turn * nrm;
    o.points.push_back((yaw_rate == 0 ? Vec3(p + t * v) : Vec3(c + t * v + turn * (p - c))) + noise * rng.Normal(k, 4) * n_t);
    o.dt.push_back(t);
    o.normals.push_back(n_t);
  }
  return o;
}

}  // namespace lidvel::sim
