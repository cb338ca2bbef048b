#pragma once
// A rigid object seen by an oscillating scan, without the full simulator: points on the visible
// faces of a box (side, rear, roof) hit at random times in one frame, moved by the rigid planar
// motion of its centre (velocity v, yaw rate ω about the vertical through the centre), with range
// noise along the face normal. The known answer of the estimator tests and the load of the
// benchmarks.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::sim {

struct SyntheticObject {
  std::vector<Vec3> points;
  std::vector<double> dt;
  std::vector<Vec3> normals;     // each point's face normal at its time
  Vec3 centre = Vec3::Zero();    // the box centre at t = 0
};

SyntheticObject MakeSyntheticObject(int n_points, const Vec3& velocity, uint64_t seed, double noise_m = 0.02,
                                    double frame_s = 0.1, double yaw_rate = 0.0);

}  // namespace lidvel::sim
