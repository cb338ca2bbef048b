#include "pipeline/options.hpp"

#include <fmt/format.h>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "io/yaml_util.hpp"

namespace lidvel::pipeline {

namespace {

OptionRef MakeRef(const std::string& name, OptionRef::Kind kind) {
  OptionRef r;
  r.name = name;
  r.kind = kind;
  return r;
}

OptionRef Num(const std::string& name, double& v) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kNumber);
  r.get_number = [&v] { return v; };
  r.set_number = [&v](double x) { v = x; };
  return r;
}

OptionRef Int(const std::string& name, int& v) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kInteger);
  r.get_number = [&v] { return static_cast<double>(v); };
  r.set_number = [&v](double x) { v = static_cast<int>(x); };
  return r;
}

OptionRef Seed(const std::string& name, uint64_t& v) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kInteger);
  r.get_number = [&v] { return static_cast<double>(v); };
  r.set_number = [&v](double x) { v = static_cast<uint64_t>(x); };
  return r;
}

OptionRef Text(const std::string& name, std::string& v, std::vector<std::string> choices) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kChoice);
  r.choices = choices;
  r.get_text = [&v] { return v; };
  r.set_text = [&v, choices, name](const std::string& x) {
    if (std::find(choices.begin(), choices.end(), x) == choices.end())
      throw std::invalid_argument(fmt::format("option '{}': '{}' is not one of {}", name, x, fmt::join(choices, ", ")));
    v = x;
  };
  return r;
}

OptionRef FreeText(const std::string& name, std::string& v) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kText);
  r.get_text = [&v] { return v; };
  r.set_text = [&v](const std::string& x) { v = x; };
  return r;
}

OptionRef Flag(const std::string& name, bool& v) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kChoice);
  r.choices = {"true", "false"};
  r.get_text = [&v] { return std::string(v ? "true" : "false"); };
  r.set_text = [&v, name](const std::string& x) {
    if (x != "true" && x != "false") throw std::invalid_argument(fmt::format("option '{}': '{}' is not true or false", name, x));
    v = x == "true";
  };
  return r;
}

template <typename E>
OptionRef Choice(const std::string& name, E& v, const std::vector<std::pair<std::string, E>>& table) {
  OptionRef r = MakeRef(name, OptionRef::Kind::kChoice);
  for (const auto& [s, e] : table) r.choices.push_back(s);
  r.get_text = [&v, table] {
    for (const auto& [s, e] : table)
      if (e == v) return s;
    return std::string("?");
  };
  r.set_text = [&v, table, name, choices = r.choices](const std::string& x) {
    for (const auto& [s, e] : table)
      if (s == x) {
        v = e;
        return;
      }
    throw std::invalid_argument(fmt::format("option '{}': '{}' is not one of {}", name, x, fmt::join(choices, ", ")));
  };
  return r;
}

}  // namespace

