#include "io/run_dataset.hpp"

#include <algorithm>
#include <chrono>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "common/interrupt.hpp"
#include "common/progress.hpp"
#include "ego/ego_motion.hpp"
#include "io/dataset.hpp"
#include "io/files.hpp"
#include "io/detections_yaml.hpp"
#include "io/run_output.hpp"
#include "pipeline/pipeline.hpp"
#include <opencv2/core.hpp>

namespace lidvel::io {

RunSummary RunDataset(const fs::path& dataset_dir, const fs::path& out, const pipeline::PipelineOptions& options,
                      const RunSettings& settings) {
  const Dataset ds = Dataset::Open(dataset_dir);
  pipeline::ValidateOptions(options);
  if (settings.max_frames < -1)
    throw InputError("", "", "max_frames", fmt::format("{} is negative (−1 or omitted: all frames)", settings.max_frames));
  // The output must never replace what it reads: the dataset, the ONNX model.
  StagedDirectory staged(out, settings.overwrite, "run", {dataset_dir, options.onnx.model});
  fs::create_directories(staged.staging() / "clouds");
  pipeline::SensorRig rig{ds.info().T_B_L, ds.info().T_B_C, ds.info().camera};
  // Boxes on disk: detections/ (3D) and detections_2d/ (2D), whichever the file detector finds;
  // detector_2d file insists on the 2D directory.
  std::vector<std::pair<int, double>> frame_t0;
  for (const FrameRecord& f : ds.frames()) frame_t0.emplace_back(f.frame, f.t0);
  const double period = 1.0 / ds.info().frame_rate_hz;
  std::map<int, std::vector<detect::CornerBox>> boxes;
  std::map<int, std::string> bad_detection_frames;   // frame → why its detection file was unreadable
  Detection2dDirectory boxes_2d;
  const PoseStream poses = ego::SmoothPoses(ds.poses(), options.ego.smoothing_window_s);
  pipeline::DetectorInputs det_inputs;
  det_inputs.truth = &ds.gt_objects();
  det_inputs.poses = &poses;
  det_inputs.T_B_L = ds.info().T_B_L;
  det_inputs.has_camera = ds.info().camera.has_value();
  const bool file = options.detector == "file";
  if (file && (fs::is_directory(ds.dir() / "detections") || !fs::is_directory(ds.dir() / "detections_2d"))) {
    boxes = ReadDetectionDirectory(ds.dir() / "detections", frame_t0, period, &bad_detection_frames);
    det_inputs.boxes = &boxes;
  }
  if (options.detector_2d == "file" || (file && fs::is_directory(ds.dir() / "detections_2d"))) {
    boxes_2d = ReadDetection2dDirectory(ds.dir() / "detections_2d", frame_t0, period);
    det_inputs.boxes_2d = &boxes_2d.boxes;
    bad_detection_frames.insert(boxes_2d.bad_frames.begin(), boxes_2d.bad_frames.end());
  }
  std::vector<unsigned char> onnx_model;
  if (options.detector == "onnx" || options.detector_2d == "onnx") {
    if (options.onnx.model.empty()) throw InputError("", "", "onnx.model", "the onnx detector needs a model: --onnx-model PATH");
    onnx_model = ReadBinaryFile(options.onnx.model, "onnx.model");
    det_inputs.onnx_model = &onnx_model;
  }
  pipeline::Pipeline pipe(options, rig, &poses, pipeline::MakeDetector(options, det_inputs));
  std::map<std::string, int> counters;
  if (boxes_2d.unmatched_files > 0) counters["detections_2d_files_without_frame"] = boxes_2d.unmatched_files;
  const bool needs_image = options.method == "fusion" || options.detector == "onnx" || options.detector_2d == "onnx";

  std::string tracks = TracksCsvHeader();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> frame_ms;
  nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
  nlohmann::ordered_json image_errors = nlohmann::ordered_json::array();
  RunSummary summary;
  const size_t n = settings.max_frames >= 0 ? std::min<size_t>(ds.frames().size(), settings.max_frames) : ds.frames().size();
  Progress progress("run " + options.method, n, settings.progress);
  for (size_t k = 0; k < n; ++k) {
    const FrameRecord& f = ds.frames()[k];
    ThrowIfInterrupted();
    try {
      // A detection file that did not parse costs its frame (the boxes it should have given are unknown).
      if (const auto bad = bad_detection_frames.find(f.frame); bad != bad_detection_frames.end())
        throw InputError((ds.dir() / "detections").string(), "frame " + std::to_string(f.frame), "detections", bad->second);
      const PointCloud cloud = ds.LoadCloud(k);
      if (cloud.empty()) throw InputError((ds.dir() / f.lidar).string(), "frame " + std::to_string(f.frame), "", "empty frame");
      if (!ds.poses().Covers(f.t0, f.t1))
        throw InputError((ds.dir() / "poses.csv").string(), "frame " + std::to_string(f.frame), "t",
                         fmt::format("poses do not cover the frame [{:.6f}, {:.6f}] (poses span [{:.6f}, {:.6f}])", f.t0,
                                     f.t1, ds.poses().begin_time(), ds.poses().end_time()));
      cv::Mat image;
      if (needs_image && !f.image.empty()) {
        // A missing or corrupt image degrades this frame to lidar only; it is counted, not fatal.
        try {
          image = ds.LoadImage(k);
        } catch (const InputError& e) {
          spdlog::warn("frame {}: camera image not used: {}", f.frame, e.what());
          ++counters[e.field() == "image_size" ? "image_wrong_size" : "image_unreadable"];
          image_errors.push_back({{"frame", f.frame}, {"error", e.what()}});
        }
      }
      const auto t_start = std::chrono::steady_clock::now();
      pipeline::FrameInput in{f.frame, f.t0, f.t1, &cloud, image.empty() ? nullptr : &image};
      const pipeline::FrameResult r = pipe.Process(in);
      for (const auto& [name, c] : r.counters) counters[name] += c;
      frame_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count());
      for (const auto& [stage, ms] : r.stage_ms) stage_ms[stage].push_back(ms);
      tracks += TracksCsvRows(r);
      WriteCorrectedCloud((staged.staging() / "clouds" / (FrameName(f.frame) + ".pcd")).string(), r);
      ++summary.frames_processed;
    } catch (const InputError& e) {
      if (settings.strict) throw;
      spdlog::warn("skipping frame {}: {}", f.frame, e.what());
      skipped.push_back({{"frame", f.frame}, {"error", e.what()}});
      ++summary.frames_skipped;
    }
    progress.Update(k + 1);
  }
  if (summary.frames_processed == 0)
    throw InputError(dataset_dir.string(), "", "", fmt::format("no frame could be processed ({} skipped)", summary.frames_skipped));
  WriteTextAtomic(staged.staging() / "tracks.csv", tracks);

