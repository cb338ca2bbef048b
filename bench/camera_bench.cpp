// The per-frame camera stage: KLT tangential velocity of six objects on a simulated 1520×568
// image pair, with the camera's own motion from the static scene (SPEC budget: ≤ 10 ms median
// on this 2-core machine).
#include <benchmark/benchmark.h>
#include <opencv2/imgproc.hpp>

#include "fusion/camera_ego.hpp"
#include "fusion/camera_velocity.hpp"
#include "sim/motion.hpp"
#include "sim/simulator.hpp"

using namespace lidvel;

namespace {

struct Scene {
  cv::Mat gray[2];
  Iso3 T_W_C[2];
  std::vector<std::vector<Vec3>> pts[2];
  std::vector<Vec3> v;
  std::vector<Vec3> statics;   // frame 1's static returns (world), for the camera's own motion
  CameraIntrinsics K;
};

const Scene& GetScene() {
  static const Scene scene = [] {
    sim::Scenario sc;
    sc.name = "bench_camera";
    sc.seed = 3;
    sc.duration_s = 0.3;
    sc.camera = sim::CameraSpec{};
    sc.ego.speed_mps = 6;
    sc.statics.random_boxes = 10;
    const double xs[6] = {14, 20, 26, 32, 38, 45}, ys[6] = {-6, 5, -9, 8, -4, 3};
    for (int i = 0; i < 6; ++i) {
      sim::ObjectSpec o;
      o.id = i + 1;
      o.motion.start_xyz = Vec3(xs[i], ys[i], 0);
      o.motion.start_yaw_deg = i % 2 ? -90 : 90;
      o.motion.speed_mps = 5 + i;
      sc.objects.push_back(o);
    }
    const sim::Simulator sim(sc);
    Scene s;
    s.K = sc.camera->intrinsics;
    for (int k = 0; k < 2; ++k) {
      const sim::SimFrame f = sim.RenderFrame(k + 1);
      cv::cvtColor(f.image, s.gray[k], cv::COLOR_BGR2GRAY);
      s.T_W_C[k] = sim.TrueEgoPose(f.t0) * sim.T_B_C();
      const auto by_object = sim.ObjectPointsAtT0(f);
      s.pts[k].resize(6);
      for (const auto& [id, pts] : by_object) s.pts[k][id - 1] = pts;
      if (k == 0)
        for (size_t i = 0; i < f.cloud.size(); ++i)
          if (f.labels[i] == 0) s.statics.push_back(sim.TrueEgoPose(f.t0 + f.cloud.t[i]) * sim.T_B_L() * f.cloud.xyz[i]);
    }
    for (const auto& o : sc.objects) s.v.push_back(sim::Evaluate(o.motion, 0.15).velocity);
    return s;
  }();
  return scene;
}

// The whole per-frame camera stage: the camera's own motion from the static scene, then the six
// objects (BM_CameraObjectsOnly: the objects alone, for comparison).
void CameraStage(benchmark::State& state, bool with_ego) {
  const Scene& s = GetScene();
  fusion::CameraVelocityOptions o;
  int valid = 0, ego_valid = 0;
  for (auto _ : state) {
    valid = 0;
    if (with_ego) {
      const auto e = fusion::EstimateCameraEgoMotion(s.gray[0], s.gray[1], s.statics, s.T_W_C[0], s.T_W_C[1], s.K, {});
      ego_valid = e.valid;
    }
    std::vector<fusion::CameraRequest> requests;
    for (int i = 0; i < 6; ++i) requests.push_back({{&s.gray[0], s.T_W_C[0], s.pts[0][i], {}}, {&s.gray[1], s.T_W_C[1], s.pts[1][i], {}}, 0.1, s.v[i]});
    for (const auto& r : fusion::EstimateCameraVelocities(requests, s.K, o)) valid += r.valid;
  }
  state.counters["objects_measured"] = valid;
  if (with_ego) state.counters["ego_measured"] = ego_valid;
}

void BM_CameraStageSixObjects(benchmark::State& state) { CameraStage(state, true); }
void BM_CameraObjectsOnly(benchmark::State& state) { CameraStage(state, false); }

}  // namespace

BENCHMARK(BM_CameraStageSixObjects)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
BENCHMARK(BM_CameraObjectsOnly)->Unit(benchmark::kMillisecond)->Repetitions(5)->ReportAggregatesOnly(true);
