#pragma once
// One frame through SPEC §3: ego undistortion → detection and association → velocity → Kalman
// tracking → object undistortion and box re-fit. The class exposes one verb, Process(); each stage
// is one private call, its algorithm in its stage's folder.
#include <map>
#include <optional>
#include <memory>
#include <string>
#include <vector>

#include "detect/detector.hpp"
#include "detect/extract.hpp"
#include "detect/file_detector.hpp"
#include "fusion/camera_stage.hpp"
#include "geometry/pose_stream.hpp"
#include "pipeline/options.hpp"
#include "pipeline/track_memory.hpp"
#include "track/tracker.hpp"
#include "undistort/static_map.hpp"
#include "velocity/lidar_velocity.hpp"

namespace lidvel::pipeline {

struct TrackReport {
  int track_id = 0;
  std::string cls;
  Box3 box;                       // KF state moved to the reference time
  Box3 refit;                     // re-fitted on the corrected points
  Vec3 velocity = Vec3::Zero();
  Mat3 velocity_covariance = Mat3::Zero();
  double yaw_rate = 0, yaw_rate_variance = 0;   // rad/s (tracker.kalman.turn_model; else 0, 0)
  int points = 0;
  bool corrected = false;         // moving: its points were undistorted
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
  double image_t = -1;   // the image's own time (the clock of t0); < 0: taken at t0 (the simulator's camera)
};

struct SensorRig {
  Iso3 T_B_L = Iso3::Identity();
  Iso3 T_B_C = Iso3::Identity();
  std::optional<CameraIntrinsics> camera;
};

// The velocity method (SPEC §4), chosen once at construction.
enum class Method { kNone, kCentroid, kHeld, kLidar, kFusion };
Method ParseMethod(const std::string& name);   // std::invalid_argument naming the known ones

class Pipeline {
 public:
  Pipeline(PipelineOptions options, SensorRig rig, const PoseStream* poses, std::unique_ptr<detect::Detector> detector);
  ~Pipeline();
  FrameResult Process(const FrameInput& in);   // throws RangeError when the poses miss the frame
  const PipelineOptions& options() const { return options_; }
  const track::Tracker& tracker() const { return tracker_; }   // read-only: the odometry leaves the moving tracks out
  // The lidar window in frames: the option, or once the first frame is seen what it decided (0 before).
  int lidar_window_frames() const { return window_frames_; }

 private:
  struct FrameState;   // what one frame's stages hand each other (pipeline.cpp)

  // The stages of SPEC §3, in the order Process calls them.
  void UndistortEgo(FrameState& s, FrameResult& r) const;
  void Detect(FrameState& s);
  void AssociateAndExtract(FrameState& s);
  void PlaceByBestViews(FrameState& s);
  void MeasureCameraEgo(FrameState& s, FrameResult& r) const;
  void MeasureVelocities(FrameState& s, FrameResult& r);
  void MeasureAndFuseCamera(FrameState& s, FrameResult& r);
  void UpdateTracks(FrameState& s);
  void CorrectObjects(FrameState& s, FrameResult& r);
  void AbsorbFragments(const FrameState& s, const std::vector<bool>& corrected, FrameResult& r) const;
  std::vector<TrackReport> MovingTracks(const FrameState& s, const FrameResult& r) const;
  void RememberFrame(const FrameState& s);

  // Parts of the stages.
  std::vector<detect::ObjectQuery> MakeQueries(const FrameState& s) const;
  void MeasureLidar(FrameState& s, size_t d, FrameResult& r);
  void MeasureTurn(track::BoxMeasurement& m, const velocity::LidarVelocity& lv, bool about_centre, const std::vector<Vec3>& P,
                   const std::vector<double>& dt, const Vec3& centre_t0, int window_used, FrameResult& r) const;
  void MeasureBaseline(FrameState& s, size_t d) const;
  void RefineCentre(FrameState& s, size_t d, const std::vector<Vec3>& points_t0, const Vec3& v, FrameResult& r);
  // Queues the camera request of detection d (its pending entry last in s.camera_pending, the lever
  // arm from the box centre centre_t0 to the returns' centroid set); false: none, counted why.
  bool QueueCamera(FrameState& s, size_t d, std::vector<Vec3> points_t0, const Vec3& centroid_t0, const Vec3& centre_t0,
                   const Vec3& v_lidar, const fusion::Gaussian3& lidar, FrameResult& r);
  velocity::LidarVelocity SearchWhenDoubtful(const FrameState& s, size_t d, const std::vector<Vec3>& Pe, const std::vector<double>& dte,
                                             const Vec3& centre_t0, velocity::LidarVelocity lv, FrameResult& r);
  void QueueCameraWithoutLidar(FrameState& s, size_t d, const std::vector<Vec3>& P, const std::vector<double>& dt,
                               const Vec3& v_predicted, const Vec3& centre_t0, FrameResult& r);
  void RememberTrack(const FrameState& s, size_t d, int track_id);
  // Moving, by the evidence of this track's frames (undistort.moving_frames) and the share of its
  // returns in static voxels (−1: none); updates its memory.
  // With `scene`, its features' motion against the static scene (camera.still_cue).
  bool MovingEvidence(const track::Track& tr, double static_share, const fusion::Gaussian3* scene);
  std::vector<Vec3> HighPoints(const FrameState& s, size_t d) const;
  TrackReport StateAtReference(const FrameState& s, const track::Track& tr, double t_ref) const;
  TrackReport Report(const FrameState& s, size_t d, const track::Track& tr, bool moving, FrameResult& r) const;

  PipelineOptions options_;
  Method method_;
  bool lidar_velocity_;   // lidar or fusion: the intra-frame lidar estimate
  bool camera_;           // fusion: the camera branch too
  int window_frames_;     // lidar_window_frames, decided on the first frame when 0
  SensorRig rig_;
  const PoseStream* poses_;
  std::unique_ptr<detect::Detector> detector_;
  track::Tracker tracker_;
  std::map<int, TrackMemory> memory_;              // per track id, created and dropped with the track
  std::optional<fusion::FrameMemory> frame_memory_;  // the previous frame, for camera_ego
  undistort::StaticMap static_map_;                 // where the objects not moving have stood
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
  const std::vector<unsigned char>* onnx_model = nullptr;   // the bytes of onnx.model, read by io/ (onnx detector)
};
std::unique_ptr<detect::Detector> MakeDetector(const PipelineOptions& o, const DetectorInputs& inputs);

}  // namespace lidvel::pipeline