std::vector<OptionRef> ListOptions(PipelineOptions& o) {
  using velocity::Cost;
  using velocity::Loss;
  using Ref = undistort::UndistortOptions::Reference;
  using Model = ego::EgoOptions::Model;
  return {
      Text("method", o.method, {"none", "centroid", "held", "lidar", "fusion"}),
      Text("detector", o.detector, {"oracle", "cluster", "file", "onnx"}),
      Text("detector_2d", o.detector_2d, {"none", "file", "onnx"}),
      Num("centroid_velocity_sigma_mps", o.centroid_velocity_sigma_mps),
      Flag("second_sighting_search", o.second_sighting_search),
      Flag("recovery_search", o.recovery_search),
      Int("recovery_window_updates", o.recovery_window_updates),
      Flag("lidar_with_centroid", o.lidar_with_centroid),
      Choice<Model>("ego.model", o.ego.model, {{"per_point", Model::kPerPoint}, {"frame_constant_velocity", Model::kFrameConstantVelocity}}),
      Num("ego.smoothing_window_s", o.ego.smoothing_window_s),
      Choice<ego::EgoOptions::Source>("ego.source", o.ego.source, {{"ins", ego::EgoOptions::Source::kIns}, {"odometry", ego::EgoOptions::Source::kOdometry}}),
      Flag("odometry.use_imu", o.odometry.use_imu),
      Num("oracle.center_sigma_m", o.oracle.center_sigma_m),
      Num("oracle.size_sigma_m", o.oracle.size_sigma_m),
      Num("oracle.heading_sigma_deg", o.oracle.heading_sigma_deg),
      Num("oracle.miss_rate", o.oracle.miss_rate),
      Num("oracle.false_alarms_per_frame", o.oracle.false_alarms_per_frame),
      Int("oracle.min_points", o.oracle.min_points),
      Seed("oracle.seed", o.oracle.seed),
      Num("cluster.max_range_m", o.cluster.max_range_m),
      Num("cluster.ground_threshold_m", o.cluster.ground_threshold_m),
      Num("cluster.max_height_m", o.cluster.max_height_m),
      Num("cluster.cluster_tolerance_m", o.cluster.cluster_tolerance_m),
      Int("cluster.min_points", o.cluster.min_points),
      Num("cluster.center_sigma_m", o.cluster.center_sigma_m),
      Num("cluster.center_sigma_along_m", o.cluster.center_sigma_along_m),
      Int("cluster.max_points", o.cluster.max_points),
      Num("cluster.max_length_m", o.cluster.max_length_m),
      Num("cluster.max_width_m", o.cluster.max_width_m),
      Num("cluster.merge_gap_m", o.cluster.merge_gap_m),
      Num("cluster.merge_bearing_overlap", o.cluster.merge_bearing_overlap),
      Num("cluster.merge_max_length_m", o.cluster.merge_max_length_m),
      Num("cluster.merge_max_width_m", o.cluster.merge_max_width_m),
      Num("cluster.min_height_m", o.cluster.min_height_m),
      Num("cluster.max_box_height_m", o.cluster.max_box_height_m),
      FreeText("onnx.model", o.onnx.model),
      Int("onnx.input_width", o.onnx.input_width),
      Int("onnx.input_height", o.onnx.input_height),
      Num("onnx.score_threshold", o.onnx.score_threshold),
      Num("onnx.nms_iou", o.onnx.nms_iou),
      Text("onnx.layout", o.onnx.layout, {"auto", "yolov5", "yolov8"}),
      FreeText("onnx.class_names", o.onnx.class_names),
      Num("camera_aided.min_iou", o.camera_aided.min_iou),
      Num("camera_aided.frustum_margin_px", o.camera_aided.frustum_margin_px),
      Num("camera_aided.depth_gap_m", o.camera_aided.depth_gap_m),
      Num("camera_aided.dominant_fraction", o.camera_aided.dominant_fraction),
      Int("camera_aided.min_points", o.camera_aided.min_points),
      Num("camera_aided.min_seed_iou", o.camera_aided.min_seed_iou),
      Num("camera_aided.min_score", o.camera_aided.min_score),
      Flag("refine.enabled", o.refine.enabled),
      Flag("refine.along", o.refine.along),
      Int("refine.min_points", o.refine.min_points),
      Int("refine.edge_rank", o.refine.edge_rank),
      Int("refine.offset_frames", o.refine.offset_frames),
      Num("refine.extent_tolerance_m", o.refine.extent_tolerance_m),
      Num("refine.centre_sigma_m", o.refine.centre_sigma_m),
      Num("extract.margin_m", o.extract.margin_m),
      Num("extract.margin_no_velocity_m", o.extract.margin_no_velocity_m),
      Num("extract.ground_clearance_m", o.extract.ground_clearance_m),
      Num("extract.ground_clearance_per_m", o.extract.ground_clearance_per_m),
      Num("extract.ground_ring_m", o.extract.ground_ring_m),
      Num("extract.ground_search_m", o.extract.ground_search_m),
      Int("extract.ground_min_points", o.extract.ground_min_points),
      Flag("extract.claim_low_points", o.extract.claim_low_points),
      Int("extract.low_min_points", o.extract.low_min_points),
      Num("extract.low_below_ground_m", o.extract.low_below_ground_m),
      Num("extract.low_span_margin_m", o.extract.low_span_margin_m),
      Choice<Cost>("lidar.cost", o.lidar.cost, {{"variance", Cost::kVariance}, {"planar", Cost::kPlanar}}),
      Num("lidar.voxel_size_m", o.lidar.voxel_size_m),
      Num("lidar.coarse_voxel_size_m", o.lidar.coarse_voxel_size_m),
      Num("lidar.global_weight", o.lidar.global_weight),
      Int("lidar.passes", o.lidar.passes),
      Choice<Loss>("lidar.loss", o.lidar.loss, {{"none", Loss::kNone}, {"huber", Loss::kHuber}, {"cauchy", Loss::kCauchy}}),
      Num("lidar.loss_scale_m", o.lidar.loss_scale_m),
      Num("lidar.planar_loss_scale_m", o.lidar.planar_loss_scale_m),
      Num("lidar.min_plane_extent_m", o.lidar.min_plane_extent_m),
      Flag("lidar.decorrelate_time", o.lidar.decorrelate_time),
      Num("lidar.plane_thickness_sigmas", o.lidar.plane_thickness_sigmas),
      Num("lidar.prior_sigma_mps", o.lidar.prior_sigma_mps),
      Num("lidar.vertical_prior_sigma_mps", o.lidar.vertical_prior_sigma_mps),
      Num("lidar.range_noise_m", o.lidar.range_noise_m),
      Num("lidar.planarity_ratio", o.lidar.planarity_ratio),
      Int("lidar.min_points", o.lidar.min_points),
      Int("lidar.min_voxel_points", o.lidar.min_voxel_points),
      Int("lidar.min_plane_points", o.lidar.min_plane_points),
      Int("lidar.min_plane_passes", o.lidar.min_plane_passes),
      Num("lidar.pass_gap_s", o.lidar.pass_gap_s),
      Num("lidar.min_time_span_s", o.lidar.min_time_span_s),
      Num("lidar.covariance_inflation", o.lidar.covariance_inflation),
      Num("lidar.covariance_floor_mps", o.lidar.covariance_floor_mps),
      Num("lidar.normal_sigma_rad", o.lidar.normal_sigma_rad),
      Num("lidar.covariance_speed_fraction", o.lidar.covariance_speed_fraction),
      Num("lidar.search_max_speed_mps", o.lidar.search_max_speed_mps),
      Num("lidar.search_voxel_m", o.lidar.search_voxel_m),
      Num("held.max_speed_mps", o.held.max_speed_mps),
      Num("held.voxel_m", o.held.voxel_m),
      Num("held.velocity_sigma_mps", o.held.velocity_sigma_mps),
      Int("camera.max_corners", o.camera.max_corners),
      Num("camera.corner_quality", o.camera.corner_quality),
      Num("camera.corner_min_distance_px", o.camera.corner_min_distance_px),
      Int("camera.lk_window_px", o.camera.lk_window_px),
      Int("camera.lk_levels", o.camera.lk_levels),
      Num("camera.forward_backward_px", o.camera.forward_backward_px),
      Num("camera.ransac_px", o.camera.ransac_px),
      Int("camera.min_features", o.camera.min_features),
      Num("camera.mask_radius_px", o.camera.mask_radius_px),
      Num("camera.depth_sigma_rel", o.camera.depth_sigma_rel),
      Num("camera.flow_sigma_px", o.camera.flow_sigma_px),
      Num("camera.pose_rotation_sigma_deg", o.camera.pose_rotation_sigma_deg),
      Num("camera.pose_translation_sigma_m", o.camera.pose_translation_sigma_m),
      Num("camera.roi_margin_px", o.camera.roi_margin_px),
      Flag("camera_ego.enabled", o.camera_ego.enabled),
      Int("camera_ego.max_corners", o.camera_ego.max_corners),
      Num("camera_ego.corner_quality", o.camera_ego.corner_quality),
      Num("camera_ego.corner_min_distance_px", o.camera_ego.corner_min_distance_px),
      Num("camera_ego.depth_radius_px", o.camera_ego.depth_radius_px),
      Num("camera_ego.depth_consistency", o.camera_ego.depth_consistency),
      Num("camera_ego.min_depth_m", o.camera_ego.min_depth_m),
      Num("camera_ego.max_depth_m", o.camera_ego.max_depth_m),
      Int("camera_ego.lk_window_px", o.camera_ego.lk_window_px),
      Int("camera_ego.lk_levels", o.camera_ego.lk_levels),
      Num("camera_ego.forward_backward_px", o.camera_ego.forward_backward_px),
      Num("camera_ego.ransac_px", o.camera_ego.ransac_px),
      Int("camera_ego.min_inliers", o.camera_ego.min_inliers),
      Num("camera_ego.max_correction_deg", o.camera_ego.max_correction_deg),
      Num("camera_ego.max_correction_m", o.camera_ego.max_correction_m),
      Num("camera_ego.relative_rotation_sigma_deg", o.camera_ego.relative_rotation_sigma_deg),
      Num("camera_ego.relative_translation_sigma_m", o.camera_ego.relative_translation_sigma_m),
      Num("camera.gate_chi2", o.camera.gate_chi2),
      Flag("camera.update_at_image_time", o.camera.update_at_image_time),
      Num("tracker.iou_threshold", o.tracker.iou_threshold),
      Num("tracker.gate_distance_m", o.tracker.gate_distance_m),
      Int("tracker.min_hits", o.tracker.min_hits),
      Int("tracker.max_age", o.tracker.max_age),
      Flag("tracker.merge_split_detections", o.tracker.merge_split_detections),
      Num("tracker.merge_slack_m", o.tracker.merge_slack_m),
      Num("tracker.kalman.accel_sigma_mps2", o.tracker.kalman.accel_sigma_mps2),
      Num("tracker.kalman.yaw_rate_sigma_radps", o.tracker.kalman.yaw_rate_sigma_radps),
      Num("tracker.kalman.size_sigma_mps", o.tracker.kalman.size_sigma_mps),
      Num("tracker.kalman.box_center_sigma_m", o.tracker.kalman.box_center_sigma_m),
      Num("tracker.kalman.box_yaw_sigma_deg", o.tracker.kalman.box_yaw_sigma_deg),
      Num("tracker.kalman.box_size_sigma_m", o.tracker.kalman.box_size_sigma_m),
      Num("tracker.kalman.score_sigma", o.tracker.kalman.score_sigma),
      Num("tracker.kalman.init_velocity_sigma_mps", o.tracker.kalman.init_velocity_sigma_mps),
      Num("tracker.kalman.velocity_gate_chi2", o.tracker.kalman.velocity_gate_chi2),
      Choice<Ref>("undistort.reference", o.undistort.reference,
                  {{"frame_start", Ref::kFrameStart}, {"frame_end", Ref::kFrameEnd}, {"camera", Ref::kCamera}}),
      Num("undistort.camera_time_offset_s", o.undistort.camera_time_offset_s),
      Num("undistort.moving_speed_mps", o.undistort.moving_speed_mps),
      Num("undistort.moving_significance_chi2", o.undistort.moving_significance_chi2),
  };
}

