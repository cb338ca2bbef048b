// Lives in io/ because it writes files; the simulation itself is sim/simulator.
#include "io/generate.hpp"

#include <spdlog/spdlog.h>

#include "common/interrupt.hpp"
#include "common/progress.hpp"
#include "io/dataset.hpp"
#include "io/result_bag.hpp"
#include "sim/overlaps.hpp"
#include "sim/simulator.hpp"

namespace lidvel::io {

void GenerateDataset(const sim::Scenario& scenario, const std::filesystem::path& out, const GenerateOptions& options) {
  for (const sim::Overlap& o : sim::Overlaps(scenario))
    spdlog::warn("scenario {}: {}: the simulator renders both, their returns mix as on no street", scenario.name,
                 sim::Describe(o));
  io::DatasetWriter writer(out, options.overwrite);
  const sim::Simulator sim(scenario);
  io::DatasetInfo info;
  info.name = scenario.name;
  info.lidar_model = scenario.lidar.model;
  info.frame_rate_hz = scenario.frame_rate_hz;
  info.T_B_L = sim.T_B_L();
  info.T_B_C = sim.T_B_C();
  if (scenario.camera) info.camera = scenario.camera->intrinsics;
  writer.WriteInfo(info);
  writer.WritePoses(sim.InsPoses());
  writer.WriteImu(sim.ImuSamples());
  writer.WriteGroundTruth(sim.TrueEgoPoses(), sim.GroundTruthObjects());
  Progress progress("simulate " + scenario.name, static_cast<size_t>(sim.frame_count()), options.progress);
  for (int k = 0; k < sim.frame_count(); ++k) {
    ThrowIfInterrupted();
    const sim::SimFrame f = sim.RenderFrame(k);
    writer.WriteFrame(k, f.t0, f.t1, f.cloud, &f.labels, f.image.empty() ? nullptr : &f.image);
    progress.Update(static_cast<size_t>(k + 1));
  }
  writer.Commit();
  // The bag from the committed dataset, so that both hold the same frames bit for bit.
  if (options.bag) io::WriteDatasetBag(io::Dataset::Open(out), out / "drive.bag", io::kSimulatedBagEpoch_ns);
}

}  // namespace lidvel::io
