#pragma once
// A rigid object seen by an oscillating scan, without the full simulator: points on the visible
// faces of a box (side, rear, roof) hit at random times in one frame, moved by v·t, with range
// noise. The known answer of the estimator tests and the load of the benchmarks.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::sim {

struct SyntheticObject {
  std::vector<Vec3> points;
  std::vector<double> dt;
};

SyntheticObject MakeSyntheticObject(int n_points, const Vec3& velocity, uint64_t seed, double noise_m = 0.02,
                                    double frame_s = 0.1);

}  // namespace lidvel::sim
