// The lidvel command line: simulate, run, eval, suite, demo, bench (SPEC §7).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "io/scenario_yaml.hpp"
#include "sim/generate.hpp"

using namespace lidvel;

int main(int argc, char** argv) {
  CLI::App app{"lidvel: velocity of moving objects from oscillating-scan lidar + camera"};
  app.require_subcommand(1);
  bool quiet = false;
  app.add_flag("-q,--quiet", quiet, "no progress output");

  std::string scenario_path, sim_out;
  bool overwrite = false;
  auto* simulate = app.add_subcommand("simulate", "simulate a scenario YAML into a dataset directory");
  simulate->add_option("scenario", scenario_path, "scenario YAML (SPEC §6)")->required();
  simulate->add_option("-o,--output", sim_out, "dataset directory to write")->required();
  simulate->add_flag("--overwrite", overwrite, "replace an existing output directory");

  CLI11_PARSE(app, argc, argv);
  try {
    if (*simulate) {
      const sim::Scenario sc = io::LoadScenario(scenario_path);
      sim::GenerateDataset(sc, sim_out, {overwrite, !quiet});
      std::printf("dataset written to %s\n", sim_out.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lidvel: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