void LoadOptionsYaml(PipelineOptions& o, const std::string& path) {
  const YAML::Node root = io::LoadYamlFile(path);
  auto opts = ListOptions(o);
  std::map<std::string, OptionRef*> by_name;
  for (OptionRef& r : opts) by_name[r.name] = &r;
  std::function<void(const YAML::Node&, const std::string&)> walk = [&](const YAML::Node& n, const std::string& prefix) {
    if (!n.IsMap()) throw InputError(path, "", prefix.empty() ? "<root>" : prefix, "expected a mapping");
    for (const auto& kv : n) {
      const std::string key = io::Join(prefix, kv.first.as<std::string>());
      if (kv.second.IsMap()) {
        walk(kv.second, key);
        continue;
      }
      const auto it = by_name.find(key);
      if (it == by_name.end()) throw InputError(path, "", key, "unknown option");
      OptionRef& r = *it->second;
      try {
        if (r.kind == OptionRef::Kind::kChoice || r.kind == OptionRef::Kind::kText) {
          r.set_text(kv.second.as<std::string>());
        } else {
          const double v = kv.second.as<double>();
          if (r.kind == OptionRef::Kind::kInteger && v != std::floor(v))
            throw InputError(path, "", key, "expected an integer");
          r.set_number(v);
        }
      } catch (const YAML::Exception&) {
        throw InputError(path, "", key, "expected a number");
      } catch (const std::invalid_argument& e) {
        throw InputError(path, "", key, e.what());
      }
    }
  };
  walk(root, "");
  try {
    ValidateOptions(o);
  } catch (const std::invalid_argument& e) {
    throw InputError(path, "", "", e.what());
  }
}

