#pragma once
// The `run` command: a dataset through the pipeline into a run output directory. A frame whose
// file is bad (corrupt, NaN, times outside the frame, poses missing) is skipped, counted and
// reported in run.json — or, with `strict`, stops the run with that error.
#include <filesystem>
#include <string>

#include "pipeline/options.hpp"

namespace lidvel::io {

struct RunSettings {
  bool overwrite = false;
  bool progress = true;
  bool strict = false;
  int max_frames = -1;             // −1: all
  std::string recorded_dataset;    // non-empty: the dataset path run.json records (a staged suite's final path)
};

struct RunSummary {
  int frames_processed = 0;
  int frames_skipped = 0;
  double mean_frame_ms = 0;
};

RunSummary RunDataset(const std::filesystem::path& dataset, const std::filesystem::path& out,
                      const pipeline::PipelineOptions& options, const RunSettings& settings);

}  // namespace lidvel::io
