#pragma once
// Crispness (Sheehan et al. 2012, as the paper, SPEC §3.8): for the clouds of one object over T
// frames, aligned in a common object frame,
//   C = 1/T² Σ_i Σ_j 1/n_i Σ_k G(P^i_k − NN_j(P^i_k)),
//   G(d) = (4πσ²)^(−3/2) exp(−‖d‖²/(4σ²)) / 300,  σ = 0.05 m,
// so a perfectly crisp cloud scores about 0.6. Nearest neighbours by nanoflann k-d trees.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::eval {

struct CrispnessOptions {
  double sigma_m = 0.05;
  double normaliser = 300.0;   // the paper's scale
  int window_frames = 10;      // clouds are scored in windows of this many consecutive frames
};

double CrispnessKernel(double distance_m, const CrispnessOptions& o = {});
// Crispness of T clouds (each in the common frame); empty clouds are ignored.
double Crispness(const std::vector<std::vector<Vec3>>& clouds, const CrispnessOptions& o = {});
// Mean over consecutive windows of `window_frames` clouds.
double WindowedCrispness(const std::vector<std::vector<Vec3>>& clouds, const CrispnessOptions& o = {});

// Symmetric Chamfer distance (mean nearest-neighbour distance both ways, averaged), metres.
double Chamfer(const std::vector<Vec3>& a, const std::vector<Vec3>& b);

}  // namespace lidvel::eval