std::string OptionsJson(const PipelineOptions& const_o) {
  PipelineOptions o = const_o;
  nlohmann::ordered_json j;
  for (const OptionRef& r : ListOptions(o)) {
    nlohmann::ordered_json::json_pointer ptr("/" + [&] {
      std::string s = r.name;
      std::replace(s.begin(), s.end(), '.', '/');
      return s;
    }());
    if (r.kind == OptionRef::Kind::kChoice || r.kind == OptionRef::Kind::kText) j[ptr] = r.get_text();
    else if (r.kind == OptionRef::Kind::kInteger) j[ptr] = static_cast<long long>(r.get_number());
    else j[ptr] = r.get_number();
  }
  return j.dump(2);
}

void ValidateOptions(const PipelineOptions& o) {
  auto positive = [](const char* name, double v) {
    if (!(v > 0)) throw std::invalid_argument(fmt::format("option '{}' must be > 0 (is {})", name, v));
  };
  positive("lidar.voxel_size_m", o.lidar.voxel_size_m);
  positive("lidar.coarse_voxel_size_m", o.lidar.coarse_voxel_size_m);
  positive("lidar.loss_scale_m", o.lidar.loss_scale_m);
  positive("lidar.planar_loss_scale_m", o.lidar.planar_loss_scale_m);
  positive("lidar.covariance_inflation", o.lidar.covariance_inflation);
  positive("centroid_velocity_sigma_mps", o.centroid_velocity_sigma_mps);
  if (o.lidar.passes < 1) throw std::invalid_argument("option 'lidar.passes' must be >= 1");
  if (o.lidar.global_weight < 0) throw std::invalid_argument("option 'lidar.global_weight' must be >= 0");
  if (o.tracker.min_hits < 1) throw std::invalid_argument("option 'tracker.min_hits' must be >= 1");
  if (o.recovery_window_updates < 1) throw std::invalid_argument("option 'recovery_window_updates' must be >= 1");
  if (o.tracker.max_age < 0) throw std::invalid_argument("option 'tracker.max_age' must be >= 0");
  if (o.onnx.input_width < 32 || o.onnx.input_height < 32) throw std::invalid_argument("option 'onnx.input_width/height' must be >= 32");
  positive("onnx.nms_iou", o.onnx.nms_iou);
  positive("camera_aided.depth_gap_m", o.camera_aided.depth_gap_m);
  if (o.oracle.miss_rate < 0 || o.oracle.miss_rate > 1) throw std::invalid_argument("option 'oracle.miss_rate' must be in [0, 1]");
  positive("lidar.pass_gap_s", o.lidar.pass_gap_s);
  if (o.lidar.min_plane_passes < 1) throw std::invalid_argument("option 'lidar.min_plane_passes' must be >= 1");
  if (o.lidar.plane_thickness_sigmas < 0) throw std::invalid_argument("option 'lidar.plane_thickness_sigmas' must be >= 0");
  if (o.lidar.normal_sigma_rad < 0 || o.lidar.covariance_floor_mps < 0 || o.lidar.covariance_speed_fraction < 0)
    throw std::invalid_argument("options 'lidar.normal_sigma_rad', 'lidar.covariance_floor_mps', 'lidar.covariance_speed_fraction' must be >= 0");
  positive("refine.centre_sigma_m", o.refine.centre_sigma_m);
  if (o.refine.offset_frames < 1) throw std::invalid_argument("option 'refine.offset_frames' must be >= 1");
  if (o.refine.edge_rank < 0) throw std::invalid_argument("option 'refine.edge_rank' must be >= 0");
}

}  // namespace lidvel::pipeline
