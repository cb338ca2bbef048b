#include "pipeline/pipeline.hpp"

#include <chrono>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "ego/ego_motion.hpp"
#include "fusion/fusion.hpp"
#include "undistort/undistort.hpp"
#include "velocity/centroid.hpp"
#include "velocity/held.hpp"
#include "velocity/lidar_velocity.hpp"
#include "velocity/searches.hpp"

namespace lidvel::pipeline {

namespace {

class StageTimer {
 public:
  explicit StageTimer(std::map<std::string, double>& out) : out_(out), t_(std::chrono::steady_clock::now()) {}
  void Lap(const std::string& stage) {
    const auto now = std::chrono::steady_clock::now();
    out_[stage] += std::chrono::duration<double, std::milli>(now - t_).count();
    t_ = now;
  }

 private:
  std::map<std::string, double>& out_;
  std::chrono::steady_clock::time_point t_;
};

// A camera measurement to make once every lidar velocity is known, and what its fusion needs.
struct CameraPending {
  size_t detection;
  Vec3 radial;          // sensor → corrected centroid: the camera's tangential plane is across it
  size_t track;         // index in the tracker's tracks
  double t_camera;      // the camera velocity's time: midway between its two images
  // The features' motion is their surface's: v + ω ẑ×(x̄ − c). This lever arm (the returns'
  // centroid from the box centre) and ω (the lidar's) take it back to the centre's velocity.
  Vec3 lever = Vec3::Zero();
  double yaw_rate = 0;
  bool without_lidar = false;   // seeded and gated by the track's prediction (camera.without_lidar)
};

}  // namespace

// What one frame's stages hand each other, per detection d where it is a vector.
struct Pipeline::FrameState {
  explicit FrameState(const FrameInput& input) : in(input) {}
  const FrameInput& in;
  double t_meas = 0;                 // the measurements' time: mid-frame
  double t_image = 0;                // the image's own time (t0 without one of its own)
  PointCloud world;                  // the ego-undistorted frame, as every stage sees it
  detect::FrameContext ctx;
  Iso3 T_W_C = Iso3::Identity();     // camera pose at the image time
  cv::Mat gray;                      // the image, fusion only
  std::shared_ptr<const fusion::NearestReturns> nearest;   // the returns on it (camera.occluder_margin_m)
  std::optional<fusion::CameraEgoMotion> ego_motion;
  std::vector<Detection> dets;
  std::vector<int> assoc;            // the track index of each detection, or −1
  std::vector<detect::ObjectQuery> queries;
  std::vector<std::vector<int>> object_points, low_points;
  std::vector<std::vector<int>> corrected_points;   // object and low points, sorted
  std::vector<track::BoxMeasurement> meas;
  // Each object's centroid and the time it describes: the mean point time of a raw cloud, t0 of
  // a corrected one.
  std::vector<Vec3> centroids;
  std::vector<double> centroid_t;
  std::vector<fusion::CameraRequest> camera_requests;
  std::vector<CameraPending> camera_pending;
  std::vector<int> det_track_id;     // the track id of each detection after the update
  std::vector<std::optional<fusion::Gaussian3>> camera_cue;   // per detection: its features' motion against the scene
};

Method ParseMethod(const std::string& name) {
  if (name == "none") return Method::kNone;
  if (name == "centroid") return Method::kCentroid;
  if (name == "held") return Method::kHeld;
  if (name == "lidar") return Method::kLidar;
  if (name == "fusion") return Method::kFusion;
  throw std::invalid_argument("unknown method '" + name + "' (known: none, centroid, held, lidar, fusion)");
}

Pipeline::Pipeline(PipelineOptions options, SensorRig rig, const PoseStream* poses, std::unique_ptr<detect::Detector> detector)
    : options_(std::move(options)), method_(ParseMethod(options_.method)), lidar_velocity_(method_ == Method::kLidar || method_ == Method::kFusion),
      camera_(method_ == Method::kFusion), window_frames_(options_.lidar_window_frames), rig_(std::move(rig)), poses_(poses), detector_(std::move(detector)), tracker_(options_.tracker),
      static_map_(options_.undistort.static_map) {
  ValidateOptions(options_);
}

Pipeline::~Pipeline() = default;

FrameResult Pipeline::Process(const FrameInput& in) {
  FrameResult r;
  r.frame = in.frame;
  r.t0 = in.t0;
  r.t1 = in.t1;
  r.t_ref = undistort::ReferenceTime(options_.undistort, in.t0, in.t1);
  FrameState s(in);
  s.t_meas = 0.5 * (in.t0 + in.t1);
  // The camera pose, the tracks' returns and the image pairs all at the image's own time (a bag's
  // image stamp); the poses must cover it, else the frame start stands in (counted).
  s.t_image = in.image_t >= 0 ? in.image_t : in.t0;
  if (s.t_image != in.t0 && !poses_->Covers(s.t_image)) {
    ++r.counters["camera_image_time_outside_poses"];
    s.t_image = in.t0;
  }
  if (window_frames_ == 0) window_frames_ = velocity::LooksRotating(*in.cloud_lidar, in.t1 - in.t0) ? 3 : 2;
  StageTimer timer(r.stage_ms);
  UndistortEgo(s, r);          // 1. ego-motion undistortion
  timer.Lap("ego");
  Detect(s);                   // 2. detection ...
  timer.Lap("detect");
  AssociateAndExtract(s);      // ... association with the predicted tracks, object points
  timer.Lap("associate");
  MeasureCameraEgo(s, r);      // the camera's own motion since the previous image
  timer.Lap("camera_ego");
  MeasureVelocities(s, r);     // 3. a velocity measurement per detection
  MeasureAndFuseCamera(s, r);  // 4.–5. the camera's, gated and fused
  timer.Lap("velocity");
  UpdateTracks(s);             // 6. tracking
  timer.Lap("track");
  CorrectObjects(s, r);        // 7. object undistortion, box re-fit
  RememberFrame(s);
  timer.Lap("undistort");
  return r;
}

void Pipeline::UndistortEgo(FrameState& s, FrameResult& r) const {
  r.corrected_world = ego::ToWorld(*s.in.cloud_lidar, s.in.t0, s.in.t1, *poses_, rig_.T_B_L, options_.ego);
  s.world = r.corrected_world;
}

void Pipeline::Detect(FrameState& s) {
  detect::FrameContext& ctx = s.ctx;
  ctx.frame = s.in.frame;
  ctx.t0 = s.in.t0;
  ctx.t1 = s.in.t1;
  ctx.points_world = &s.world;
  const Iso3 T_W_B0 = poses_->At(s.in.t0);
  s.T_W_C = (s.t_image == s.in.t0 ? T_W_B0 : poses_->At(s.t_image)) * rig_.T_B_C;
  ctx.sensor_world = (T_W_B0 * rig_.T_B_L).translation();
  ctx.image = s.in.image;
  if (rig_.camera) {
    ctx.camera = &*rig_.camera;
    ctx.T_W_C = s.T_W_C;
  }
  ctx.t_image = s.t_image;
  // The tracks predicted to mid-frame: their motion moves the detector's boxes to the image's time.
  tracker_.Predict(s.t_meas);
  for (const track::Track& tr : tracker_.tracks()) {
    if (tr.hits < 2) continue;   // a single sighting has no velocity yet
    const Box3 b = tr.kf.box();
    ctx.predicted.push_back({b.bottom_center, tr.kf.velocity(), 0.5 * std::hypot(b.l, b.w) + 0.5});
  }
  s.dets = detector_->Detect(ctx);
}

void Pipeline::AssociateAndExtract(FrameState& s) {
  s.dets = tracker_.MergeSplitDetections(std::move(s.dets));
  s.assoc = tracker_.Associate(s.dets);
  if (options_.best_view.enabled) PlaceByBestViews(s);
  s.queries = MakeQueries(s);
  s.object_points = detect::ExtractObjectPoints(s.world, s.in.t0, s.ctx.sensor_world, s.queries, options_.extract, &s.low_points);
}

// A fitted box on a track reported moving (last frame): aligned to its direction of motion, its extents
// remembered, and grown to the size of the track's fullest views by its visible faces
// (detect/best_view.hpp). The heading of a footprint rectangle is ambiguous by 90° — a car met
// head-on is a box across it — and so is a track's heading taken from such boxes; the direction
// of motion is not.
void Pipeline::PlaceByBestViews(FrameState& s) {
  for (size_t d = 0; d < s.dets.size(); ++d) {
    if (s.assoc[d] < 0 || !s.dets[d].fitted_to_points) continue;
    const track::Track& tr = tracker_.tracks()[static_cast<size_t>(s.assoc[d])];
    const auto mem = memory_.find(tr.id);
    const Vec3 v = tr.kf.velocity();
    if (mem == memory_.end() || !mem->second.motion.claimed || v.head<2>().norm() < options_.best_view.min_speed_mps) continue;
    Box3& box = s.dets[d].box;
    box = detect::AlignedToHeading(box, std::atan2(v.y(), v.x()));
    detect::ViewSizes& views = mem->second.views;
    views.Add(box.l, box.w, options_.best_view.views);
    if (static_cast<int>(views.length.size()) < options_.best_view.min_views) continue;
    const detect::Extents e = detect::GrownExtents(views, box.h, options_.best_view);
    detect::PlaceDetection(s.dets[d], e, s.ctx.sensor_world, options_.best_view);
  }
}

std::vector<detect::ObjectQuery> Pipeline::MakeQueries(const FrameState& s) const {
  std::vector<detect::ObjectQuery> queries(s.dets.size());
  for (size_t d = 0; d < s.dets.size(); ++d) {
    detect::ObjectQuery& q = queries[d];
    q.box = s.dets[d].box;
    q.t_box = s.dets[d].t;
    if (s.assoc[d] < 0) continue;
    const track::Track& tr = tracker_.tracks()[static_cast<size_t>(s.assoc[d])];
    if (tr.hits >= 2) {
      q.velocity = tr.kf.velocity();
      if (tr.hits >= options_.tracker.min_hits) {
        Box3 b = tr.kf.box();   // predicted to t_meas
        b.bottom_center += (s.dets[d].t - s.t_meas) * tr.kf.velocity();
        q.track_box = b;
      }
    } else if (s.t_meas > tr.last_update_t) {
      // The second sighting: the box displacement is the first velocity guess (σ ≈ √2 σ_box / dt).
      Vec3 v = (s.dets[d].box.bottom_center - tr.kf.box().bottom_center) / (s.t_meas - tr.last_update_t);
      v.z() = 0;
      q.velocity = v;
      q.velocity_rough = true;
    }
  }
  return queries;
}

void Pipeline::MeasureCameraEgo(FrameState& s, FrameResult& r) const {
  if (!camera_ || !rig_.camera || !s.in.image || s.in.image->empty()) return;
  if (s.in.image->channels() == 3) cv::cvtColor(*s.in.image, s.gray, cv::COLOR_BGR2GRAY);
  else s.gray = *s.in.image;
  // Measured on the static scene; the INS poses when that fails or is switched off.
  const double period = s.in.t1 - s.in.t0;
  if (!options_.camera_ego.enabled || !frame_memory_ || !(s.t_image - frame_memory_->t < 1.5 * period)) return;
  s.ego_motion = fusion::EstimateCameraEgoMotion(frame_memory_->gray, s.gray, frame_memory_->static_world, frame_memory_->T_W_C,
                                                 s.T_W_C, *rig_.camera, options_.camera_ego);
  ++r.counters[s.ego_motion->valid ? "camera_ego_measured" : "camera_ego_ins_" + s.ego_motion->reason];
}

void Pipeline::MeasureVelocities(FrameState& s, FrameResult& r) {
  const size_t n = s.dets.size();
  s.meas.resize(n);
  s.centroids.assign(n, Vec3::Zero());
  s.centroid_t.assign(n, s.in.t0);
  for (size_t d = 0; d < n; ++d) {
    track::BoxMeasurement& m = s.meas[d];
    m.box = s.dets[d].box;
    m.score = s.dets[d].score;
    m.center_sigma_m = s.dets[d].center_sigma_m;
    m.center_sigma_along_m = s.dets[d].center_sigma_along_m;
    m.kept_face_length = s.dets[d].kept_face_length;
    m.kept_face_width = s.dets[d].kept_face_width;
    const auto& idx = s.object_points[d];
    for (int i : idx) s.centroids[d] += s.world.xyz[i];
    if (!idx.empty()) {
      s.centroids[d] /= static_cast<double>(idx.size());
      double mean_dt = 0;
      for (int i : idx) mean_dt += s.world.t[i];
      s.centroid_t[d] = s.in.t0 + mean_dt / static_cast<double>(idx.size());
    }
    // A newborn track has no velocity guess yet: its first measurement comes at its second sighting.
    if (lidar_velocity_) {
      if (s.queries[d].velocity) MeasureLidar(s, d, r);
    } else if (method_ != Method::kNone) {
      MeasureBaseline(s, d);
    }
  }
}

void Pipeline::MeasureLidar(FrameState& s, size_t d, FrameResult& r) {
  const auto& idx = s.object_points[d];
  const detect::ObjectQuery& q = s.queries[d];
  const track::Track& tr = tracker_.tracks()[static_cast<size_t>(s.assoc[d])];
  TrackMemory& mem = memory_.at(tr.id);
  std::vector<Vec3> P;
  std::vector<double> dt;
  P.reserve(idx.size());
  dt.reserve(idx.size());
  for (int i : idx) {
    P.push_back(s.world.xyz[i]);
    dt.push_back(s.world.t[i]);
  }
  // With a window, the previous frames' points join this frame's in the estimate (their times
  // relative to this t0); only this frame's points are corrected below.
  std::vector<Vec3> P_est;
  std::vector<double> dt_est;
  int window_used = 0;
  if (window_frames_ > 1) {
    P_est = P;
    dt_est = dt;
    window_used = mem.window.AppendTo(s.in.t0, (window_frames_ - 0.5) * (s.in.t1 - s.in.t0), P_est, dt_est);
  }
  const std::vector<Vec3>& Pe = window_used > 0 ? P_est : P;
  const std::vector<double>& dte = window_used > 0 ? dt_est : dt;
  // The yaw rate's axis: the box centre at t0 (the track's prediction when it has one).
  const Box3& axis_box = q.track_box ? *q.track_box : q.box;
  const Vec3 centre_t0 = axis_box.center() - (q.t_box - s.in.t0) * q.velocity.value_or(Vec3::Zero());
  velocity::LidarVelocity lv = velocity::EstimateLidarVelocity(Pe, dte, options_.lidar, q.velocity, centre_t0);
  const Vec3 v_first = lv.v;   // a search's result is solved about the points' centroid, not centre_t0
  lv = SearchWhenDoubtful(s, d, Pe, dte, centre_t0, std::move(lv), r);
  if (!lv.valid) {
    if (camera_ && options_.camera.without_lidar && q.velocity && !q.velocity_rough &&
        tr.hits >= std::max(options_.tracker.min_hits, options_.camera.without_lidar_min_updates))
      QueueCameraWithoutLidar(s, d, P, dt, *q.velocity, centre_t0, r);
    return;
  }
  if (window_used > 0) {
    // Consecutive windows share their frames: each point enters up to N measurements, which the
    // filter takes as independent. The covariance is scaled by the frames used to account for it.
    lv.covariance *= static_cast<double>(window_used + 1);
    ++r.counters["lidar_window_estimates"];
  }
  s.meas[d].velocity = lv.v;
  s.meas[d].velocity_covariance = lv.covariance;
  if (lv.yaw_rate_valid) ++r.counters["lidar_yaw_rate_significant"];
  if (options_.tracker.kalman.turn_model) MeasureTurn(s.meas[d], lv, lv.v == v_first, Pe, dte, centre_t0, window_used, r);
  // This frame's points corrected to t0 with the lidar velocity, and their centroid.
  std::vector<Vec3> pts_t0(P.size());
  Vec3 c_now = Vec3::Zero();
  for (size_t k = 0; k < P.size(); ++k) {
    pts_t0[k] = velocity::RigidCorrection(P[k], dt[k], lv.v, lv.yaw_rate_valid ? lv.yaw_rate : 0.0, centre_t0);
    c_now += pts_t0[k];
  }
  c_now /= static_cast<double>(P.size());
  if (options_.lidar_with_centroid && mem.last_centroid && s.in.t0 > mem.last_centroid_t) {
    const Vec3 v_c = velocity::CentroidVelocity(*mem.last_centroid, mem.last_centroid_t, c_now, s.in.t0);
    velocity::CombineWithCentroid(lv.v, lv.covariance, v_c, options_.centroid_velocity_sigma_mps, &*s.meas[d].velocity,
                                  &s.meas[d].velocity_covariance);
  }
  s.centroids[d] = c_now;
  s.centroid_t[d] = s.in.t0;
  if (options_.refine.enabled && !s.dets[d].fitted_to_points) RefineCentre(s, d, pts_t0, lv.v, r);
  if (camera_) {
    if (QueueCamera(s, d, std::move(pts_t0), c_now, centre_t0, lv.v, {*s.meas[d].velocity, s.meas[d].velocity_covariance}, r)) {
      CameraPending& pend = s.camera_pending.back();
      // The turn rate that takes the features' surface velocity to the centre for the consistency
      // check and the constant-velocity filter's fusion: with the turn model the track's (0 while
      // it is not turning), else the lidar's when significant. The turning filter reads the
      // surface's velocity itself, through the lever arm. (Checking the surface's velocity against
      // the translation-only lidar velocity instead, as like with like, measured worse on the
      // turning drives: docs/turning.md.)
      if (options_.tracker.kalman.turn_model) pend.yaw_rate = tr.kf.yaw_rate();
      else if (lv.yaw_rate_valid) pend.yaw_rate = lv.yaw_rate;
    }
  }
}

// The guess-free search, at the moments the estimate started from the prediction may be in the
// wrong basin (velocity/searches.hpp): a track's second sighting, its young updates, and later
// when the estimate contradicts the prediction.
velocity::LidarVelocity Pipeline::SearchWhenDoubtful(const FrameState& s, size_t d, const std::vector<Vec3>& Pe,
                                                     const std::vector<double>& dte, const Vec3& centre_t0,
                                                     velocity::LidarVelocity lv, FrameResult& r) {
  const detect::ObjectQuery& q = s.queries[d];
  const track::Track& tr = tracker_.tracks()[static_cast<size_t>(s.assoc[d])];
  if (q.velocity_rough && options_.second_sighting_search) {
    const double span = std::max(1e-3, s.t_meas - tr.last_update_t);
    const Eigen::Matrix2d S = 2 * track::CenterCovarianceXY(s.meas[d], options_.tracker.kalman.box_center_sigma_m) / (span * span);
    return velocity::SecondSightingSearch(Pe, dte, options_.lidar, lv, *q.velocity, S);
  }
  if (tr.hits < options_.young_search_updates) {
    bool taken = false;
    lv = velocity::YoungTrackSearch(Pe, dte, options_.lidar, lv, *q.velocity, centre_t0, options_.young_search_reach_mps,
                                    options_.young_search_margin, &taken);
    if (taken) ++r.counters["lidar_young_track_search"];
    return lv;
  }
  if (options_.recovery_search) {
    bool recovered = false;
    lv = velocity::RecoverySearch(Pe, dte, options_.lidar, lv, tr.kf.velocity(), tr.kf.velocity_covariance(), tr.hits,
                                  options_.recovery_window_updates, memory_.at(tr.id).search, &recovered);
    if (recovered) ++r.counters["lidar_recovery_search"];
  }
  return lv;
}

// The camera asked without a lidar velocity: the returns corrected to t0 with the track's
// prediction, which also seeds the features and stands in for the lidar in the gate.
void Pipeline::QueueCameraWithoutLidar(FrameState& s, size_t d, const std::vector<Vec3>& P, const std::vector<double>& dt,
                                       const Vec3& v_predicted, const Vec3& centre_t0, FrameResult& r) {
  const track::Track& tr = tracker_.tracks()[static_cast<size_t>(s.assoc[d])];
  std::vector<Vec3> pts_t0(P.size());
  Vec3 c_now = Vec3::Zero();
  for (size_t k = 0; k < P.size(); ++k) {
    pts_t0[k] = P[k] - dt[k] * v_predicted;
    c_now += pts_t0[k];
  }
  c_now /= static_cast<double>(std::max<size_t>(1, P.size()));
  if (!QueueCamera(s, d, std::move(pts_t0), c_now, centre_t0, v_predicted, {v_predicted, tr.kf.velocity_covariance()}, r)) return;
  CameraPending& pend = s.camera_pending.back();
  pend.without_lidar = true;
  s.camera_requests.back().second_try_wider = false;
  if (options_.tracker.kalman.turn_model) pend.yaw_rate = tr.kf.yaw_rate();
  ++r.counters["camera_asked_without_lidar"];
}

// The turning filter's measurement: (v, ω) of the centre together whenever the returns constrain
// ω — the lidar's own joint solve when lidar.yaw_rate is on and it is about centre_t0 (not a
// search's), else a second solve with it, seeded by the first's velocity (the constant-velocity
// filter keeps the first, translation-only).
void Pipeline::MeasureTurn(track::BoxMeasurement& m, const velocity::LidarVelocity& lv, bool about_centre,
                           const std::vector<Vec3>& P, const std::vector<double>& dt, const Vec3& centre_t0, int window_used,
                           FrameResult& r) const {
  const bool reuse = options_.lidar.yaw_rate && about_centre;
  velocity::LidarVelocity joint_run;
  if (!reuse) {
    velocity::LidarVelocityOptions o = options_.lidar;
    o.yaw_rate = true;
    joint_run = velocity::EstimateLidarVelocity(P, dt, o, lv.v, centre_t0);
  }
  const velocity::LidarVelocity::Joint& j = reuse ? lv.joint : joint_run.joint;
  if (!j.valid) return;
  // Overlapping windows: the covariance scaled by the frames used, as the first's.
  const double scale = static_cast<double>(window_used + 1);
  m.turn_velocity = j.v;
  m.turn_velocity_covariance = scale * j.covariance;
  m.yaw_rate = j.yaw_rate;
  m.yaw_rate_variance = scale * j.yaw_rate_variance;
  m.velocity_yaw_covariance = scale * j.velocity_yaw_covariance;
  ++r.counters["lidar_yaw_rate_measured"];
}

void Pipeline::MeasureBaseline(FrameState& s, size_t d) const {
  const auto& idx = s.object_points[d];
  if (s.assoc[d] < 0 || idx.empty()) return;
  const TrackMemory& mem = memory_.at(tracker_.tracks()[static_cast<size_t>(s.assoc[d])].id);
  track::BoxMeasurement& m = s.meas[d];
  if (method_ == Method::kHeld) {
    if (mem.last_points.empty() || !(s.in.t0 > mem.last_points_t)) return;
    std::vector<Vec3> cur;
    for (int i : idx) cur.push_back(s.world.xyz[i]);
    m.velocity = velocity::HeldVelocity(mem.last_points, cur, s.in.t0 - mem.last_points_t, options_.held);
    m.velocity_covariance = Mat3::Identity() * options_.held.velocity_sigma_mps * options_.held.velocity_sigma_mps;
  } else if (method_ == Method::kCentroid) {
    if (!mem.last_centroid || !(s.centroid_t[d] > mem.last_centroid_t)) return;
    m.velocity = velocity::CentroidVelocity(*mem.last_centroid, mem.last_centroid_t, s.centroids[d], s.centroid_t[d]);
    m.velocity_covariance = Mat3::Identity() * options_.centroid_velocity_sigma_mps * options_.centroid_velocity_sigma_mps;
  }
}

void Pipeline::RefineCentre(FrameState& s, size_t d, const std::vector<Vec3>& points_t0, const Vec3& v, FrameResult& r) {
  std::vector<Vec3> at_box(points_t0.size());
  for (size_t k = 0; k < points_t0.size(); ++k) at_box[k] = points_t0[k] + (s.dets[d].t - s.in.t0) * v;
  TrackMemory& mem = memory_.at(tracker_.tracks()[static_cast<size_t>(s.assoc[d])].id);
  track::BoxMeasurement& m = s.meas[d];
  if (detect::ApplyCentreRefinement(m.box, at_box, options_.refine, mem.refine, &m.refined_sigma_along_m, &m.refined_sigma_across_m))
    ++r.counters["box_centre_refined"];
}

bool Pipeline::QueueCamera(FrameState& s, size_t d, std::vector<Vec3> points_t0, const Vec3& centroid_t0, const Vec3& centre_t0,
                           const Vec3& v_lidar, const fusion::Gaussian3& lidar, FrameResult& r) {
  const track::Track& tr = tracker_.tracks()[static_cast<size_t>(s.assoc[d])];
  const TrackMemory& mem = memory_.at(tr.id);
  const char* reason = !rig_.camera ? "no_camera" : s.gray.empty() ? "no_image" : !mem.camera ? "no_previous" : nullptr;
  if (reason) {
    ++r.counters[std::string("camera_fallback_") + reason];
    return false;
  }
  const Vec3 radial = centroid_t0 - s.ctx.sensor_world;
  const detect::ObjectQuery& q = s.queries[d];
  const bool established = q.velocity && !q.velocity_rough && tr.hits >= options_.tracker.min_hits;
  // Across the line of sight: the established track's velocity, else the lidar's (or the lidar's
  // and the track's prediction combined, camera.seed_with_prediction); along it, the lidar's.
  const bool combined = !established && options_.camera.seed_with_prediction;
  const fusion::Gaussian3 across = established ? fusion::Gaussian3{*q.velocity, tr.kf.velocity_covariance()}
                                   : combined ? fusion::CombinedSeed(lidar, {tr.kf.velocity(), tr.kf.velocity_covariance()})
                                              : lidar;
  const Vec3 v_seed = fusion::CameraSeedVelocity(v_lidar, radial, established || combined ? std::optional<Vec3>(across.mean)
                                                                                             : std::nullopt);
  const double seed_sigma = fusion::TangentialSigma(across.covariance, radial);
  // The measured camera motion applies when it was measured between exactly these two images.
  const bool same_pair = s.ego_motion && s.ego_motion->valid && mem.camera->t == frame_memory_->t;
  // The returns, corrected to t0, carried on to the image time with the lidar velocity.
  const double to_image = s.t_image - s.in.t0;
  if (to_image != 0)
    for (Vec3& p : points_t0) p += to_image * v_lidar;
  s.camera_requests.push_back(fusion::MakeCameraRequest(*mem.camera, s.gray, s.T_W_C, s.t_image, std::move(points_t0),
                                                        fusion::RoiRect(s.dets[d].roi), v_seed, seed_sigma,
                                                        same_pair ? &*s.ego_motion : nullptr, options_.camera_ego));
  s.camera_pending.push_back({d, radial, static_cast<size_t>(s.assoc[d]), 0.5 * (s.t_image + mem.camera->t)});
  Vec3& lever = s.camera_pending.back().lever;
  lever = centroid_t0 - centre_t0;
  lever.z() = 0;
  return true;
}

void Pipeline::MeasureAndFuseCamera(FrameState& s, FrameResult& r) {
  if (s.camera_requests.empty()) return;
  const std::vector<fusion::CameraVelocity> results = fusion::EstimateCameraVelocities(s.camera_requests, *rig_.camera, options_.camera);
  for (size_t q = 0; q < s.camera_pending.size(); ++q) {
    const CameraPending& pend = s.camera_pending[q];
    fusion::CameraVelocity cam = results[q];
    // The features' velocity is their surface's: pend.yaw_rate (the track's ω with the turn model,
    // else the lidar's significant one, else 0) takes it to the centre for the check and the 3-D fusion.
    const Vec3 surface = cam.v;
    cam.v -= pend.yaw_rate * Vec3::UnitZ().cross(pend.lever);
    track::Track& tr = tracker_.tracks()[pend.track];
    track::BoxMeasurement& m = s.meas[pend.detection];
    const auto B = fusion::TangentBasis(pend.radial);
    if (cam.valid && cam.scene_valid) {
      s.camera_cue.resize(s.dets.size());
      s.camera_cue[pend.detection] = fusion::Gaussian3{cam.v_scene - pend.yaw_rate * Vec3::UnitZ().cross(pend.lever), cam.scene_covariance};
    }
    const fusion::VelocityEstimate predicted{tr.kf.velocity(), tr.kf.velocity_covariance()};
    // Without a lidar velocity the prediction stands in for it, in the gate and in the fusion
    // (where its radial part is left unconstrained: the camera measures across the line of sight).
    const fusion::VelocityEstimate lidar = pend.without_lidar ? predicted : fusion::VelocityEstimate{m.velocity.value(), m.velocity_covariance};
    const bool established = tr.hits >= options_.tracker.min_hits;
    if (!fusion::CameraConsistent(cam, B, lidar, established && !pend.without_lidar ? &predicted : nullptr, options_.camera.gate_chi2)) {
      const std::string reason = cam.valid ? "inconsistent" : cam.reason;
      if (!reason.empty()) ++r.counters["camera_fallback_" + reason];
      continue;
    }
    ++r.counters["camera_used"];
    if (cam.levels > options_.camera.lk_levels) ++r.counters["camera_used_deeper_pyramid"];
    if (cam.wider_mask) ++r.counters["camera_used_wider_mask"];
    const bool turn_model = options_.tracker.kalman.turn_model;
    if (options_.camera.update_at_image_time && tr.kf_before_predict) {
      // The track updated at the camera velocity's own time, then carried to mid-frame, where the
      // box and the lidar velocity update it as usual. The turning filter reads the surface's
      // velocity through the lever arm with its own ω (and learns ω from it).
      tr.kf = track::UpdatedInPlaneAt(*tr.kf_before_predict, pend.t_camera, B, cam.v, cam.covariance, s.t_meas,
                                      track::SurfaceVelocity{surface, pend.lever});
      continue;
    }
    const fusion::Gaussian3 f = pend.without_lidar ? fusion::AcrossTheLineOfSight({cam.v, cam.covariance}, pend.radial)
                                                   : fusion::FuseInformation({lidar.v, lidar.covariance}, {cam.v, cam.covariance}, pend.radial);
    m.velocity = f.mean;
    m.velocity_covariance = f.covariance;
    if (turn_model && m.turn_velocity && m.yaw_rate) {
      // The turning filter's (v, ω) with the camera's surface velocity, which informs ω too.
      const track::JointTurn l = track::JointTurnOf(m);
      const fusion::Gaussian4 f4 = fusion::FuseWithYawRate({l.mean, l.covariance}, {surface, cam.covariance}, pend.radial, pend.lever);
      track::SetJointTurn(m, {f4.mean, f4.covariance});
    }
  }
}

void Pipeline::UpdateTracks(FrameState& s) {
  // The low returns under each object, left out of its velocity (and of its camera mask), are
  // corrected with it.
  s.corrected_points = s.object_points;
  for (size_t d = 0; d < s.dets.size(); ++d) {
    if (s.low_points[d].empty()) continue;
    s.corrected_points[d].insert(s.corrected_points[d].end(), s.low_points[d].begin(), s.low_points[d].end());
    std::sort(s.corrected_points[d].begin(), s.corrected_points[d].end());
  }
  std::vector<int> ids_before;
  for (const auto& t : tracker_.tracks()) ids_before.push_back(t.id);
  s.det_track_id.assign(s.dets.size(), -1);
  for (size_t d = 0; d < s.dets.size(); ++d)
    if (s.assoc[d] >= 0) s.det_track_id[d] = ids_before[static_cast<size_t>(s.assoc[d])];
  const std::vector<int> born = tracker_.Update(s.assoc, s.meas, s.dets);
  size_t b = 0;
  for (size_t d = 0; d < s.dets.size(); ++d)
    if (s.assoc[d] < 0) s.det_track_id[d] = tracker_.tracks()[static_cast<size_t>(born[b++])].id;
  // The per-track records follow the tracks: the ended ones' dropped, the newborn's created.
  std::map<int, TrackMemory> kept;
  for (const auto& t : tracker_.tracks()) {
    auto it = memory_.find(t.id);
    kept[t.id] = it != memory_.end() ? std::move(it->second) : TrackMemory{};
  }
  memory_ = std::move(kept);
}

void Pipeline::CorrectObjects(FrameState& s, FrameResult& r) {
  r.point_track.assign(s.world.size(), -1);
  struct Occupant {
    std::vector<Vec3> points;
    int track_id;
    bool moving;
  };
  std::vector<Occupant> occupants;   // each object's returns for the static map
  std::vector<int> present = s.det_track_id;   // the objects seen this frame, sorted
  if (camera_ && rig_.camera && !s.gray.empty() && options_.camera.occluder_margin_m > 0) {
    // The frame's returns on its image, for the occlusion test of the next frame's features.
    std::vector<int> label(s.world.size(), -1);
    for (size_t d = 0; d < s.dets.size(); ++d)
      for (int i : s.object_points[d]) label[static_cast<size_t>(i)] = static_cast<int>(d);
    s.nearest = std::make_shared<const fusion::NearestReturns>(fusion::ProjectNearestReturns(s.world.xyz, label, s.T_W_C, *rig_.camera));
  }
  std::sort(present.begin(), present.end());
  std::vector<bool> corrected(s.dets.size(), false);   // its points undistorted with a moving track
  for (size_t d = 0; d < s.dets.size(); ++d) {
    const track::Track* tr = nullptr;
    for (const auto& t : tracker_.tracks())
      if (t.id == s.det_track_id[d]) tr = &t;
    if (!tr) continue;
    if (!s.object_points[d].empty()) RememberTrack(s, d, tr->id);
    std::vector<Vec3> high = HighPoints(s, d);
    const fusion::Gaussian3* cue = d < s.camera_cue.size() && s.camera_cue[d] ? &*s.camera_cue[d] : nullptr;
    const bool moving = MovingEvidence(*tr, static_map_.StaticShare(high, s.in.t0, tr->id, present), cue);
    if (tracker_.Reportable(*tr)) {
      r.tracks.push_back(Report(s, d, *tr, moving, r));
      corrected[d] = moving;
    }
    occupants.push_back({std::move(high), tr->id, moving});
  }
  if (options_.undistort.absorb_fragments) AbsorbFragments(s, corrected, r);
  // The objects occupy the map from now on, after every one has been judged.
  if (!options_.undistort.static_map.enabled) return;
  static_map_.Prune(s.ctx.sensor_world, s.in.t0);
  for (const Occupant& o : occupants) static_map_.Add(o.points, s.in.t0, o.track_id, o.moving);
}

// A moving object's smear split off from its cluster (a ghost copy) is corrected with it: a
// detection not corrected whose returns lie, at least half of them, inside a moving track's box
// where that box was at each return's time, and each return of no reported object that lies so
// (above the ground: the box's bottom raised by ground_clear). The moving tracks are the reported
// ones and the confirmed tracks claimed moving that have missed their detection for at most
// undistort.absorb_coasting_frames (a fragment's track took it, or the object's returns fell apart
// below the detector's sizes): their predicted boxes hold their returns (the points then name a
// track that this frame does not report).
namespace {
constexpr double kAbsorbMargin = 0.2;        // m around the box: its size from partial views, the returns' noise
constexpr double kAbsorbGroundClear = 0.25;  // m above the box's bottom: the road under the car is no part of it
}  // namespace

std::vector<TrackReport> Pipeline::MovingTracks(const FrameState& s, const FrameResult& r) const {
  std::vector<TrackReport> movers;
  for (const TrackReport& rep : r.tracks)
    if (rep.corrected) movers.push_back(rep);
  if (method_ == Method::kNone) return movers;
  for (const track::Track& tr : tracker_.tracks()) {
    const auto mem = memory_.find(tr.id);
    const bool coasting = !tr.updated && tr.misses <= options_.undistort.absorb_coasting_frames && tracker_.Reportable(tr);
    if (!coasting || mem == memory_.end() || !mem->second.motion.claimed) continue;
    TrackReport rep = StateAtReference(s, tr, r.t_ref);
    rep.corrected = true;
    movers.push_back(rep);
  }
  return movers;
}

void Pipeline::AbsorbFragments(const FrameState& s, const std::vector<bool>& corrected, FrameResult& r) const {
  const auto absorb = [&](const TrackReport& rep, const std::vector<int>& idx) {
    undistort::UndistortPoints(r.corrected_world, idx, s.in.t0, r.t_ref, rep.velocity, rep.yaw_rate, rep.box.center());
    for (int i : idx) r.point_track[static_cast<size_t>(i)] = rep.track_id;
  };
  const std::vector<TrackReport> movers = MovingTracks(s, r);
  for (size_t d = 0; d < s.dets.size(); ++d) {
    const std::vector<int>& idx = s.corrected_points[d];
    if (corrected[d] || idx.empty()) continue;
    const TrackReport* best = nullptr;
    std::vector<int> best_inside;
    for (const TrackReport& rep : movers) {
      std::vector<int> inside =
          undistort::InsideSweptBox(s.world, idx, s.in.t0, r.t_ref, rep.box, rep.velocity, kAbsorbMargin, -kAbsorbMargin);
      if (2 * inside.size() >= idx.size() && inside.size() > best_inside.size()) {
        best = &rep;
        best_inside = std::move(inside);
      }
    }
    if (!best) continue;
    absorb(*best, best_inside);
    ++r.counters["fragments_absorbed"];
  }
  // The returns of no reported object near each moving one: its swept disc holds them all.
  for (const TrackReport& rep : movers) {
    const Vec3 c = rep.box.center();
    const double span = s.in.t1 - s.in.t0 + std::abs(s.in.t0 - r.t_ref);
    const double reach = 0.5 * std::hypot(rep.box.l, rep.box.w) + kAbsorbMargin + span * rep.velocity.head<2>().norm();
    std::vector<int> near;
    for (size_t k = 0; k < s.world.size(); ++k)
      if (r.point_track[k] < 0 && (s.world.xyz[k] - c).head<2>().squaredNorm() <= reach * reach) near.push_back(static_cast<int>(k));
    const std::vector<int> inside =
        undistort::InsideSweptBox(s.world, near, s.in.t0, r.t_ref, rep.box, rep.velocity, kAbsorbMargin, kAbsorbGroundClear);
    if (inside.empty()) continue;
    absorb(rep, inside);
    r.counters["returns_absorbed"] += static_cast<int>(inside.size());
  }
}

// The object's returns well above its box's bottom, world frame: those the static map holds.
std::vector<Vec3> Pipeline::HighPoints(const FrameState& s, size_t d) const {
  std::vector<Vec3> high;
  if (!options_.undistort.static_map.enabled) return high;
  const double floor = s.dets[d].box.bottom_center.z() + options_.undistort.static_map.min_height_m;
  for (int i : s.object_points[d])
    if (s.world.xyz[i].z() >= floor) high.push_back(s.world.xyz[i]);
  return high;
}

void Pipeline::RememberTrack(const FrameState& s, size_t d, int track_id) {
  TrackMemory& mem = memory_.at(track_id);
  const auto& idx = s.object_points[d];
  if (method_ == Method::kHeld) {
    mem.last_points.clear();
    for (int i : idx) mem.last_points.push_back(s.world.xyz[i]);
    mem.last_points_t = s.in.t0;
  }
  mem.last_centroid = s.centroids[d];
  mem.last_centroid_t = s.centroid_t[d];
  if (lidar_velocity_ && window_frames_ > 1) {
    velocity::WindowFrame w{s.in.t0, {}, {}};
    for (int i : idx) {
      w.points.push_back(s.world.xyz[i]);
      w.dt.push_back(s.world.t[i]);
    }
    mem.window.Push(std::move(w), window_frames_);
  }
  if (camera_ && !s.gray.empty()) {
    // Each return's time since the image (the next frame carries them to this image's time).
    fusion::CameraMemory cam{s.gray, s.T_W_C, s.t_image, {}, {}, fusion::RoiRect(s.dets[d].roi), s.nearest, static_cast<int>(d)};
    const double since_image = s.t_image - s.in.t0;
    for (int i : idx) {
      cam.points_world.push_back(s.world.xyz[i]);
      cam.points_dt.push_back(since_image != 0 ? s.world.t[i] - since_image : s.world.t[i]);
    }
    mem.camera = std::move(cam);
  }
}

// This frame's test: surely fast enough, and significant (undistort::FastEnough), and not standing
// where the map has long been occupied; the claim follows the tests of the last moving_frames frames.
bool Pipeline::MovingEvidence(const track::Track& tr, double static_share, const fusion::Gaussian3* scene) {
  if (method_ == Method::kNone) return false;
  const undistort::UndistortOptions& u = options_.undistort;
  const Vec3 v = tr.kf.velocity();
  const Eigen::Vector2d vh = v.head<2>();
  const double speed = vh.norm();
  const bool still = scene && options_.camera.still_cue &&
                     fusion::JudgeMotion(*scene, {v, tr.kf.velocity_covariance()}, options_.camera.still_chi2,
                                         options_.camera.still_reject_chi2) == fusion::CameraVerdict::kStill;
  // The box's extent along the motion: the length a moving object keeps covering.
  const Box3 box = tr.kf.box();
  const double heading = std::atan2(v.y(), v.x()) - box.yaw;
  const double length_along = std::abs(box.l * std::cos(heading)) + std::abs(box.w * std::sin(heading));
  const bool standing = undistort::StandsStill(static_share, length_along, speed, u.static_map);
  // The speed's test feeds the claim's hysteresis; a veto holds for its own frame.
  const bool now = undistort::FastEnough(vh, tr.kf.velocity_covariance().topLeftCorner<2, 2>(), u);
  const bool vetoed = standing || still;
  const auto it = memory_.find(tr.id);
  if (it == memory_.end()) return now && !vetoed;
  TrackMemory::Motion& m = it->second.motion;
  m.run_on = now ? m.run_on + 1 : 0;
  m.run_off = now ? 0 : m.run_off + 1;
  const int k = options_.undistort.moving_frames;
  m.claimed = m.claimed ? m.run_off < k : m.run_on >= k;
  return m.claimed && !vetoed;
}

// The track's state as reported: its filter's velocity and turn rate (none for method none) and
// its box moved from mid-frame to the reference time.
TrackReport Pipeline::StateAtReference(const FrameState& s, const track::Track& tr, double t_ref) const {
  TrackReport rep;
  rep.track_id = tr.id;
  rep.cls = tr.cls;
  rep.velocity = method_ == Method::kNone ? Vec3::Zero() : tr.kf.velocity();
  rep.velocity_covariance = tr.kf.velocity_covariance();
  rep.yaw_rate = method_ == Method::kNone ? 0.0 : tr.kf.yaw_rate();
  rep.yaw_rate_variance = tr.kf.yaw_rate_variance();
  rep.box = tr.kf.box();
  rep.box.bottom_center -= (s.t_meas - t_ref) * rep.velocity;
  return rep;
}

TrackReport Pipeline::Report(const FrameState& s, size_t d, const track::Track& tr, bool moving, FrameResult& r) const {
  TrackReport rep = StateAtReference(s, tr, r.t_ref);
  const std::vector<int>& points = s.corrected_points[d];
  rep.points = static_cast<int>(points.size());
  rep.corrected = moving;
  if (rep.corrected)
    undistort::UndistortPoints(r.corrected_world, points, s.in.t0, r.t_ref, rep.velocity, rep.yaw_rate, rep.box.center());
  std::vector<Vec3> pts;
  for (int i : points) {
    r.point_track[static_cast<size_t>(i)] = rep.track_id;
    pts.push_back(r.corrected_world.xyz[i]);
  }
  rep.refit = undistort::RefitBox(rep.box, pts);
  return rep;
}

void Pipeline::RememberFrame(const FrameState& s) {
  if (!camera_ || s.gray.empty() || !options_.camera_ego.enabled) return;
  std::vector<bool> on_object(s.world.size(), false);
  for (const auto& idx : s.corrected_points)
    for (int i : idx) on_object[static_cast<size_t>(i)] = true;
  fusion::FrameMemory m{s.gray, s.T_W_C, s.t_image, {}};
  m.static_world.reserve(s.world.size());
  for (size_t i = 0; i < s.world.size(); ++i)
    if (!on_object[i]) m.static_world.push_back(s.world.xyz[i]);
  frame_memory_ = std::move(m);
}

}  // namespace lidvel::pipeline
