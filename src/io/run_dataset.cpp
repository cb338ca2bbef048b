#include "io/run_dataset.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "common/interrupt.hpp"
#include "common/progress.hpp"
#include "ego/ego_motion.hpp"
#include "io/dataset.hpp"
#include "io/detections_yaml.hpp"
#include "io/files.hpp"
#include "io/kitti_raw.hpp"
#include "io/published_layout.hpp"
#include "io/result_bag.hpp"
#include "io/result_mcap.hpp"
#include "io/run_output.hpp"
#include "odometry/lidar_odometry.hpp"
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
      // A missing, corrupt or wrong-size image degrades this frame to lidar only: counted, listed.
      try {
        s.image = ds_.LoadImage(k);
      } catch (const InputError& e) {
        spdlog::warn("frame {}: camera image not used: {}", f.frame, e.what());
        ++image_counts[e.field() == "image_size" ? "image_wrong_size" : "image_unreadable"];
        image_errors.push_back({{"frame", f.frame}, {"error", e.what()}});
      }
    }
    return s;
  }
  nlohmann::ordered_json Describe() const override { return {{"kind", "dataset"}}; }
  const std::vector<odometry::ImuSample>* imu() const override { return ds_.imu().empty() ? nullptr : &ds_.imu(); }
  std::map<std::string, int> image_counts;
  nlohmann::ordered_json image_errors = nlohmann::ordered_json::array();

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

// What the detectors may need besides the frames, read once: the truth (oracle) and boxes on disk
// (file) exist only for dataset directories; the ONNX model's bytes for any input.
struct DetectorFiles {
  std::map<int, std::vector<detect::CornerBox>> boxes;
  Detection2dDirectory boxes_2d;
  std::map<int, std::string> bad_frames;   // frame → why its detection file was unreadable
  std::vector<unsigned char> onnx_model;
  std::vector<ObjectState> truth_in_run_world;   // the oracle's truth, for a run in the odometry's world
};

// The truth carried into an odometry run's world, the body frame at the first frame's start
// (the simulator's world is the scenario's; the two agree only for an ego starting at the origin).
std::vector<ObjectState> TruthInOdometryWorld(const Dataset& ds) {
  const Iso3 T_run_gt = ds.gt_ego().At(ds.frames().front().t0).inverse();
  const Mat3 R = T_run_gt.linear();
  std::vector<ObjectState> out = ds.gt_objects();
  for (ObjectState& o : out) {
    o.box = Transformed(T_run_gt, o.box);
    o.velocity = R * o.velocity;
  }
  return out;
}

pipeline::DetectorInputs ReadDetectorInputs(const FrameSource& source, const DatasetSource* dataset, const pipeline::PipelineOptions& options,
                                            double period, const PoseStream& poses, const pipeline::SensorRig& rig, bool odometry,
                                            DetectorFiles& files) {
  pipeline::DetectorInputs in;
  in.poses = &poses;
  in.T_B_L = rig.T_B_L;
  in.has_camera = rig.camera.has_value();
  if (dataset) {
    const Dataset& ds = dataset->dataset();
    in.truth = &ds.gt_objects();
    if (odometry && options.detector == "oracle" && !ds.gt_ego().empty() && !ds.frames().empty()) {
      files.truth_in_run_world = TruthInOdometryWorld(ds);
      in.truth = &files.truth_in_run_world;
    }
    // Boxes on disk: detections/ (3D) and detections_2d/ (2D), whichever the file detector finds;
    // detector_2d file insists on the 2D directory.
    std::vector<std::pair<int, double>> frame_t0;
    for (const FrameRecord& f : ds.frames()) frame_t0.emplace_back(f.frame, f.t0);
    const bool file = options.detector == "file";
    if (file && (fs::is_directory(ds.dir() / "detections") || !fs::is_directory(ds.dir() / "detections_2d"))) {
      files.boxes = ReadDetectionDirectory(ds.dir() / "detections", frame_t0, period, &files.bad_frames);
      in.boxes = &files.boxes;
    }
    if (options.detector_2d == "file" || (file && fs::is_directory(ds.dir() / "detections_2d"))) {
      files.boxes_2d = ReadDetection2dDirectory(ds.dir() / "detections_2d", frame_t0, period);
      in.boxes_2d = &files.boxes_2d.boxes;
      files.bad_frames.insert(files.boxes_2d.bad_frames.begin(), files.boxes_2d.bad_frames.end());
    }
  } else if (const InputBoxes* b = source.boxes(); b && (options.detector == "file" || options.detector_2d == "file")) {
    // The input's own labels (KITTI tracking labels, the published layout's detection files).
    files.boxes = b->boxes;
    files.boxes_2d.boxes = b->boxes_2d;
    files.bad_frames = b->bad_frames;
    if (options.detector == "file") in.boxes = &files.boxes;
    in.boxes_2d = &files.boxes_2d.boxes;
  }
  if (options.detector == "onnx" || options.detector_2d == "onnx") {
    if (options.onnx.model.empty()) throw InputError("", "", "onnx.model", "the onnx detector needs a model: --onnx-model PATH");
    files.onnx_model = ReadBinaryFile(options.onnx.model, "onnx.model");
    in.onnx_model = &files.onnx_model;
  }
  return in;
}

