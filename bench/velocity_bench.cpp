// The lidar velocity estimator: the closed-form solve of the paper's cost against the Ceres
// (autodiff) formulation of the same cost, on the same points and voxel sets, in one binary —
// the ratio of their times is the figure to quote. Also the full planar estimator.
#include <benchmark/benchmark.h>

#include "sim/synthetic.hpp"
#include "velocity/lidar_velocity.hpp"

using namespace lidvel;

namespace {

struct Problem {
  sim::SyntheticObject obj;
  velocity::PointSets sets;
  std::vector<double> w;
};

Problem Make(int n) {
  Problem p;
  p.obj = sim::MakeSyntheticObject(n, Vec3(6, -3, 0), 7);
  std::vector<Vec3> corrected(p.obj.points.size());
  for (size_t i = 0; i < corrected.size(); ++i) corrected[i] = p.obj.points[i];
  p.sets = velocity::VoxelSets(corrected, 0.5, 1.0, 4);
  p.w.assign(p.obj.points.size(), 1.0);
  return p;
}

void BM_VarianceClosedForm(benchmark::State& state) {
  const Problem p = Make(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(velocity::SolveVarianceClosedForm(p.obj.points, p.obj.dt, p.sets, p.w));
}

void BM_VarianceCeres(benchmark::State& state) {
  const Problem p = Make(static_cast<int>(state.range(0)));
  for (auto _ : state) benchmark::DoNotOptimize(velocity::SolveVarianceCeres(p.obj.points, p.obj.dt, p.sets, p.w));
}

void BM_PlanarEstimator(benchmark::State& state) {
  const Problem p = Make(static_cast<int>(state.range(0)));
  velocity::LidarVelocityOptions o;
  for (auto _ : state) benchmark::DoNotOptimize(velocity::EstimateLidarVelocity(p.obj.points, p.obj.dt, o, Vec3(5, -2, 0)));
}

void BM_VarianceEstimator(benchmark::State& state) {
  const Problem p = Make(static_cast<int>(state.range(0)));
  velocity::LidarVelocityOptions o;
  o.cost = velocity::Cost::kVariance;
  for (auto _ : state) benchmark::DoNotOptimize(velocity::EstimateLidarVelocity(p.obj.points, p.obj.dt, o, Vec3(5, -2, 0)));
}

}  // namespace

BENCHMARK(BM_VarianceClosedForm)->Arg(200)->Arg(2000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VarianceCeres)->Arg(200)->Arg(2000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PlanarEstimator)->Arg(200)->Arg(2000)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_VarianceEstimator)->Arg(200)->Arg(2000)->Unit(benchmark::kMicrosecond);
