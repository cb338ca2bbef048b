#include "pipeline/options.hpp"

#include <algorithm>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

namespace lidvel::pipeline {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Integers travel as doubles (YAML, JSON): beyond 2⁵³ they are no longer exact.
constexpr double kMaxExactInteger = 9007199254740992.0;

// A number in [lo, hi], or in (lo, hi] with Positive.
struct Range {
  double lo = -kInf, hi = kInf;
  bool lo_open = false;
};
Range In(double lo, double hi) { return {lo, hi, false}; }
Range Positive(double hi) { return {0, hi, true}; }

OptionRef MakeRef(const std::string& name, OptionRef::Kind kind, const std::string& header, Range range = {}) {
  OptionRef r;
  r.name = name;
  r.kind = kind;
  r.header = header;
  r.min = range.lo;
  r.max = range.hi;
  r.min_open = range.lo_open;
  return r;
}

// The declarations of one stage's options: every call names the option, binds it to its field
// and states its range; `header` is where the field's comment says what it does.
class Declare {
 public:
  Declare(std::vector<OptionRef>& out, std::string header) : out_(out), header_(std::move(header)) {}

  void Num(const std::string& name, double& v, Range range) {
    OptionRef r = MakeRef(name, OptionRef::Kind::kNumber, header_, range);
    r.get_number = [&v] { return v; };
    r.set_number = [&v](double x) { v = x; };
    out_.push_back(std::move(r));
  }
  template <typename I>
  void Int(const std::string& name, I& v, Range range) {
    OptionRef r = MakeRef(name, OptionRef::Kind::kInteger, header_, range);
    r.get_number = [&v] { return static_cast<double>(v); };
    r.set_number = [&v](double x) { v = static_cast<I>(x); };
    out_.push_back(std::move(r));
  }
  void Text(const std::string& name, std::string& v, std::vector<std::string> choices) {
    OptionRef r = MakeRef(name, OptionRef::Kind::kChoice, header_);
    r.choices = choices;
    r.get_text = [&v] { return v; };
    r.set_text = [&v, choices, name](const std::string& x) {
      if (std::find(choices.begin(), choices.end(), x) == choices.end())
        throw std::invalid_argument(fmt::format("option '{}': '{}' is not one of {}", name, x, fmt::join(choices, ", ")));
      v = x;
    };
    out_.push_back(std::move(r));
  }
  void FreeText(const std::string& name, std::string& v) {
    OptionRef r = MakeRef(name, OptionRef::Kind::kText, header_);
    r.get_text = [&v] { return v; };
    r.set_text = [&v](const std::string& x) { v = x; };
    out_.push_back(std::move(r));
  }
  void Flag(const std::string& name, bool& v) {
    OptionRef r = MakeRef(name, OptionRef::Kind::kChoice, header_);
    r.choices = {"true", "false"};
    r.get_text = [&v] { return std::string(v ? "true" : "false"); };
    r.set_text = [&v, name](const std::string& x) {
      if (x != "true" && x != "false") throw std::invalid_argument(fmt::format("option '{}': '{}' is not true or false", name, x));
      v = x == "true";
    };
    out_.push_back(std::move(r));
  }
  template <typename E>
  void Choice(const std::string& name, E& v, const std::vector<std::pair<std::string, E>>& table) {
    OptionRef r = MakeRef(name, OptionRef::Kind::kChoice, header_);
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
    out_.push_back(std::move(r));
  }

