// The reference formulation: the paper's cost written literally for Ceres — each set's centroid
// c_S(v) recomputed from the corrected points inside the residual, autodiff Jacobians.
#include <ceres/ceres.h>

#include "velocity/lidar_velocity.hpp"

namespace lidvel::velocity {

namespace {

struct SetResidual {
  std::vector<Vec3> P;
  std::vector<double> dt, sqrt_w, w;
  double sqrt_set_weight = 1;

  template <typename T>
  bool operator()(T const* const* params, T* r) const {
    const T* v = params[0];
    double W = 0;
    for (double x : w) W += x;
    T c[3] = {T(0), T(0), T(0)};
    for (size_t i = 0; i < P.size(); ++i)
      for (int k = 0; k < 3; ++k) c[k] += w[i] * (P[i][k] - dt[i] * v[k]);
    for (int k = 0; k < 3; ++k) c[k] /= W;
    for (size_t i = 0; i < P.size(); ++i)
      for (int k = 0; k < 3; ++k) r[3 * i + k] = sqrt_set_weight * sqrt_w[i] * ((P[i][k] - dt[i] * v[k]) - c[k]);
    return true;
  }
};

}  // namespace

Vec3 SolveVarianceCeres(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& S,
                        const std::vector<double>& w, const Vec3& v_init) {
  double v[3] = {v_init.x(), v_init.y(), v_init.z()};
  ceres::Problem problem;
  for (size_t s = 0; s < S.sets.size(); ++s) {
    auto* res = new SetResidual;
    for (int i : S.sets[s]) {
      res->P.push_back(P[i]);
      res->dt.push_back(dt[i]);
      res->w.push_back(w[i]);
      res->sqrt_w.push_back(std::sqrt(w[i]));
    }
    res->sqrt_set_weight = std::sqrt(S.set_weight[s]);
    auto* cost = new ceres::DynamicAutoDiffCostFunction<SetResidual, 4>(res);
    cost->AddParameterBlock(3);
    cost->SetNumResiduals(static_cast<int>(3 * S.sets[s].size()));
    problem.AddResidualBlock(cost, nullptr, v);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-12;
  options.max_num_iterations = 20;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  return Vec3(v[0], v[1], v[2]);
}

}  // namespace lidvel::velocity
