// The lidar odometry on simulated Livox Horizon frames (24,000 points a 100 ms frame): the time
// per frame of RegisterFrame, map update included, on one thread (the odometry runs no parallel
// loop). Frames 1..N after the first (whose motion needs the second frame) are timed.
#include <benchmark/benchmark.h>

#include "io/scenario_yaml.hpp"
#include "odometry/lidar_odometry.hpp"
#include "sim/simulator.hpp"

using namespace lidvel;

namespace {

constexpr const char* kDrive = R"(
name: odometry_bench
seed: 19
duration_s: 1.3
lidar: {model: livox_horizon}
ego: {speed_mps: 10, yaw_rate_dps: 10}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [25, 3.5, 0], yaw_deg: 180}, speed_mps: 10}
static: {random_boxes: 25, area: [-10, 90, -40, 40]}
)";

struct Frames {
  std::vector<sim::SimFrame> frames;
  std::vector<odometry::ImuSample> imu;
  Iso3 T_B_L;
};

const Frames& Drive() {
  static const Frames f = [] {
    const sim::Simulator sim(io::ParseScenario(kDrive, "odometry_bench.yaml"));
    Frames out;
    for (int k = 0; k < sim.frame_count(); ++k) out.frames.push_back(sim.RenderFrame(k));
    out.imu = sim.ImuSamples();
    out.T_B_L = sim.T_B_L();
    return out;
  }();
  return f;
}

void BM_OdometryFrame(benchmark::State& state) {
  const Frames& d = Drive();
  odometry::OdometryOptions o;
  o.use_imu = state.range(0) != 0;
  for (auto _ : state) {
    state.PauseTiming();
    odometry::LidarOdometry odo(o, d.T_B_L);
    const odometry::LookAhead next{&d.frames[1].cloud, d.frames[1].t0, d.frames[1].t1};
    odo.RegisterFrame(d.frames[0].cloud, d.frames[0].t0, d.frames[0].t1, &d.imu, {}, &next);
    state.ResumeTiming();
    for (size_t k = 1; k < d.frames.size(); ++k)
      benchmark::DoNotOptimize(odo.RegisterFrame(d.frames[k].cloud, d.frames[k].t0, d.frames[k].t1, &d.imu, {}));
  }
  // Frames a second: its inverse is the time per frame.
  state.SetItemsProcessed(static_cast<int64_t>(state.iterations()) * static_cast<int64_t>(d.frames.size() - 1));
}

}  // namespace

BENCHMARK(BM_OdometryFrame)->Arg(1)->Arg(0)->ArgName("imu")->Unit(benchmark::kMillisecond)->UseRealTime();
