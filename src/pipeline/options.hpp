#pragma once
// Every option of every stage, with its default, in one place (STYLE). The same visitor loads
// them from a YAML config (unknown keys are errors) and prints them into run.json.
#include <functional>
#include <string>
#include <vector>

#include "detect/best_view.hpp"
#include "detect/box_refine.hpp"
#include "detect/camera_aided.hpp"
#include "detect/cluster.hpp"
#include "detect/extract.hpp"
#include "detect/onnx_detector.hpp"
#include "detect/oracle.hpp"
#include "ego/ego_motion.hpp"
#include "fusion/camera_ego.hpp"
#include "fusion/camera_velocity.hpp"
#include "odometry/odometry_options.hpp"
#include "track/tracker.hpp"
#include "undistort/undistort.hpp"
#include "velocity/held.hpp"
#include "velocity/lidar_velocity.hpp"

namespace lidvel::pipeline {

struct PipelineOptions {
  std::string method = "lidar";      // none | centroid | held | lidar | fusion
  std::string detector = "oracle";   // oracle | cluster | file | onnx (2D only, 3D boxes from the frustum)
  std::string detector_2d = "none";  // none | file | onnx: 2D boxes joined to the 3D ones (camera ROI)
  bool second_sighting_search = true;   // a track's second lidar velocity may come from the crispest-velocity search
  // While a track has fewer than this many updates (0: never), the search also runs and is taken
  // when crisper than the prediction and the estimate from it by young_search_margin, and better
  // constrained (velocity/searches.hpp).
  int young_search_updates = 6;
  double young_search_reach_mps = 8.0;   // ... within this of the prediction (cal_following's was 5 m/s off)
  double young_search_margin = 0.05;
  bool recovery_search = true;          // ... and a later one, when two searches agree against the prediction
  int recovery_window_updates = 5;      // ... the two searches at most this many track updates apart
  double centroid_velocity_sigma_mps = 1.5;  // measurement noise of the centroid-difference velocity
  bool lidar_with_centroid = false;          // lidar: fuse the inter-frame centroid displacement too
  // lidar/fusion: the object points of this many frames (the current and the previous ones) enter
  // the lidar velocity together (velocity/scan_window.hpp). 0: decided from the first frame — 3 for
  // a rotating lidar, which sees a car once per turn, 2 for an oscillating one (the paper's is 1 on a Livox:
  // a second frame measures the faces' motion along their normals over twice the time, and
  // doubles the returns of a car seen over another's roof; docs/experiments.md).
  int lidar_window_frames = 0;
  ego::EgoOptions ego;
  odometry::OdometryOptions odometry;   // with ego.source odometry
  detect::OracleOptions oracle;
  detect::ClusterOptions cluster;
  detect::ExtractOptions extract;
  detect::BoxRefineOptions refine;
  detect::BestViewOptions best_view;   // fitted boxes (cluster, frustum) grown to the track's size by their visible faces
  detect::OnnxOptions onnx;
  detect::CameraAidedOptions camera_aided;
  velocity::LidarVelocityOptions lidar;
  fusion::CameraVelocityOptions camera;
  fusion::CameraEgoOptions camera_ego;
  velocity::HeldOptions held;
  track::TrackerOptions tracker;
  undistort::UndistortOptions undistort;
};

// One option: its dotted name, typed accessors and, for numbers, the range it must lie in (the
// only place a range is stated: loading, validation and docs/options.md all read it from here).
// Enumerations are strings with a fixed choice.
struct OptionRef {
  std::string name;
  enum class Kind { kNumber, kInteger, kText, kChoice } kind;
  std::function<double()> get_number;
  std::function<void(double)> set_number;
  std::function<std::string()> get_text;
  std::function<void(const std::string&)> set_text;  // throws std::invalid_argument on a bad choice
  std::vector<std::string> choices;
  double min = 0, max = 0;      // numbers: the allowed range ...
  bool min_open = false;        // ... open at the bottom (> min rather than >= min)
  std::string header;           // the source header whose Options struct documents the option

  // std::invalid_argument naming the option when x is not finite, not an integer where one is
  // expected, or out of range; else the value is set.
  void SetChecked(double x) const;
  std::string RangeText() const;  // "(0, 10]", "0 … 1000", the choices
};

std::vector<OptionRef> ListOptions(PipelineOptions& o);
std::string OptionsJson(const PipelineOptions& o);  // nested JSON object text
// Every option within its declared range (and the few cross-option rules); std::invalid_argument
// naming the option otherwise.
void ValidateOptions(const PipelineOptions& o);
// The options reference (docs/options.md): every option's name, kind, default and range.
std::string OptionsMarkdown();

}  // namespace lidvel::pipeline