// The input as a frame stream: a dataset directory, or one or more .bag files of one recording.
std::unique_ptr<FrameSource> OpenSource(const std::vector<std::string>& inputs, const pipeline::PipelineOptions& options,
                                        const RunSettings& settings, DatasetSource** dataset) {
  if (inputs.empty()) throw InputError("", "", "", "no input given");
  const bool bags = std::all_of(inputs.begin(), inputs.end(), [](const std::string& p) { return IsBagPath(p); });
  if (!bags && (inputs.size() > 1 || !fs::is_directory(inputs.front())))
    throw InputError(inputs.front(), "", "",
                     fs::exists(inputs.front()) ? "not a dataset directory, a KITTI raw drive, the published layout, a .bag file (several inputs must all be .bag files) or a ROS 2 recording (rosbag2 directory, .mcap, .db3)"
                                                : "does not exist");
  *dataset = nullptr;
  std::unique_ptr<FrameSource> source;
  if (bags) source = OpenBags(inputs, settings.bag);
  else if (IsKittiDrive(inputs.front())) source = OpenKittiRaw(inputs.front(), settings.kitti);
  else if (IsPublishedLayout(inputs.front())) source = OpenPublishedLayout(inputs.front());
  if (source) {
    // Ground truth exists only in a simulated dataset; boxes on disk only where the input has them.
    const bool file = options.detector == "file" || options.detector_2d == "file";
    if (options.detector == "oracle" || (file && !source->boxes()))
      throw std::invalid_argument("detector '" + options.detector + (options.detector_2d == "file" ? "' / detector_2d 'file'" : "'") +
                                  " needs " + (options.detector == "oracle" ? "a simulated dataset's ground truth" : "boxes on disk (detections/, KITTI labels)") +
                                  "; use --detector cluster or onnx" + (bags ? "" : ", or --kitti-labels FILE"));
    return source;
  }
  auto d = std::make_unique<DatasetSource>(inputs.front());
  *dataset = d.get();
  return d;
}

