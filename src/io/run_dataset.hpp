#pragma once
// The `run` command: an input (a dataset directory, or one or more ROS 1 bags of one recording)
// through the pipeline into a run output directory. One loop for every input kind: each is a
// FrameSource (io/frame_source.hpp). A frame whose data is bad (corrupt, NaN, times outside the
// frame, poses missing) is skipped, counted and reported in run.json — or, with `strict`, stops
// the run with that error.
#include <filesystem>
#include <string>
#include <vector>

#include "io/frame_source.hpp"
#include "io/kitti_raw.hpp"
#include "pipeline/options.hpp"

namespace lidvel::io {

struct RunSettings {
  bool overwrite = false;
  bool progress = true;
  bool strict = false;
  int max_frames = -1;             // −1: all
  std::string recorded_dataset;    // non-empty: the dataset path run.json records (a staged suite's final path)
  BagOptions bag;                  // bag inputs only
  KittiOptions kitti;              // KITTI raw drives only
  // The result recording: auto = OUT/result.bag for a ROS 1 input, OUT/result.mcap for a ROS 2
  // one, none otherwise; bag, mcap or none for any input.
  std::string result_format = "auto";
};

struct RunSummary {
  int frames_processed = 0;
  int frames_skipped = 0;
  double mean_frame_ms = 0;
};

// INPUT: one dataset directory, KITTI drive or published layout; one or more .bag files (any order;
// one stream); or one ROS 2 recording (a rosbag2 directory, .mcap or .db3).
RunSummary RunInput(const std::vector<std::string>& inputs, const std::filesystem::path& out,
                    const pipeline::PipelineOptions& options, const RunSettings& settings);
RunSummary RunDataset(const std::filesystem::path& dataset, const std::filesystem::path& out,
                      const pipeline::PipelineOptions& options, const RunSettings& settings);

}  // namespace lidvel::io