 private:
  std::vector<OptionRef>& out_;
  std::string header_;
};

void DeclarePipeline(PipelineOptions& o, Declare d) {
  d.Text("method", o.method, {"none", "centroid", "held", "lidar", "fusion"});
  d.Text("detector", o.detector, {"oracle", "cluster", "file", "onnx"});
  d.Text("detector_2d", o.detector_2d, {"none", "file", "onnx"});
  d.Num("centroid_velocity_sigma_mps", o.centroid_velocity_sigma_mps, Positive(100));
  d.Flag("second_sighting_search", o.second_sighting_search);
  d.Int("young_search_updates", o.young_search_updates, In(0, 1000));
  d.Num("young_search_reach_mps", o.young_search_reach_mps, Positive(100));
  d.Num("young_search_margin", o.young_search_margin, In(0, 0.9));
  d.Flag("recovery_search", o.recovery_search);
  d.Int("recovery_window_updates", o.recovery_window_updates, In(1, 1000));
  d.Flag("lidar_with_centroid", o.lidar_with_centroid);
  d.Int("lidar_window_frames", o.lidar_window_frames, In(0, 10));
}

void DeclareEgo(PipelineOptions& o, Declare d) {
  using Model = ego::EgoOptions::Model;
  d.Choice<Model>("ego.model", o.ego.model, {{"per_point", Model::kPerPoint}, {"frame_constant_velocity", Model::kFrameConstantVelocity}});
  d.Num("ego.smoothing_window_s", o.ego.smoothing_window_s, In(0, 10));
  using Source = ego::EgoOptions::Source;
  d.Choice<Source>("ego.source", o.ego.source, {{"ins", Source::kIns}, {"odometry", Source::kOdometry}});
}

void DeclareOdometry(PipelineOptions& o, Declare d) {
  odometry::OdometryOptions& m = o.odometry;
  d.Num("odometry.min_range_m", m.min_range_m, In(0, 100));
  d.Num("odometry.max_range_m", m.max_range_m, Positive(1000));
  d.Num("odometry.map_voxel_m", m.map_voxel_m, In(0.05, 10));
  d.Int("odometry.max_points_per_voxel", m.max_points_per_voxel, In(1, 1000));
  d.Num("odometry.frame_voxel_m", m.frame_voxel_m, In(0.01, 10));
  d.Num("odometry.registration_voxel_m", m.registration_voxel_m, In(0.01, 10));
  d.Num("odometry.planarity", m.planarity, Positive(1));
  d.Int("odometry.min_plane_points", m.min_plane_points, In(3, 1000));
  d.Int("odometry.max_iterations", m.max_iterations, In(1, 1000));
  d.Num("odometry.convergence", m.convergence, Positive(1));
  d.Int("odometry.deskew_passes", m.deskew_passes, In(1, 10));
  d.Num("odometry.initial_threshold_m", m.initial_threshold_m, Positive(100));
  d.Num("odometry.bootstrap_threshold_m", m.bootstrap_threshold_m, Positive(100));
  d.Num("odometry.min_threshold_m", m.min_threshold_m, Positive(100));
  d.Num("odometry.min_motion_m", m.min_motion_m, In(0, 100));
  d.Num("odometry.kernel_fraction", m.kernel_fraction, Positive(10));
  d.Num("odometry.exclusion_margin_m", m.exclusion_margin_m, In(0, 10));
  d.Num("odometry.exclusion_min_speed_mps", m.exclusion_min_speed_mps, In(0, 100));
  d.Int("odometry.contradiction_min_points", m.contradiction_min_points, In(1, 1000));
  d.Flag("odometry.use_imu", m.use_imu);
  d.Num("odometry.imu_rotation_sigma_deg", m.imu_rotation_sigma_deg, Positive(90));
  d.Num("odometry.point_sigma_m", m.point_sigma_m, Positive(10));
  d.Num("odometry.accel_sigma_mps2", m.accel_sigma_mps2, In(0, 100));
  d.Num("odometry.lateral_sigma_mps", m.lateral_sigma_mps, In(0, 100));
  d.Num("odometry.rear_axle_x_m", m.rear_axle_x_m, In(-20, 20));
  d.Num("odometry.rear_axle_sigma_m", m.rear_axle_sigma_m, In(0, 20));
  d.Int("odometry.bootstrap_iterations", m.bootstrap_iterations, In(1, 100));
  d.Int("odometry.samples_per_frame", m.samples_per_frame, In(2, 1000));
}

void DeclareOracle(PipelineOptions& o, Declare d) {
  d.Num("oracle.center_sigma_m", o.oracle.center_sigma_m, In(0, 10));
  d.Num("oracle.size_sigma_m", o.oracle.size_sigma_m, In(0, 5));
  d.Num("oracle.heading_sigma_deg", o.oracle.heading_sigma_deg, In(0, 180));
  d.Num("oracle.miss_rate", o.oracle.miss_rate, In(0, 1));
  d.Num("oracle.false_alarms_per_frame", o.oracle.false_alarms_per_frame, In(0, 100));
  d.Int("oracle.min_points", o.oracle.min_points, In(0, 1e6));
  d.Int("oracle.seed", o.oracle.seed, In(0, kMaxExactInteger));
}

void DeclareCluster(PipelineOptions& o, Declare d) {
  d.Choice<detect::BoxFit>("cluster.box_fit", o.cluster.box_fit, {{"min_area", detect::BoxFit::kMinArea}, {"l_shape", detect::BoxFit::kLShape}});
  d.Num("cluster.max_range_m", o.cluster.max_range_m, Positive(1000));
  d.Num("cluster.ground_threshold_m", o.cluster.ground_threshold_m, In(0, 5));
  d.Num("cluster.max_height_m", o.cluster.max_height_m, Positive(100));
  d.Num("cluster.cluster_tolerance_m", o.cluster.cluster_tolerance_m, Positive(10));
  d.Num("cluster.cluster_tolerance_per_m", o.cluster.cluster_tolerance_per_m, In(0, 0.2));
  d.Num("cluster.voxel_m", o.cluster.voxel_m, In(0, 1));
  d.Int("cluster.min_points", o.cluster.min_points, In(1, 1e6));
  d.Num("cluster.center_sigma_m", o.cluster.center_sigma_m, Positive(10));
  d.Num("cluster.center_sigma_along_m", o.cluster.center_sigma_along_m, Positive(20));
  d.Int("cluster.max_points", o.cluster.max_points, In(1, 1e7));
  d.Num("cluster.max_length_m", o.cluster.max_length_m, Positive(100));
  d.Num("cluster.max_width_m", o.cluster.max_width_m, Positive(100));
  d.Num("cluster.merge_gap_m", o.cluster.merge_gap_m, In(0, 20));
  d.Num("cluster.merge_bearing_overlap", o.cluster.merge_bearing_overlap, In(0, 1));
  d.Num("cluster.merge_max_length_m", o.cluster.merge_max_length_m, Positive(100));
  d.Num("cluster.merge_max_width_m", o.cluster.merge_max_width_m, Positive(100));
  d.Num("cluster.merge_apart_speed_mps", o.cluster.merge_apart_speed_mps, In(0, 100));
  d.Num("cluster.min_height_m", o.cluster.min_height_m, In(0, 20));
  d.Num("cluster.max_box_height_m", o.cluster.max_box_height_m, Positive(100));
  d.Flag("cluster.deskew_with_tracks", o.cluster.deskew_with_tracks);
  d.Num("cluster.motion_heading_max_length_m", o.cluster.motion_heading_max_length_m, In(0, 20));
  d.Num("cluster.motion_heading_max_width_m", o.cluster.motion_heading_max_width_m, In(0, 20));
  d.Num("cluster.motion_heading_min_speed_mps", o.cluster.motion_heading_min_speed_mps, In(0, 100));
  d.Num("cluster.occlusion.cell_deg", o.cluster.occlusion.cell_deg, In(0.01, 10));
  d.Num("cluster.occlusion.range_gap_m", o.cluster.occlusion.range_gap_m, In(0, 100));
  d.Num("cluster.occlusion.min_fraction", o.cluster.occlusion.min_fraction, In(0.01, 1));   // 0 would hide every face
  d.Flag("cluster.occlusion.faces", o.cluster.occlusion.faces);
  d.Num("cluster.occlusion.face_band_m", o.cluster.occlusion.face_band_m, In(0.01, 5));
  d.Num("cluster.occlusion.face_min_low_share", o.cluster.occlusion.face_min_low_share, In(0, 1));
  d.Flag("cluster.occlusion.widen_hidden", o.cluster.occlusion.widen_hidden);
  d.Choice<detect::GroundKind>("cluster.ground.kind", o.cluster.ground.kind, {{"plane", detect::GroundKind::kPlane}, {"grid", detect::GroundKind::kGrid}});
  d.Num("cluster.ground.cell_m", o.cluster.ground.cell_m, In(0.2, 20));   // finer: the grid and its envelope grow as 1/cell²
  d.Num("cluster.ground.max_grade", o.cluster.ground.max_grade, In(0, 10));
  d.Num("cluster.ground.reach_m", o.cluster.ground.reach_m, In(0, 10));
  d.Int("cluster.ground.rank", o.cluster.ground.rank, In(0, 100));
  d.Num("cluster.ground.extent_m", o.cluster.ground.extent_m, In(1, 1000));
}

void DeclareOnnx(PipelineOptions& o, Declare d) {
  d.FreeText("onnx.model", o.onnx.model);
  d.Int("onnx.input_width", o.onnx.input_width, In(32, 8192));
  d.Int("onnx.input_height", o.onnx.input_height, In(32, 8192));
  d.Num("onnx.score_threshold", o.onnx.score_threshold, In(0, 1));
  d.Num("onnx.nms_iou", o.onnx.nms_iou, Positive(1));
  d.Text("onnx.layout", o.onnx.layout, {"auto", "yolov5", "yolov8"});
  d.FreeText("onnx.class_names", o.onnx.class_names);
}

void DeclareCameraAided(PipelineOptions& o, Declare d) {
  d.Num("camera_aided.min_iou", o.camera_aided.min_iou, In(0, 1));
  d.Num("camera_aided.frustum_margin_px", o.camera_aided.frustum_margin_px, In(0, 1000));
  d.Num("camera_aided.depth_gap_m", o.camera_aided.depth_gap_m, Positive(100));
  d.Num("camera_aided.dominant_fraction", o.camera_aided.dominant_fraction, In(0, 1));
  d.Int("camera_aided.min_points", o.camera_aided.min_points, In(1, 1e6));
  d.Num("camera_aided.min_seed_iou", o.camera_aided.min_seed_iou, In(0, 1));
  d.Num("camera_aided.min_score", o.camera_aided.min_score, In(0, 1));
}

void DeclareRefine(PipelineOptions& o, Declare d) {
  d.Flag("refine.enabled", o.refine.enabled);
  d.Flag("refine.along", o.refine.along);
  d.Int("refine.min_points", o.refine.min_points, In(1, 1e6));
  d.Int("refine.edge_rank", o.refine.edge_rank, In(0, 1000));
  d.Int("refine.offset_frames", o.refine.offset_frames, In(1, 1e6));
  d.Num("refine.extent_tolerance_m", o.refine.extent_tolerance_m, In(0, 10));
  d.Num("refine.centre_sigma_m", o.refine.centre_sigma_m, Positive(10));
}

void DeclareBestView(PipelineOptions& o, Declare d) {
  d.Flag("best_view.enabled", o.best_view.enabled);
  d.Int("best_view.views", o.best_view.views, In(1, 1000));
  d.Int("best_view.min_views", o.best_view.min_views, In(1, 1000));
  d.Num("best_view.min_speed_mps", o.best_view.min_speed_mps, In(0, 100));
  d.Num("best_view.vehicle_min_length_m", o.best_view.vehicle_min_length_m, In(0, 30));
  d.Num("best_view.vehicle_min_width_m", o.best_view.vehicle_min_width_m, In(0, 10));
  d.Num("best_view.vehicle_min_height_m", o.best_view.vehicle_min_height_m, In(0, 10));
  d.Flag("best_view.trust_placed_centre", o.best_view.trust_placed_centre);
}

void DeclareExtract(PipelineOptions& o, Declare d) {
  d.Num("extract.margin_m", o.extract.margin_m, In(0, 10));
  d.Num("extract.margin_no_velocity_m", o.extract.margin_no_velocity_m, In(0, 20));
  d.Num("extract.ground_clearance_m", o.extract.ground_clearance_m, In(0, 2));
  d.Num("extract.ground_clearance_per_m", o.extract.ground_clearance_per_m, In(0, 0.1));
  d.Num("extract.ground_ring_m", o.extract.ground_ring_m, In(0, 20));
  d.Num("extract.ground_search_m", o.extract.ground_search_m, In(0, 10));
  d.Int("extract.ground_min_points", o.extract.ground_min_points, In(1, 1e6));
  d.Flag("extract.claim_low_points", o.extract.claim_low_points);
  d.Int("extract.low_min_points", o.extract.low_min_points, In(1, 1e6));
  d.Num("extract.low_below_ground_m", o.extract.low_below_ground_m, In(0, 5));
  d.Num("extract.low_span_margin_m", o.extract.low_span_margin_m, In(0, 5));
}

void DeclareLidar(PipelineOptions& o, Declare d) {
  using velocity::Cost;
  using velocity::Loss;
  auto& l = o.lidar;
  d.Choice<Cost>("lidar.cost", l.cost, {{"variance", Cost::kVariance}, {"planar", Cost::kPlanar}});
  d.Num("lidar.voxel_size_m", l.voxel_size_m, In(0.01, 10));
  d.Num("lidar.coarse_voxel_size_m", l.coarse_voxel_size_m, In(0.01, 50));
  d.Num("lidar.global_weight", l.global_weight, In(0, 1000));
  d.Int("lidar.passes", l.passes, In(1, 50));
  d.Choice<Loss>("lidar.loss", l.loss, {{"none", Loss::kNone}, {"huber", Loss::kHuber}, {"cauchy", Loss::kCauchy}});
  d.Num("lidar.loss_scale_m", l.loss_scale_m, Positive(10));
  d.Num("lidar.planar_loss_scale_m", l.planar_loss_scale_m, Positive(10));
  d.Num("lidar.min_plane_extent_m", l.min_plane_extent_m, In(0, 10));
  d.Flag("lidar.decorrelate_time", l.decorrelate_time);
  d.Num("lidar.plane_thickness_sigmas", l.plane_thickness_sigmas, In(0, 100));
  d.Num("lidar.prior_sigma_mps", l.prior_sigma_mps, Positive(1000));
  d.Num("lidar.vertical_prior_sigma_mps", l.vertical_prior_sigma_mps, In(0, 1000));
  d.Num("lidar.range_noise_m", l.range_noise_m, Positive(1));
  d.Num("lidar.planarity_ratio", l.planarity_ratio, Positive(1));
  d.Int("lidar.min_points", l.min_points, In(3, 1e7));
  d.Int("lidar.min_voxel_points", l.min_voxel_points, In(2, 1e6));
  d.Int("lidar.min_plane_points", l.min_plane_points, In(3, 1e6));
  d.Int("lidar.min_plane_passes", l.min_plane_passes, In(1, 1000));
  d.Num("lidar.pass_gap_s", l.pass_gap_s, Positive(1));
  d.Num("lidar.min_time_span_s", l.min_time_span_s, In(0, 10));
  d.Num("lidar.covariance_inflation", l.covariance_inflation, Positive(1e6));
  d.Num("lidar.variance_covariance_inflation", l.variance_covariance_inflation, Positive(1e6));
  d.Num("lidar.covariance_floor_mps", l.covariance_floor_mps, In(0, 100));
  d.Num("lidar.normal_sigma_rad", l.normal_sigma_rad, In(0, 1.5));
  d.Num("lidar.covariance_speed_fraction", l.covariance_speed_fraction, In(0, 10));
  d.Num("lidar.search_max_speed_mps", l.search_max_speed_mps, Positive(100));
  d.Num("lidar.max_speed_mps", l.max_speed_mps, In(0, 1000));
  d.Num("lidar.search_voxel_m", l.search_voxel_m, In(0.01, 10));
  d.Flag("lidar.yaw_rate", l.yaw_rate);
  d.Num("lidar.yaw_rate_prior_sigma_radps", l.yaw_rate_prior_sigma_radps, Positive(100));
  d.Num("lidar.yaw_rate_max_sigma_radps", l.yaw_rate_max_sigma_radps, Positive(100));
  d.Num("lidar.yaw_rate_significance_chi2", l.yaw_rate_significance_chi2, In(0, 1e6));
}

void DeclareHeld(PipelineOptions& o, Declare d) {
  d.Num("held.max_speed_mps", o.held.max_speed_mps, Positive(100));
  d.Num("held.voxel_m", o.held.voxel_m, In(0.01, 10));
  d.Num("held.velocity_sigma_mps", o.held.velocity_sigma_mps, Positive(100));
}

// The Shi–Tomasi and KLT options the two camera stages share (a PnP needs 4 points, an object's
// mean one: `min_corners`).
void DeclareCorners(Declare& d, const std::string& stage, int& max_corners, double& quality, double& min_distance_px,
                    int min_corners) {
  d.Int(stage + ".max_corners", max_corners, In(min_corners, 10000));
  d.Num(stage + ".corner_quality", quality, Positive(1));
  d.Num(stage + ".corner_min_distance_px", min_distance_px, In(0, 1000));
}

void DeclareTracking(Declare& d, const std::string& stage, int& window_px, int& levels, double& forward_backward_px,
                     double& ransac_px) {
  d.Int(stage + ".lk_window_px", window_px, In(3, 101));
  d.Int(stage + ".lk_levels", levels, In(0, 8));
  d.Num(stage + ".forward_backward_px", forward_backward_px, Positive(100));
  d.Num(stage + ".ransac_px", ransac_px, Positive(100));
}

void DeclareCamera(PipelineOptions& o, Declare d) {
  auto& c = o.camera;
  DeclareCorners(d, "camera", c.max_corners, c.corner_quality, c.corner_min_distance_px, 1);
  DeclareTracking(d, "camera", c.lk_window_px, c.lk_levels, c.forward_backward_px, c.ransac_px);
  d.Int("camera.lk_max_levels", c.lk_max_levels, In(0, 8));
  d.Num("camera.seed_reach_sigmas", c.seed_reach_sigmas, In(0, 100));
  d.Int("camera.min_features", c.min_features, In(3, 10000));
  d.Num("camera.mask_radius_px", c.mask_radius_px, In(0, 100));
  d.Num("camera.sparse_mask_radius_px", c.sparse_mask_radius_px, In(0, 100));
  d.Num("camera.occluder_margin_m", c.occluder_margin_m, In(0, 100));
  d.Num("camera.depth_sigma_rel", c.depth_sigma_rel, Positive(1));
  d.Num("camera.flow_sigma_px", c.flow_sigma_px, Positive(100));
  d.Num("camera.pose_rotation_sigma_deg", c.pose_rotation_sigma_deg, Positive(10));
  d.Num("camera.pose_translation_sigma_m", c.pose_translation_sigma_m, Positive(10));
  d.Num("camera.roi_margin_px", c.roi_margin_px, In(0, 1000));
}

void DeclareCameraEgo(PipelineOptions& o, Declare d) {
  auto& c = o.camera_ego;
  d.Flag("camera_ego.enabled", c.enabled);
  DeclareCorners(d, "camera_ego", c.max_corners, c.corner_quality, c.corner_min_distance_px, 4);
  d.Num("camera_ego.depth_radius_px", c.depth_radius_px, Positive(100));
  d.Num("camera_ego.depth_consistency", c.depth_consistency, Positive(1));
  d.Num("camera_ego.min_depth_m", c.min_depth_m, Positive(1000));
  d.Num("camera_ego.max_depth_m", c.max_depth_m, Positive(10000));
  DeclareTracking(d, "camera_ego", c.lk_window_px, c.lk_levels, c.forward_backward_px, c.ransac_px);
  d.Int("camera_ego.min_inliers", c.min_inliers, In(4, 10000));
  d.Num("camera_ego.max_correction_deg", c.max_correction_deg, Positive(180));
  d.Num("camera_ego.max_correction_m", c.max_correction_m, Positive(100));
  d.Num("camera_ego.relative_rotation_sigma_deg", c.relative_rotation_sigma_deg, Positive(10));
  d.Num("camera_ego.relative_translation_sigma_m", c.relative_translation_sigma_m, Positive(10));
}

void DeclareCameraFusion(PipelineOptions& o, Declare d) {
  d.Num("camera.gate_chi2", o.camera.gate_chi2, Positive(1e6));
  d.Flag("camera.update_at_image_time", o.camera.update_at_image_time);
  d.Flag("camera.without_lidar", o.camera.without_lidar);
  d.Int("camera.without_lidar_min_updates", o.camera.without_lidar_min_updates, In(0, 1000));
  d.Flag("camera.still_cue", o.camera.still_cue);
  d.Num("camera.still_chi2", o.camera.still_chi2, Positive(1e6));
  d.Num("camera.still_reject_chi2", o.camera.still_reject_chi2, Positive(1e6));
  d.Flag("camera.seed_with_prediction", o.camera.seed_with_prediction);
}

void DeclareTracker(PipelineOptions& o, Declare d) {
  auto& t = o.tracker;
  d.Num("tracker.iou_threshold", t.iou_threshold, In(0, 1));
  d.Num("tracker.gate_distance_m", t.gate_distance_m, In(0, 100));
  d.Int("tracker.min_hits", t.min_hits, In(1, 1000));
  d.Int("tracker.max_age", t.max_age, In(0, 1000));
  d.Flag("tracker.merge_split_detections", t.merge_split_detections);
  d.Num("tracker.merge_slack_m", t.merge_slack_m, In(0, 20));
}

void DeclareKalman(PipelineOptions& o, Declare d) {
  auto& k = o.tracker.kalman;
  d.Num("tracker.kalman.accel_sigma_mps2", k.accel_sigma_mps2, Positive(100));
  d.Num("tracker.kalman.yaw_rate_sigma_radps", k.yaw_rate_sigma_radps, In(0, 100));
  d.Num("tracker.kalman.size_sigma_mps", k.size_sigma_mps, In(0, 10));
  d.Num("tracker.kalman.box_center_sigma_m", k.box_center_sigma_m, Positive(100));
  d.Num("tracker.kalman.box_yaw_sigma_deg", k.box_yaw_sigma_deg, Positive(180));
  d.Num("tracker.kalman.box_reorient_deg", k.box_reorient_deg, In(0, 180));
  d.Num("tracker.kalman.box_size_sigma_m", k.box_size_sigma_m, Positive(100));
  d.Num("tracker.kalman.score_sigma", k.score_sigma, Positive(10));
  d.Num("tracker.kalman.init_velocity_sigma_mps", k.init_velocity_sigma_mps, Positive(1000));
  d.Num("tracker.kalman.velocity_gate_chi2", k.velocity_gate_chi2, In(0, 1e6));
  d.Flag("tracker.kalman.anchor_grown_boxes", k.anchor_grown_boxes);
  d.Flag("tracker.kalman.turn_model", k.turn_model);
  d.Num("tracker.kalman.turn_rate_sigma_radps2", k.turn_rate_sigma_radps2, In(0, 100));
  d.Num("tracker.kalman.init_turn_rate_sigma_radps", k.init_turn_rate_sigma_radps, Positive(100));
  d.Num("tracker.kalman.turn_significance_chi2", k.turn_significance_chi2, In(0, 1e6));
}

void DeclareUndistort(PipelineOptions& o, Declare d) {
  using Ref = undistort::UndistortOptions::Reference;
  d.Choice<Ref>("undistort.reference", o.undistort.reference,
                {{"frame_start", Ref::kFrameStart}, {"frame_end", Ref::kFrameEnd}, {"camera", Ref::kCamera}});
  d.Num("undistort.camera_time_offset_s", o.undistort.camera_time_offset_s, In(-1, 1));
  d.Num("undistort.moving_speed_mps", o.undistort.moving_speed_mps, In(0, 100));
  d.Num("undistort.moving_significance_chi2", o.undistort.moving_significance_chi2, In(0, 1e6));
  d.Num("undistort.moving_speed_margin_sigma", o.undistort.moving_speed_margin_sigma, In(0, 100));
  d.Int("undistort.moving_frames", o.undistort.moving_frames, In(1, 1000));
  d.Flag("undistort.absorb_fragments", o.undistort.absorb_fragments);
  d.Int("undistort.absorb_coasting_frames", o.undistort.absorb_coasting_frames, In(0, 1000));
}

void DeclareStaticMap(PipelineOptions& o, Declare d) {
  auto& m = o.undistort.static_map;
  d.Flag("undistort.static_map.enabled", m.enabled);
  d.Num("undistort.static_map.voxel_m", m.voxel_m, In(0.01, 10));
  d.Num("undistort.static_map.min_span_s", m.min_span_s, In(0, 1000));
  d.Num("undistort.static_map.forget_s", m.forget_s, In(0, 1000));
  d.Num("undistort.static_map.min_height_m", m.min_height_m, In(-10, 10));
  d.Int("undistort.static_map.min_points", m.min_points, In(1, 1000000));
  d.Num("undistort.static_map.share_margin", m.share_margin, In(0, 1));
  d.Num("undistort.static_map.max_share", m.max_share, Positive(1));
  d.Num("undistort.static_map.keep_range_m", m.keep_range_m, Positive(10000));
}

std::string Number(double x) {
  if (std::isinf(x)) return x > 0 ? "∞" : "−∞";
  return fmt::format("{}", x);
}

}  // namespace