// OUT/result.bag or OUT/result.mcap (RunSettings::result_format).
class ResultWriter {
 public:
  ResultWriter(const std::string& format, const std::vector<std::string>& inputs, const fs::path& dir, int64_t origin_ns) {
    std::string f = format;
    if (f == "auto") f = IsRos1BagPath(inputs.front()) ? "bag" : IsBagPath(inputs.front()) ? "mcap" : "none";
    if (f == "bag") bag_ = std::make_unique<ResultBagWriter>(dir / "result.bag", origin_ns);
    else if (f == "mcap") mcap_ = std::make_unique<ResultMcapWriter>(dir / "result.mcap", origin_ns);
    else if (f != "none") throw std::invalid_argument("output format '" + format + "' (auto, bag, mcap, none)");
  }
  bool active() const { return bag_ || mcap_; }
  void Write(const pipeline::FrameResult& r, const PointCloud& ego_world, const Iso3& T_W_B) {
    if (bag_) bag_->Write(r, ego_world, T_W_B);
    if (mcap_) mcap_->Write(r, ego_world, T_W_B);
  }
  void Close() {
    if (bag_) bag_->Close();
    if (mcap_) mcap_->Close();
  }

 private:
  std::unique_ptr<ResultBagWriter> bag_;
  std::unique_ptr<ResultMcapWriter> mcap_;
};

// What the frame loop gathers for run.json.
struct RunRecord {
  std::string tracks = TracksCsvHeader();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> frame_ms;
  std::map<std::string, int> counters;
  int lidar_window_frames = 0;
  nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
  RunSummary summary;
};

void WriteRunJson(const fs::path& path, const std::vector<std::string>& inputs, bool bags, const FrameSource& source,
                  const DatasetSource* dataset, const pipeline::PipelineOptions& options, const RunSettings& settings,
                  const nlohmann::ordered_json& ego, RunRecord& rec) {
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
  j["input"] = source.Describe();
  j["options"] = nlohmann::ordered_json::parse(pipeline::OptionsJson(options));
  j["frames"] = {{"total", source.size()}, {"processed", rec.summary.frames_processed}, {"skipped", rec.summary.frames_skipped}};
  j["skipped"] = rec.skipped;
  if (dataset)
    for (const auto& [name, c] : dataset->image_counts) rec.counters[name] = c;
  j["camera"] = rec.counters;
  j["image_errors"] = dataset ? dataset->image_errors : nlohmann::ordered_json::array();
  j["ego"] = ego;
  j["lidar_window_frames"] = rec.lidar_window_frames;
  nlohmann::ordered_json timing;
  for (const auto& [stage, v] : rec.stage_ms) timing[stage] = Stats(v);
  timing["frame"] = Stats(rec.frame_ms);
  j["time_per_stage"] = timing;
  rec.summary.mean_frame_ms = timing["frame"]["mean_ms"].get<double>();
  // Error texts quote the input's bytes, which need not be UTF-8: replaced, not a failed run.
  WriteTextAtomic(path, j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n");
}

// The ego-motion of a run: the INS poses, smoothed, or the lidar odometry, whose stream grows by
// each frame's poses just before the pipeline takes that frame (SPEC §9); without poses in the
// input the odometry is used. The stream is what the pipeline reads and what OUT/ego.csv holds.
class EgoStream {
 public:
  EgoStream(const FrameSource& source, const DatasetSource* dataset, const pipeline::PipelineOptions& options)
      : odometry_(options.ego.source == ego::EgoOptions::Source::kOdometry || source.poses().empty()),
        reason_(options.ego.source == ego::EgoOptions::Source::kOdometry ? "ego.source is odometry"
                : dataset                                                  ? "the dataset has no poses.csv"
                                                                           : "the input has no poses"),
        imu_(options.odometry.use_imu ? source.imu() : nullptr),
        poses_(odometry_ ? PoseStream() : ego::SmoothPoses(source.poses(), options.ego.smoothing_window_s)) {
    if (odometry_) odo_.emplace(options.odometry, source.rig().T_B_L);
  }
  PoseStream& poses() { return poses_; }
  bool odometry() const { return odometry_; }

  // Before frame k: its poses from the odometry (the tracker's moving tracks, as it last left them,
  // kept out of the registration; the first frame's motion needs the second frame). Its time, ms.
  double BeforeFrame(size_t k, const SourceFrame& f, FrameSource& source, const track::Tracker& tracker, size_t n) {
    first_t_ = processed_ ? first_t_ : f.t0;
    last_t_ = f.t1;
    ++processed_;
    if (!odo_) return 0;
    const auto t_start = std::chrono::steady_clock::now();
    std::vector<odometry::MovingBox> moving;
    for (const track::Track& tr : tracker.tracks())
      if (tr.hits >= 2) moving.push_back({tr.kf.box(), tr.kf.velocity(), tr.kf.time()});
    SourceFrame next_frame;
    odometry::LookAhead next;
    if (odo_->poses().empty() && k + 1 < n) {
      next_frame = source.Load(k + 1, false);
      next = {&next_frame.cloud, next_frame.t0, next_frame.t1};
    }
    const odometry::FrameOdometry fo = odo_->RegisterFrame(f.cloud, f.t0, f.t1, imu_, moving, next.cloud_lidar ? &next : nullptr);
    poses_.Append(fo.poses);
    ++stats_.frames;
    stats_.frames_with_imu += fo.used_imu ? 1 : 0;
    stats_.excluded += fo.excluded;
    stats_.contradicted += fo.contradicted;
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
  }

  // The poses the frames were placed with, from the sample at or before the first processed
  // frame's start to the one at or after the last one's end.
  std::string Csv() const {
    const auto& s = poses_.samples();
    size_t a = 0, b = s.size();
    while (a + 1 < s.size() && s[a + 1].t <= first_t_) ++a;
    while (b > a + 1 && s[b - 2].t >= last_t_) --b;
    return PosesCsv(std::vector<StampedPose>(s.begin() + static_cast<long>(a), s.begin() + static_cast<long>(b)));
  }
  nlohmann::ordered_json Json() const {
    nlohmann::ordered_json j = {{"source", odometry_ ? "odometry" : "ins"}};
    if (!odometry_) return j;
    j["reason"] = reason_;
    j["world_frame"] = "body frame at the first frame's start";
    j["imu"] = imu_ != nullptr;
    j["odometry"] = {{"frames", stats_.frames}, {"frames_with_imu", stats_.frames_with_imu},
                     {"points_excluded", stats_.excluded}, {"points_contradicted", stats_.contradicted}};
    return j;
  }

 private:
  bool odometry_;
  std::string reason_;
  const std::vector<odometry::ImuSample>* imu_;
  PoseStream poses_;
  std::optional<odometry::LidarOdometry> odo_;
  struct {
    int frames = 0, frames_with_imu = 0;
    long excluded = 0, contradicted = 0;
  } stats_;
  double first_t_ = 0, last_t_ = 0;
  int processed_ = 0;
};

}  // namespace

