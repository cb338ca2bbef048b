#pragma once
// One frame through SPEC §3: ego undistortion → detection and association → velocity → Kalman
// tracking → object undistortion and box re-fit. The class exposes one verb, Process().
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include "detect/detector.hpp"
#include "detect/file_detector.hpp"
#include "geometry/pose_stream.hpp"
#include "pipeline/options.hpp"
#include "track/tracker.hpp"

namespace lidvel::pipeline {

struct TrackReport {
  int track_id = 0;
  std::string cls;
  Box3 box;                       // KF state moved to the reference time
  Box3 refit;                     // re-fitted on the corrected points
  Vec3 velocity = Vec3::Zero();
  Mat3 velocity_covariance = Mat3::Zero();
  int points = 0;
  bool corrected = false;         // moving: its points were undistorted
  bool velocity_measured = false; // the velocity stage gave a measurement this frame
};

struct FrameResult {
  int frame = 0;
  double t0 = 0, t1 = 0, t_ref = 0;
  PointCloud corrected_world;     // every point, world frame; moving objects' at t_ref
  std::vector<int32_t> point_track;   // track id per point, −1 static
  std::vector<TrackReport> tracks;
  std::map<std::string, double> stage_ms;
  std::map<std::string, int> counters;   // camera use and fallbacks, by reason
};

struct FrameInput {
  int frame = 0;
  double t0 = 0, t1 = 0;
  const PointCloud* cloud_lidar = nullptr;
  const cv::Mat* image = nullptr;
};

struct SensorRig {
  Iso3 T_B_L = Iso3::Identity();
  Iso3 T_B_C = Iso3::Identity();
  std::optional<CameraIntrinsics> camera;
};

class Pipeline {
 public:
  Pipeline(PipelineOptions options, SensorRig rig, const PoseStream* poses, std::unique_ptr<detect::Detector> detector);
  FrameResult Process(const FrameInput& in);   // throws RangeError when the poses miss the frame
  const PipelineOptions& options() const { return o_; }
  const track::Tracker& tracker() const { return tracker_; }   // read-only: the odometry leaves the moving tracks out

 private:
  // What the camera branch keeps of a track's last frame: the image and the object's returns.
  struct CameraMemory {
    cv::Mat gray;
    Iso3 T_W_C;
    double t = 0;
    // The object's returns as measured (world frame) and their times since that frame's t0:
    // they are carried to the image time with the best velocity known when they are used.
    std::vector<Vec3> points_world;
    std::vector<double> points_dt;
    std::optional<cv::Rect2d> roi;   // the 2D detection in that image, when there was one
  };

  // The previous frame's image and static returns, for the camera's own motion (camera_ego).
  struct FrameMemory {
    cv::Mat gray;
    Iso3 T_W_C;
    double t = 0;
    std::vector<Vec3> static_world;
  };

  PipelineOptions o_;
  SensorRig rig_;
  std::optional<FrameMemory> frame_memory_;
  Iso3 T_B_L_;
  std::map<int, CameraMemory> camera_memory_;
  // Per track, the running mean of the refined centre's offset from the detector's, along and
  // across the box: the refinement's frame-to-frame changes are precise, its level may be biased
  // (the returns need not reach the box's edges evenly), so the level stays the detector's.
  struct RefineMemory {
    double mean_offset_m[2] = {0, 0};
    int n[2] = {0, 0};
  };
  std::map<int, RefineMemory> refine_memory_;
  // Per track, the last guess-free lidar velocity (the crispest-velocity search) taken because the
  // estimate started from the prediction found nothing or disagreed with it.
  struct SearchMemory {
    int hits = 0;                     // the track's updates when it was made: consecutive frames differ by one
    Vec3 v = Vec3::Zero();
    Mat3 covariance = Mat3::Identity();
  };
  std::map<int, SearchMemory> search_memory_;
  const PoseStream* poses_;
  std::unique_ptr<detect::Detector> detector_;
  track::Tracker tracker_;
};

// What the detectors may need besides the frame: the truth (oracle), boxes read from disk (file).
// With 2D detections (detector_2d, or the onnx detector, or a detections_2d/ directory for the
// file detector) the 3D detector is wrapped in a CameraAidedDetector.
struct DetectorInputs {
  const std::vector<ObjectState>* truth = nullptr;
  const std::map<int, std::vector<detect::CornerBox>>* boxes = nullptr;      // detections/ (3D), if read
  const std::map<int, std::vector<detect::Box2D>>* boxes_2d = nullptr;      // detections_2d/, if read
  bool has_camera = false;
  const PoseStream* poses = nullptr;
  Iso3 T_B_L = Iso3::Identity();
};
std::unique_ptr<detect::Detector> MakeDetector(const PipelineOptions& o, const DetectorInputs& inputs);

}  // namespace lidvel::pipeline