void OptionRef::SetChecked(double x) const {
  const bool below = min_open ? !(x > min) : !(x >= min);
  if (!std::isfinite(x) || below || !(x <= max))
    throw std::invalid_argument(fmt::format("option '{}' must be in {} (is {})", name, RangeText(), x));
  if (kind == Kind::kInteger && x != std::floor(x))
    throw std::invalid_argument(fmt::format("option '{}' must be an integer (is {})", name, x));
  set_number(x);
}

std::string OptionRef::RangeText() const {
  if (kind == Kind::kText) return "any text";
  if (kind == Kind::kChoice) return fmt::format("{}", fmt::join(choices, " | "));
  return fmt::format("{}{}, {}]", min_open ? "(" : "[", Number(min), Number(max));
}

std::vector<OptionRef> ListOptions(PipelineOptions& o) {
  std::vector<OptionRef> out;
  DeclarePipeline(o, {out, "pipeline/options.hpp"});
  DeclareEgo(o, {out, "ego/ego_motion.hpp"});
  DeclareOdometry(o, {out, "odometry/odometry_options.hpp"});
  DeclareOracle(o, {out, "detect/oracle.hpp"});
  DeclareCluster(o, {out, "detect/cluster.hpp"});
  DeclareOnnx(o, {out, "detect/onnx_detector.hpp"});
  DeclareCameraAided(o, {out, "detect/camera_aided.hpp"});
  DeclareRefine(o, {out, "detect/box_refine.hpp"});
  DeclareBestView(o, {out, "detect/best_view.hpp"});
  DeclareExtract(o, {out, "detect/extract.hpp"});
  DeclareLidar(o, {out, "velocity/lidar_velocity.hpp"});
  DeclareHeld(o, {out, "velocity/held.hpp"});
  DeclareCamera(o, {out, "fusion/camera_velocity.hpp"});
  DeclareCameraEgo(o, {out, "fusion/camera_ego.hpp"});
  DeclareCameraFusion(o, {out, "fusion/camera_velocity.hpp"});
  DeclareTracker(o, {out, "track/tracker.hpp"});
  DeclareKalman(o, {out, "track/kalman.hpp"});
  DeclareUndistort(o, {out, "undistort/undistort.hpp"});
  DeclareStaticMap(o, {out, "undistort/static_map.hpp"});
  return out;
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

void ValidateOptions(const PipelineOptions& const_o) {
  PipelineOptions o = const_o;
  for (const OptionRef& r : ListOptions(o)) {
    if (r.kind == OptionRef::Kind::kNumber || r.kind == OptionRef::Kind::kInteger) r.SetChecked(r.get_number());
    else if (r.kind == OptionRef::Kind::kChoice) r.set_text(r.get_text());
  }
  auto below = [](const char* a, double va, const char* b, double vb) {
    if (!(va < vb)) throw std::invalid_argument(fmt::format("option '{}' ({}) must be below '{}' ({})", a, va, b, vb));
  };
  below("camera_ego.min_depth_m", o.camera_ego.min_depth_m, "camera_ego.max_depth_m", o.camera_ego.max_depth_m);
  below("odometry.min_range_m", o.odometry.min_range_m, "odometry.max_range_m", o.odometry.max_range_m);
}

std::string OptionsMarkdown() {
  PipelineOptions o;
  std::string md =
      "# Options\n\n"
      "Generated by `lidvel options` from the declarations in `src/pipeline/options.cpp` (a test keeps this\n"
      "file equal to that output). Give them in a YAML file of nested keys (`lidar: {voxel_size_m: 0.4}`)\n"
      "with `--config`; an unknown key, a value of the wrong kind or out of its range is an error naming the\n"
      "key. What each option does is said beside its field in the header named in the last column.\n\n"
      "| option | kind | default | allowed | documented in |\n|---|---|---|---|---|\n";
  for (const OptionRef& r : ListOptions(o)) {
    const char* kind = r.kind == OptionRef::Kind::kNumber    ? "number"
                       : r.kind == OptionRef::Kind::kInteger ? "integer"
                       : r.kind == OptionRef::Kind::kText    ? "text"
                                                             : "choice";
    const std::string value = r.kind == OptionRef::Kind::kNumber || r.kind == OptionRef::Kind::kInteger
                                  ? Number(r.get_number())
                                  : "`" + r.get_text() + "`";
    std::string range = r.RangeText();
    for (size_t at = range.find('|'); at != std::string::npos; at = range.find('|', at + 2)) range.replace(at, 1, "\\|");
    md += fmt::format("| `{}` | {} | {} | {} | `src/{}` |\n", r.name, kind, value, range, r.header);
  }
  return md;
}

}  // namespace lidvel::pipeline
