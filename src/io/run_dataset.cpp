#include "io/run_dataset.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "common/progress.hpp"
#include "ego/ego_motion.hpp"
#include "io/dataset.hpp"
#include "io/files.hpp"
#include "io/detections_yaml.hpp"
#include "io/result_bag.hpp"
#include "io/run_output.hpp"
#include "pipeline/pipeline.hpp"
#include <opencv2/core.hpp>

namespace lidvel::io {

namespace {

// The dataset directory of SPEC §6 as a FrameSource: its times are already relative.
class DatasetSource : public FrameSource {
 public:
  explicit DatasetSource(const fs::path& dir)
      : ds_(Dataset::Open(dir)), rig_{ds_.info().T_B_L, ds_.info().T_B_C, ds_.info().camera} {}
  const Dataset& dataset() const { return ds_; }
  size_t size() const override { return ds_.frames().size(); }
  const pipeline::SensorRig& rig() const override { return rig_; }
  const PoseStream& poses() const override { return ds_.poses(); }
  double frame_rate_hz() const override { return ds_.info().frame_rate_hz; }
  int64_t time_origin_ns() const override { return 0; }
  std::pair<double, double> Span(size_t k) const override { return {ds_.frames()[k].t0, ds_.frames()[k].t1}; }
  SourceFrame Load(size_t k, bool with_image) override {
    const FrameRecord& f = ds_.frames()[k];
    SourceFrame s;
    s.frame = f.frame;
    s.t0 = f.t0;
    s.t1 = f.t1;
    s.image_t = f.t0;   // the simulator's camera exposes at the frame start
    s.where = (ds_.dir() / f.lidar).string() + ": frame " + std::to_string(f.frame);
    s.cloud = ds_.LoadCloud(k);
    if (s.cloud.empty()) throw InputError((ds_.dir() / f.lidar).string(), "frame " + std::to_string(f.frame), "", "empty frame");
    if (with_image && !f.image.empty()) {
      // A missing or corrupt image degrades this frame to lidar only; it is counted, not fatal.
      try {
        s.image = ds_.LoadImage(k);
      } catch (const InputError& e) {
        spdlog::warn("frame {}: {}", f.frame, e.what());
        ++image_unreadable_;
      }
    }
    return s;
  }
  nlohmann::ordered_json Describe() const override { return {{"kind", "dataset"}}; }
  int image_unreadable_ = 0;

