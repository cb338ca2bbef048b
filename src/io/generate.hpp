#pragma once
// Simulates a whole scenario into a dataset directory (the `simulate` command).
#include <filesystem>

#include "sim/scenario.hpp"

namespace lidvel::io {

struct GenerateOptions {
  bool overwrite = false;
  bool progress = true;
  bool bag = false;   // also write the drive as a Livox recording, DATASET/drive.bag (docs/bags.md)
};

void GenerateDataset(const sim::Scenario& scenario, const std::filesystem::path& out, const GenerateOptions& options = {});

}  // namespace lidvel::io