  auto stats = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    double mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    return nlohmann::ordered_json{{"mean_ms", mean},
                                  {"median_ms", v[v.size() / 2]},
                                  {"p95_ms", v[std::min(v.size() - 1, static_cast<size_t>(0.95 * v.size()))]}};
  };
  nlohmann::ordered_json j;
  j["tool"] = "lidvel";
  j["version"] = LIDVEL_VERSION;
  j["dataset"] = settings.recorded_dataset.empty() ? fs::absolute(dataset_dir).string() : settings.recorded_dataset;
  j["options"] = nlohmann::ordered_json::parse(pipeline::OptionsJson(options));
  j["frames"] = {{"total", ds.frames().size()}, {"processed", summary.frames_processed}, {"skipped", summary.frames_skipped}};
  j["skipped"] = skipped;
  j["image_errors"] = image_errors;
  j["camera"] = counters;
  nlohmann::ordered_json timing;
  for (const auto& [stage, v] : stage_ms) timing[stage] = stats(v);
  timing["frame"] = stats(frame_ms);
  j["time_per_stage"] = timing;
  summary.mean_frame_ms = timing["frame"]["mean_ms"].get<double>();
  // Error texts quote the input's bytes, which need not be UTF-8: replaced, not a failed run.
  WriteTextAtomic(staged.staging() / "run.json", j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n");
  staged.Commit();
  return summary;
}

}  // namespace lidvel::io