 private:
  Dataset ds_;
  pipeline::SensorRig rig_;
};

nlohmann::ordered_json Stats(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  double mean = 0;
  for (double x : v) mean += x;
  mean /= static_cast<double>(v.size());
  return nlohmann::ordered_json{{"mean_ms", mean},
                                {"median_ms", v[v.size() / 2]},
                                {"p95_ms", v[std::min(v.size() - 1, static_cast<size_t>(0.95 * v.size()))]}};
}

}  // namespace

std::string AbsoluteTimeText(int64_t origin_ns, double t_rel_s) {
  const int64_t ns = origin_ns + static_cast<int64_t>(std::llround(t_rel_s * 1e9));
  const int64_t s = ns >= 0 ? ns / 1000000000 : -((-ns + 999999999) / 1000000000);
  return fmt::format("{}.{:09d}", s, ns - s * 1000000000);
}

RunSummary RunInput(const std::vector<std::string>& inputs, const fs::path& out, const pipeline::PipelineOptions& options,
                    const RunSettings& settings) {
  if (inputs.empty()) throw InputError("", "", "", "no input given");
  const bool bags = std::all_of(inputs.begin(), inputs.end(), [](const std::string& p) { return IsBagPath(p); });
  if (!bags && (inputs.size() > 1 || !fs::is_directory(inputs.front())))
    throw InputError(inputs.front(), "", "",
                     fs::exists(inputs.front()) ? "not a dataset directory or a .bag file (several inputs must all be .bag files)"
                                                : "does not exist");
  pipeline::ValidateOptions(options);

  // The detectors' extra inputs exist only for dataset directories: truth (oracle), boxes on disk (file).
  std::unique_ptr<FrameSource> source;
  DatasetSource* dataset = nullptr;
  if (bags) {
    if (options.detector == "oracle" || options.detector == "file" || options.detector_2d == "file")
      throw std::invalid_argument("detector '" + options.detector + (options.detector_2d == "file" ? "' / detector_2d 'file'" : "'") +
                                  " needs a dataset directory (ground truth or detections/); on a bag use --detector cluster or onnx");
    source = OpenBags(inputs, settings.bag);
  } else {
    auto d = std::make_unique<DatasetSource>(inputs.front());
    dataset = d.get();
    source = std::move(d);
  }
  StagedDirectory staged(out, settings.overwrite);
  fs::create_directories(staged.staging() / "clouds");
  const pipeline::SensorRig rig = source->rig();
  const double period = 1.0 / source->frame_rate_hz();
  const PoseStream poses = ego::SmoothPoses(source->poses(), options.ego.smoothing_window_s);
  pipeline::DetectorInputs det_inputs;
  det_inputs.poses = &poses;
  det_inputs.T_B_L = rig.T_B_L;
  det_inputs.has_camera = rig.camera.has_value();
  std::map<int, std::vector<detect::CornerBox>> boxes;
  Detection2dDirectory boxes_2d;
  std::map<std::string, int> counters;
  if (dataset) {
    const Dataset& ds = dataset->dataset();
    det_inputs.truth = &ds.gt_objects();
    // Boxes on disk: detections/ (3D) and detections_2d/ (2D), whichever the file detector finds;
    // detector_2d file insists on the 2D directory.
    std::vector<std::pair<int, double>> frame_t0;
    for (const FrameRecord& f : ds.frames()) frame_t0.emplace_back(f.frame, f.t0);
    const bool file = options.detector == "file";
    if (file && (fs::is_directory(ds.dir() / "detections") || !fs::is_directory(ds.dir() / "detections_2d"))) {
      boxes = ReadDetectionDirectory(ds.dir() / "detections", frame_t0, period);
      det_inputs.boxes = &boxes;
    }
    if (options.detector_2d == "file" || (file && fs::is_directory(ds.dir() / "detections_2d"))) {
      boxes_2d = ReadDetection2dDirectory(ds.dir() / "detections_2d", frame_t0, period);
      det_inputs.boxes_2d = &boxes_2d.boxes;
    }
    if (boxes_2d.unmatched_files > 0) counters["detections_2d_files_without_frame"] = boxes_2d.unmatched_files;
  }
  std::vector<unsigned char> onnx_model;
  if (options.detector == "onnx" || options.detector_2d == "onnx") {
    if (options.onnx.model.empty()) throw InputError("", "", "onnx.model", "the onnx detector needs a model: --onnx-model PATH");
    onnx_model = ReadBinaryFile(options.onnx.model, "onnx.model");
    det_inputs.onnx_model = &onnx_model;
  }
  pipeline::Pipeline pipe(options, rig, &poses, pipeline::MakeDetector(options, det_inputs));
  const bool needs_image = options.method == "fusion" || options.detector == "onnx" || options.detector_2d == "onnx";
  std::unique_ptr<ResultBagWriter> result_bag;
  if (bags && settings.result_bag)
    result_bag = std::make_unique<ResultBagWriter>(staged.staging() / "result.bag", source->time_origin_ns());

  std::string tracks = TracksCsvHeader();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> frame_ms;
  nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
  RunSummary summary;
  const size_t n = settings.max_frames >= 0 ? std::min<size_t>(source->size(), settings.max_frames) : source->size();
  Progress progress("run " + options.method, n, settings.progress);
  for (size_t k = 0; k < n; ++k) {
    const auto [t0, t1] = source->Span(k);
    try {
      SourceFrame f = source->Load(k, needs_image);
      if (!source->poses().Covers(f.t0, f.t1))
        throw InputError(f.where, "", "t",
                         fmt::format("poses do not cover the frame [{:.6f}, {:.6f}] s (poses span [{:.6f}, {:.6f}] s)", f.t0,
                                     f.t1, source->poses().begin_time(), source->poses().end_time()));
      const auto t_start = std::chrono::steady_clock::now();
      pipeline::FrameInput in{f.frame, f.t0, f.t1, &f.cloud, f.image.empty() ? nullptr : &f.image};
      const pipeline::FrameResult r = pipe.Process(in);
      for (const auto& [name, c] : r.counters) counters[name] += c;
      frame_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count());
      for (const auto& [stage, ms] : r.stage_ms) stage_ms[stage].push_back(ms);
      tracks += TracksCsvRows(r, source->time_origin_ns());
      WriteCorrectedCloud((staged.staging() / "clouds" / (FrameName(f.frame) + ".pcd")).string(), r, f.index);
      if (result_bag) {
        // The cloud before the object correction: ego-motion undistortion only (SPEC §3 step 1).
        const PointCloud ego_world = ego::ToWorld(f.cloud, f.t0, f.t1, poses, rig.T_B_L, options.ego);
        result_bag->Write(r, ego_world, poses.At(r.t_ref));
      }
      ++summary.frames_processed;
    } catch (const InputError& e) {
      if (settings.strict) throw;
      spdlog::warn("skipping frame {}: {}", k, e.what());
      skipped.push_back({{"frame", k}, {"t0", AbsoluteTimeText(source->time_origin_ns(), t0)}, {"error", e.what()}});
      ++summary.frames_skipped;
    }
    progress.Update(k + 1);
  }
  if (summary.frames_processed == 0)
    throw InputError(inputs.front(), "", "", fmt::format("no frame could be processed ({} skipped)", summary.frames_skipped));
  if (dataset && dataset->image_unreadable_ > 0) counters["image_unreadable"] = dataset->image_unreadable_;
  WriteTextAtomic(staged.staging() / "tracks.csv", tracks);
  if (result_bag) result_bag->Close();

  nlohmann::ordered_json j;
  j["tool"] = "lidvel";
  j["version"] = LIDVEL_VERSION;
  if (bags) {
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const std::string& b : inputs) list.push_back(fs::absolute(b).string());
    j["dataset"] = list;
  } else {
    j["dataset"] = settings.recorded_dataset.empty() ? fs::absolute(inputs.front()).string() : settings.recorded_dataset;
  }
  j["input"] = source->Describe();
  j["options"] = nlohmann::ordered_json::parse(pipeline::OptionsJson(options));
  j["frames"] = {{"total", source->size()}, {"processed", summary.frames_processed}, {"skipped", summary.frames_skipped}};
  j["skipped"] = skipped;
  j["camera"] = counters;
  nlohmann::ordered_json timing;
  for (const auto& [stage, v] : stage_ms) timing[stage] = Stats(v);
  timing["frame"] = Stats(frame_ms);
  j["time_per_stage"] = timing;
  summary.mean_frame_ms = timing["frame"]["mean_ms"].get<double>();
  WriteTextAtomic(staged.staging() / "run.json", j.dump(2) + "\n");
  staged.Commit();
  return summary;
}

RunSummary RunDataset(const fs::path& dataset, const fs::path& out, const pipeline::PipelineOptions& options,
                      const RunSettings& settings) {
  return RunInput({dataset.string()}, out, options, settings);
}

}  // namespace lidvel::io
