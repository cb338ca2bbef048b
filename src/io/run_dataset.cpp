#include "io/run_dataset.hpp"

#include <algorithm>
#include <chrono>
#include <fmt/format.h>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>

#include "common/error.hpp"
#include "common/progress.hpp"
#include "ego/ego_motion.hpp"
#include "io/dataset.hpp"
#include "io/detections_yaml.hpp"
#include "io/run_output.hpp"
#include "odometry/lidar_odometry.hpp"
#include "pipeline/pipeline.hpp"
#include <opencv2/core.hpp>

namespace lidvel::io {

RunSummary RunDataset(const fs::path& dataset_dir, const fs::path& out, const pipeline::PipelineOptions& options,
                      const RunSettings& settings) {
  const Dataset ds = Dataset::Open(dataset_dir);
  pipeline::ValidateOptions(options);
  StagedDirectory staged(out, settings.overwrite);
  fs::create_directories(staged.staging() / "clouds");
  pipeline::SensorRig rig{ds.info().T_B_L, ds.info().T_B_C, ds.info().camera};
  // Boxes on disk: detections/ (3D) and detections_2d/ (2D), whichever the file detector finds;
  // detector_2d file insists on the 2D directory.
  std::vector<std::pair<int, double>> frame_t0;
  for (const FrameRecord& f : ds.frames()) frame_t0.emplace_back(f.frame, f.t0);
  const double period = 1.0 / ds.info().frame_rate_hz;
  std::map<int, std::vector<detect::CornerBox>> boxes;
  Detection2dDirectory boxes_2d;
  // The ego-motion: the INS poses, smoothed, or the lidar odometry, whose stream grows by each
  // frame's poses just before the pipeline takes that frame (SPEC §9).
  const bool use_odometry = options.ego.source == ego::EgoOptions::Source::kOdometry || ds.poses().empty();
  const std::string ego_reason = options.ego.source == ego::EgoOptions::Source::kOdometry ? "ego.source is odometry"
                                                                                         : "the dataset has no poses.csv";
  PoseStream poses = use_odometry ? PoseStream() : ego::SmoothPoses(ds.poses(), options.ego.smoothing_window_s);
  std::optional<odometry::LidarOdometry> odo;
  if (use_odometry) odo.emplace(options.odometry, ds.info().T_B_L);
  nlohmann::ordered_json odo_stats = {{"frames", 0}, {"frames_with_imu", 0}, {"points_excluded", 0}, {"points_contradicted", 0}};
  double first_t = 0, last_t = 0;
  pipeline::DetectorInputs det_inputs;
  det_inputs.truth = &ds.gt_objects();
  det_inputs.poses = &poses;
  det_inputs.T_B_L = ds.info().T_B_L;
  det_inputs.has_camera = ds.info().camera.has_value();
  const bool file = options.detector == "file";
  if (file && (fs::is_directory(ds.dir() / "detections") || !fs::is_directory(ds.dir() / "detections_2d"))) {
    boxes = ReadDetectionDirectory(ds.dir() / "detections", frame_t0, period);
    det_inputs.boxes = &boxes;
  }
  if (options.detector_2d == "file" || (file && fs::is_directory(ds.dir() / "detections_2d"))) {
    boxes_2d = ReadDetection2dDirectory(ds.dir() / "detections_2d", frame_t0, period);
    det_inputs.boxes_2d = &boxes_2d.boxes;
  }
  pipeline::Pipeline pipe(options, rig, &poses, pipeline::MakeDetector(options, det_inputs));
  std::map<std::string, int> counters;
  if (boxes_2d.unmatched_files > 0) counters["detections_2d_files_without_frame"] = boxes_2d.unmatched_files;
  const bool needs_image = options.method == "fusion" || options.detector == "onnx" || options.detector_2d == "onnx";

  std::string tracks = TracksCsvHeader();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> frame_ms;
  nlohmann::ordered_json skipped = nlohmann::ordered_json::array();
  RunSummary summary;
  const size_t n = settings.max_frames >= 0 ? std::min<size_t>(ds.frames().size(), settings.max_frames) : ds.frames().size();
  Progress progress("run " + options.method, n, settings.progress);
  for (size_t k = 0; k < n; ++k) {
    const FrameRecord& f = ds.frames()[k];
    try {
      const PointCloud cloud = ds.LoadCloud(k);
      if (cloud.empty()) throw InputError((ds.dir() / f.lidar).string(), "frame " + std::to_string(f.frame), "", "empty frame");
      if (!use_odometry && !poses.Covers(f.t0, f.t1))
        throw InputError((ds.dir() / "poses.csv").string(), "frame " + std::to_string(f.frame), "t",
                         fmt::format("poses do not cover the frame [{:.6f}, {:.6f}] (poses span [{:.6f}, {:.6f}])", f.t0,
                                     f.t1, ds.poses().begin_time(), ds.poses().end_time()));
      cv::Mat image;
      if (needs_image && !f.image.empty()) {
        // A missing or corrupt image degrades this frame to lidar only; it is counted, not fatal.
        try {
          image = ds.LoadImage(k);
        } catch (const InputError& e) {
          spdlog::warn("frame {}: {}", f.frame, e.what());
          ++counters["image_unreadable"];
        }
      }
      const auto t_start = std::chrono::steady_clock::now();
      double odometry_ms = 0;
      if (odo) {
        // The tracker's moving tracks, as it last left them, are kept out of the registration.
        std::vector<odometry::MovingBox> moving;
        for (const track::Track& tr : pipe.tracker().tracks())
          if (tr.hits >= 2) moving.push_back({tr.kf.box(), tr.kf.velocity(), tr.kf.time()});
        // The first frame's motion needs the second frame (odometry::LookAhead).
        PointCloud next_cloud;
        odometry::LookAhead next;
        if (odo->poses().empty() && k + 1 < n) {
          next_cloud = ds.LoadCloud(k + 1);
          next = {&next_cloud, ds.frames()[k + 1].t0, ds.frames()[k + 1].t1};
        }
        const odometry::FrameOdometry fo =
            odo->RegisterFrame(cloud, f.t0, f.t1, ds.imu().empty() ? nullptr : &ds.imu(), moving, next.cloud_lidar ? &next : nullptr);
        poses.Append(fo.poses);
        odo_stats["frames"] = odo_stats["frames"].get<int>() + 1;
        odo_stats["frames_with_imu"] = odo_stats["frames_with_imu"].get<int>() + (fo.used_imu ? 1 : 0);
        odo_stats["points_excluded"] = odo_stats["points_excluded"].get<int>() + fo.excluded;
        odo_stats["points_contradicted"] = odo_stats["points_contradicted"].get<int>() + fo.contradicted;
        odometry_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count();
      }
      pipeline::FrameInput in{f.frame, f.t0, f.t1, &cloud, image.empty() ? nullptr : &image};
      const pipeline::FrameResult r = pipe.Process(in);
      for (const auto& [name, c] : r.counters) counters[name] += c;
      frame_ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_start).count());
      for (const auto& [stage, ms] : r.stage_ms) stage_ms[stage].push_back(ms);
      if (odo) stage_ms["odometry"].push_back(odometry_ms);
      if (summary.frames_processed == 0) first_t = f.t0;
      last_t = f.t1;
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
  // ego.csv: the poses the frames were placed with, from the sample at or before the first
  // processed frame's start to the one at or after the last one's end.
  {
    const auto& s = poses.samples();
    size_t a = 0, b = s.size();
    while (a + 1 < s.size() && s[a + 1].t <= first_t) ++a;
    while (b > a + 1 && s[b - 2].t >= last_t) --b;
    WriteTextAtomic(staged.staging() / "ego.csv", PosesCsv(std::vector<StampedPose>(s.begin() + static_cast<long>(a), s.begin() + static_cast<long>(b))));
  }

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
  j["camera"] = counters;
  j["ego"] = {{"source", use_odometry ? "odometry" : "ins"}};
  if (use_odometry) {
    j["ego"]["reason"] = ego_reason;
    j["ego"]["world_frame"] = "body frame at the first frame's start";
    j["ego"]["imu"] = !ds.imu().empty() && options.odometry.use_imu;
    j["ego"]["odometry"] = odo_stats;
  }
  nlohmann::ordered_json timing;
  for (const auto& [stage, v] : stage_ms) timing[stage] = stats(v);
  timing["frame"] = stats(frame_ms);
  j["time_per_stage"] = timing;
  summary.mean_frame_ms = timing["frame"]["mean_ms"].get<double>();
  WriteTextAtomic(staged.staging() / "run.json", j.dump(2) + "\n");
  staged.Commit();
  return summary;
}

}  // namespace lidvel::io
