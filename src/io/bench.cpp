#include "io/bench.hpp"

#include <chrono>
#include <fmt/format.h>
#include <fstream>
#include <nlohmann/json.hpp>

#include "io/files.hpp"
#include "io/run_dataset.hpp"
#include "io/suite.hpp"
#include "io/generate.hpp"
#include "sim/synthetic.hpp"
#include "velocity/lidar_velocity.hpp"

namespace lidvel::io {

namespace {

// Mean time of fn over enough repetitions to fill ~0.3 s, in microseconds.
template <typename F>
double TimeUs(F&& fn) {
  using clock = std::chrono::steady_clock;
  int reps = 1;
  for (;;) {
    const auto t0 = clock::now();
    for (int i = 0; i < reps; ++i) fn();
    const double s = std::chrono::duration<double>(clock::now() - t0).count();
    if (s > 0.3 || reps > (1 << 22)) return 1e6 * s / reps;
    reps *= 4;
  }
}

}  // namespace

std::string RunBench(const fs::path& dataset_in, const fs::path& work, bool progress) {
  std::string out;
  fs::path dataset = dataset_in;
  if (dataset.empty()) {
    dataset = work / "dataset";
    // Replaced only when it is the previous bench's dataset (StagedDirectory checks the marker).
    io::GenerateDataset(EmbeddedScenario("demo"), dataset, {true, progress});
  }
  out += fmt::format("Time per stage on {} (ms per frame; 2-core machine)\n\n", dataset.string());
  out += fmt::format("| method | detector | ego source | odometry | ego | detect | associate | camera ego-motion | velocity (+ camera) | track | undistort | frame mean | frame p95 |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  struct Config {
    std::string method, detector, ego;
    bool turn_model = true;   // tracker.kalman.turn_model (a second, joint planar solve per object)
  };
  for (const Config& c : std::vector<Config>{{"lidar", "oracle", "ins"}, {"fusion", "oracle", "ins"}, {"lidar", "cluster", "ins"},
                                             {"fusion", "oracle", "odometry"}, {"fusion", "oracle", "ins", false}}) {
    const std::string& method = c.method;
    const std::string& det = c.detector;
    pipeline::PipelineOptions o;
    o.method = method;
    o.detector = det;
    if (c.ego == "odometry") o.ego.source = ego::EgoOptions::Source::kOdometry;
    o.tracker.kalman.turn_model = c.turn_model;
    RunSettings rs;
    rs.overwrite = true;
    rs.progress = progress;
    const fs::path run = work / ("run_" + method + "_" + det + "_" + c.ego + (c.turn_model ? "" : "_cv"));
    RunDataset(dataset, run, o, rs);
    std::ifstream in(run / "run.json");
    const nlohmann::json j = nlohmann::json::parse(in);
    const auto& t = j["time_per_stage"];
    auto ms = [&](const char* k) { return t.contains(k) ? t[k]["mean_ms"].get<double>() : 0.0; };
    const std::string label = method + (c.turn_model ? "" : " (turn model off)");
    out += fmt::format("| {} | {} | {} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} | {:.2f} |\n", label, det, c.ego, ms("odometry"), ms("ego"),
                       ms("detect"), ms("associate"), ms("camera_ego"), ms("velocity"), ms("track"), ms("undistort"), ms("frame"),
                       t["frame"]["p95_ms"].get<double>());
  }
  out += "\nLidar solver, the paper's cost on the same points and voxel sets (µs per solve)\n\n"
         "| points | closed form | Ceres (autodiff) | ratio | full planar estimator (5 passes) |\n|---|---|---|---|---|\n";
  for (int n : {200, 2000}) {
    const auto obj = sim::MakeSyntheticObject(n, Vec3(6, -3, 0), 7);
    const auto sets = velocity::VoxelSets(obj.points, 0.5, 1.0, 4);
    const std::vector<double> w(obj.points.size(), 1.0);
    volatile double sink = 0;
    const double closed = TimeUs([&] { sink = sink + velocity::SolveVarianceClosedForm(obj.points, obj.dt, sets, w).x(); });
    const double ceres = TimeUs([&] { sink = sink + velocity::SolveVarianceCeres(obj.points, obj.dt, sets, w).x(); });
    velocity::LidarVelocityOptions lo;
    const double full = TimeUs([&] { sink = sink + velocity::EstimateLidarVelocity(obj.points, obj.dt, lo, Vec3(5, -2, 0)).v.x(); });
    out += fmt::format("| {} | {:.2f} | {:.1f} | {:.0f}× | {:.1f} |\n", n, closed, ceres, ceres / closed, full);
  }
  return out;
}

}  // namespace lidvel::io