RunSummary RunInput(const std::vector<std::string>& inputs, const fs::path& out, const pipeline::PipelineOptions& options,
                    const RunSettings& settings) {
  pipeline::ValidateOptions(options);
  if (settings.max_frames < -1)
    throw InputError("", "", "max_frames", fmt::format("{} is negative (−1 or omitted: all frames)", settings.max_frames));
  DatasetSource* dataset = nullptr;
  const std::unique_ptr<FrameSource> source = OpenSource(inputs, options, settings, &dataset);
  const bool bags = dataset == nullptr && IsBagPath(inputs.front());
  // The output must never replace what it reads: the inputs, the ONNX model.
  std::vector<fs::path> read(inputs.begin(), inputs.end());
  read.push_back(options.onnx.model);
  StagedDirectory staged(out, settings.overwrite, "run", read);
  fs::create_directories(staged.staging() / "clouds");
  const pipeline::SensorRig rig = source->rig();
  EgoStream ego_stream(*source, dataset, options);
  PoseStream& poses = ego_stream.poses();
  DetectorFiles files;
  const pipeline::DetectorInputs det_inputs = ReadDetectorInputs(*source, dataset, options, 1.0 / source->frame_rate_hz(), poses, rig,
                                                                  ego_stream.odometry(), files);
  pipeline::Pipeline pipe(options, rig, &poses, pipeline::MakeDetector(options, det_inputs));
  RunRecord rec;
  if (files.boxes_2d.unmatched_files > 0) rec.counters["detections_2d_files_without_frame"] = files.boxes_2d.unmatched_files;
  const bool needs_image = options.method == "fusion" || options.detector == "onnx" || options.detector_2d == "onnx";
  ResultWriter result(settings.result_format, inputs, staged.staging(), source->time_origin_ns());
  const size_t n = settings.max_frames >= 0 ? std::min<size_t>(source->size(), settings.max_frames) : source->size();
  Progress progress("run " + options.method, n, settings.progress);
  for (size_t k = 0; k < n; ++k) {
    ThrowIfInterrupted();
    const auto [t0, t1] = source->Span(k);
    try {
      SourceFrame f = source->Load(k, needs_image);
      // A detection file that did not parse costs its frame (the boxes it should have given are unknown).
      if (const auto bad = files.bad_frames.find(f.frame); bad != files.bad_frames.end())
        throw InputError(f.where, "frame " + std::to_string(f.frame), "detections", bad->second);
      if (!ego_stream.odometry() && !poses.Covers(f.t0, f.t1))
        throw InputError(f.where, "", "t",
                         fmt::format("poses do not cover the frame [{:.6f}, {:.6f}] s (poses span [{:.6f}, {:.6f}] s)", f.t0,
                                     f.t1, source->poses().begin_time(), source->poses().end_time()));
      const auto t_start = std::chrono::steady_clock::now();
      const double odometry_ms = ego_stream.BeforeFrame(k, f, *source, pipe.tracker(), n);
      pipeline::FrameInput in{f.frame, f.t0, f.t1, &f.cloud, f.image.empty() ? nullptr : &f.image, f.image.empty() ? -1.0 : f.image_t};
      const pipeline::FrameResult r = pipe.Process(in);
      rec.lidar_window_frames = pipe.lidar_window_frames();
      for (const auto& [name, c] : r.counters) rec.counters[name] += c;
      rec.frame_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count());
      for (const auto& [stage, ms] : r.stage_ms) rec.stage_ms[stage].push_back(ms);
      if (ego_stream.odometry()) rec.stage_ms["odometry"].push_back(odometry_ms);
      rec.tracks += TracksCsvRows(r, source->time_origin_ns());
      WriteCorrectedCloud((staged.staging() / "clouds" / (FrameName(f.frame) + ".pcd")).string(), r, f.index);
      // The cloud before the object correction: ego-motion undistortion only (SPEC §3 step 1).
      if (result.active()) result.Write(r, ego::ToWorld(f.cloud, f.t0, f.t1, poses, rig.T_B_L, options.ego), poses.At(r.t_ref));
      ++rec.summary.frames_processed;
    } catch (const InputError& e) {
      if (settings.strict) throw;
      spdlog::warn("skipping frame {}: {}", k, e.what());
      rec.skipped.push_back({{"frame", k}, {"t0", AbsoluteTimeText(source->time_origin_ns(), t0)}, {"error", e.what()}});
      ++rec.summary.frames_skipped;
    }
    progress.Update(k + 1);
  }
  if (rec.summary.frames_processed == 0)
    throw InputError(inputs.front(), "", "", fmt::format("no frame could be processed ({} skipped)", rec.summary.frames_skipped));
  WriteTextAtomic(staged.staging() / "tracks.csv", rec.tracks);
  WriteTextAtomic(staged.staging() / "ego.csv", ego_stream.Csv());
  result.Close();
  WriteRunJson(staged.staging() / "run.json", inputs, bags, *source, dataset, options, settings, ego_stream.Json(), rec);
  staged.Commit();
  return rec.summary;
}

RunSummary RunDataset(const fs::path& dataset, const fs::path& out, const pipeline::PipelineOptions& options,
                      const RunSettings& settings) {
  return RunInput({dataset.string()}, out, options, settings);
}

}  // namespace lidvel::io
