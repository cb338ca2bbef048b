#include "pipeline/pipeline.hpp"

#include <chrono>
#include <stdexcept>

#include "detect/cluster.hpp"
#include "detect/extract.hpp"
#include "detect/oracle.hpp"
#include "ego/ego_motion.hpp"
#include "fusion/camera_velocity.hpp"
#include "fusion/fusion.hpp"
#include <opencv2/imgproc.hpp>
#include "undistort/undistort.hpp"
#include "velocity/lidar_velocity.hpp"

namespace lidvel::pipeline {

constexpr double kChi2Two999 = 13.8;   // χ² with 2 degrees of freedom at 99.9 %

namespace {

// The squared Mahalanobis distance of a 2D difference e with covariance S (the χ²₂ gates).
double Mahalanobis2(const Eigen::Vector2d& e, const Eigen::Matrix2d& S) { return e.dot(S.ldlt().solve(e)); }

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

std::optional<cv::Rect2d> RoiRect(const std::optional<detect::Box2D>& b) {
  if (!b) return std::nullopt;
  return cv::Rect2d(b->x1, b->y1, b->x2 - b->x1, b->y2 - b->y1);
}

}  // namespace

std::unique_ptr<detect::Detector> MakeDetector(const PipelineOptions& o, const DetectorInputs& in) {
  std::unique_ptr<detect::Detector> lidar;
  std::string source_2d = o.detector_2d;
  if (o.detector == "oracle") {
    if (!in.truth || in.truth->empty())
      throw std::invalid_argument("the oracle detector needs ground truth (gt/objects.csv); use --detector cluster");
    lidar = std::make_unique<detect::OracleDetector>(Trajectories(*in.truth), o.oracle);
  } else if (o.detector == "cluster") {
    lidar = std::make_unique<detect::ClusterDetector>(o.cluster);
  } else if (o.detector == "file") {
    if (!in.boxes && !in.boxes_2d)
      throw std::invalid_argument("the file detector needs the dataset's detections/ (3D) or detections_2d/ directory");
    if (in.boxes) {
      if (!in.poses) throw std::invalid_argument("the file detector needs the poses");
      lidar = std::make_unique<detect::FileDetector>(*in.boxes, in.poses, in.T_B_L);
    }
    if (source_2d == "none" && in.boxes_2d) source_2d = "file";
  } else if (o.detector == "onnx") {
    if (source_2d == "none") source_2d = "onnx";
  } else {
    throw std::invalid_argument("unknown detector '" + o.detector + "' (known: oracle, cluster, file, onnx)");
  }
  if (source_2d == "none") return lidar;
  if (!in.has_camera) throw std::invalid_argument("2D detections need a camera (dataset.yaml has none)");
  std::unique_ptr<detect::Detector2D> image;
  if (source_2d == "file") {
    if (!in.boxes_2d) throw std::invalid_argument("detector_2d file needs the dataset's detections_2d/ directory");
    image = std::make_unique<detect::FileDetector2D>(*in.boxes_2d);
  } else {
    image = std::make_unique<detect::OnnxDetector2D>(o.onnx);
  }
  return std::make_unique<detect::CameraAidedDetector>(std::move(lidar), std::move(image), o.camera_aided, o.cluster);
}

Pipeline::Pipeline(PipelineOptions options, SensorRig rig, const PoseStream* poses, std::unique_ptr<detect::Detector> detector)
    : o_(std::move(options)), rig_(std::move(rig)), T_B_L_(rig_.T_B_L), poses_(poses), detector_(std::move(detector)),
      tracker_(o_.tracker) {
  ValidateOptions(o_);
}

FrameResult Pipeline::Process(const FrameInput& in) {
  FrameResult r;
  r.frame = in.frame;
  r.t0 = in.t0;
  r.t1 = in.t1;
  r.t_ref = undistort::ReferenceTime(o_.undistort, in.t0, in.t1);
  StageTimer timer(r.stage_ms);

  // 1. Ego-motion undistortion.
  r.corrected_world = ego::ToWorld(*in.cloud_lidar, in.t0, in.t1, *poses_, T_B_L_, o_.ego);
  const PointCloud world = r.corrected_world;
  timer.Lap("ego");

  // 2. Detection, association with the predicted tracks, object points.
  detect::FrameContext ctx;
  ctx.frame = in.frame;
  ctx.t0 = in.t0;
  ctx.t1 = in.t1;
  ctx.points_world = &world;
  const Iso3 T_W_B0 = poses_->At(in.t0);
  const Iso3 T_W_C = T_W_B0 * rig_.T_B_C;   // camera pose at the image time
  ctx.sensor_world = (T_W_B0 * T_B_L_).translation();
  ctx.image = in.image;
  if (rig_.camera) {
    ctx.camera = &*rig_.camera;
    ctx.T_W_C = T_W_C;
  }
  std::vector<detect::Detection> dets = detector_->Detect(ctx);
  timer.Lap("detect");
  const double t_meas = 0.5 * (in.t0 + in.t1);
  const bool use_camera = o_.method == "fusion";
  cv::Mat gray;
  if (use_camera && rig_.camera && in.image && !in.image->empty()) {
    if (in.image->channels() == 3) cv::cvtColor(*in.image, gray, cv::COLOR_BGR2GRAY);
    else gray = *in.image;
  }
  tracker_.Predict(t_meas);
  dets = tracker_.MergeSplitDetections(std::move(dets));
  const std::vector<int> assoc = tracker_.Associate(dets);
  std::vector<detect::ObjectQuery> queries(dets.size());
  for (size_t d = 0; d < dets.size(); ++d) {
    queries[d].box = dets[d].box;
    queries[d].t_box = dets[d].t;
    if (assoc[d] >= 0) {
      const auto& tr = tracker_.tracks()[static_cast<size_t>(assoc[d])];
      if (tr.hits >= 2) {
        queries[d].velocity = tr.kf.velocity();
        if (tr.hits >= o_.tracker.min_hits) {
          Box3 b = tr.kf.box();   // predicted to t_meas
          b.bottom_center += (dets[d].t - t_meas) * tr.kf.velocity();
          queries[d].track_box = b;
        }
      } else if (t_meas > tr.last_update_t) {
        // The second sighting: the box displacement is the first velocity guess (σ ≈ √2 σ_box / dt).
        Vec3 v = (dets[d].box.bottom_center - tr.kf.box().bottom_center) / (t_meas - tr.last_update_t);
        v.z() = 0;
        queries[d].velocity = v;
        queries[d].velocity_rough = true;
      }
    }
  }
  std::vector<std::vector<int>> low_points;
  const auto object_points = detect::ExtractObjectPoints(world, in.t0, ctx.sensor_world, queries, o_.extract, &low_points);
  timer.Lap("associate");

  // The camera's motion since the previous image, measured on the static scene; the INS poses
  // when that fails or is switched off.
  const double period = in.t1 - in.t0;
  std::optional<fusion::CameraEgoMotion> ego_motion;
  if (use_camera && !gray.empty() && o_.camera_ego.enabled && frame_memory_ &&
      in.t0 - frame_memory_->t < 1.5 * period) {
    ego_motion = fusion::EstimateCameraEgoMotion(frame_memory_->gray, gray, frame_memory_->static_world,
                                                 frame_memory_->T_W_C, T_W_C, *rig_.camera, o_.camera_ego);
    ++r.counters[ego_motion->valid ? "camera_ego_measured" : "camera_ego_ins_" + ego_motion->reason];
  }
  timer.Lap("camera_ego");

  // 3. A velocity measurement per detection.
  std::vector<track::BoxMeasurement> meas(dets.size());
  // Camera measurements to make once every lidar velocity is known, and what each needs after.
  struct CameraPending {
    size_t detection;
    Vec3 radial;                    // sensor → corrected centroid: the camera's tangential plane is across it
    size_t track;                   // index in the tracker's tracks
    double t_camera;                // the camera velocity's time: midway between its two images
  };
  std::vector<fusion::CameraRequest> camera_requests;
  std::vector<CameraPending> camera_pending;
  std::vector<Vec3> centroids(dets.size(), Vec3::Zero());
  // The time each centroid describes: the mean point time of a raw cloud, t0 of a corrected one.
  std::vector<double> centroid_t(dets.size(), in.t0);
  for (size_t d = 0; d < dets.size(); ++d) {
    meas[d].box = dets[d].box;
    meas[d].score = dets[d].score;
    meas[d].center_sigma_m = dets[d].center_sigma_m;
    meas[d].center_sigma_along_m = dets[d].center_sigma_along_m;
    const auto& idx = object_points[d];
    for (int i : idx) centroids[d] += world.xyz[i];
    if (!idx.empty()) {
      centroids[d] /= static_cast<double>(idx.size());
      double mean_dt = 0;
      for (int i : idx) mean_dt += world.t[i];
      centroid_t[d] = in.t0 + mean_dt / static_cast<double>(idx.size());
    }
    // A newborn track has no velocity guess yet: its first measurement comes at its second sighting.
    if ((o_.method == "lidar" || use_camera) && queries[d].velocity) {
      std::vector<Vec3> P;
      std::vector<double> dt;
      P.reserve(idx.size());
      dt.reserve(idx.size());
      for (int i : idx) {
        P.push_back(world.xyz[i]);
        dt.push_back(world.t[i]);
      }
      velocity::LidarVelocity lv = velocity::EstimateLidarVelocity(P, dt, o_.lidar, queries[d].velocity);
      if (queries[d].velocity_rough && o_.second_sighting_search) {
        // A track's second sighting starts from two boxes' displacement only: the search for the
        // crispest velocity may find a better basin, taken when it stays within the boxes' own
        // noise of that displacement (χ²₂ 99.9 %; beyond, an alias of the scan pattern is likelier).
        const velocity::LidarVelocity ls = velocity::EstimateLidarVelocity(P, dt, o_.lidar, std::nullopt);
        const auto& tr = tracker_.tracks()[static_cast<size_t>(assoc[d])];
        const double span = std::max(1e-3, t_meas - tr.last_update_t);
        const Eigen::Matrix2d S = 2 * track::CenterCovarianceXY(meas[d], o_.tracker.kalman.box_center_sigma_m) / (span * span);
        const Eigen::Vector2d e = (ls.v - *queries[d].velocity).head<2>();
        if (ls.valid && Mahalanobis2(e, S) <= kChi2Two999) lv = ls;
      } else if (o_.recovery_search) {
        // A track whose velocity is far off smears the returns beyond any plane, or onto the
        // wrong one, and the estimate started from its prediction then finds nothing or
        // contradicts it: the prediction would stand. The guess-free search is run instead, and
        // taken when it agrees with the track's previous search, a few updates back at most (an
        // alias of the scan pattern does not repeat from frame to frame).
        const auto& tr = tracker_.tracks()[static_cast<size_t>(assoc[d])];
        auto disagree = [](const Vec3& a, const Mat3& ca, const Vec3& b, const Mat3& cb) {
          const Eigen::Vector2d e = (a - b).head<2>();
          const Eigen::Matrix2d S = (ca + cb).topLeftCorner<2, 2>();
          return Mahalanobis2(e, S) > kChi2Two999;
        };
        if (!lv.valid || lv.planes_used == 0 ||
            disagree(lv.v, lv.covariance, tr.kf.velocity(), tr.kf.velocity_covariance())) {
          const velocity::LidarVelocity ls = velocity::EstimateLidarVelocity(P, dt, o_.lidar, std::nullopt);
          if (ls.valid && ls.planes_used > 0) {
            const auto mem = search_memory_.find(tr.id);
            if (mem != search_memory_.end() && tr.hits - mem->second.hits <= o_.recovery_window_updates &&
                !disagree(ls.v, ls.covariance, mem->second.v, mem->second.covariance)) {
              lv = ls;
              ++r.counters["lidar_recovery_search"];
            }
            search_memory_[tr.id] = {tr.hits, ls.v, ls.covariance};
          }
        }
      }
      if (lv.valid) {
        meas[d].velocity = lv.v;
        meas[d].velocity_covariance = lv.covariance;
        // This frame's points corrected to t0 with the lidar velocity, and their centroid.
        std::vector<Vec3> pts_t0(P.size());
        Vec3 c_now = Vec3::Zero();
        for (size_t k = 0; k < P.size(); ++k) {
          pts_t0[k] = P[k] - dt[k] * lv.v;
          c_now += pts_t0[k];
        }
        c_now /= static_cast<double>(P.size());
        const auto& tr = tracker_.tracks()[static_cast<size_t>(assoc[d])];
        if (o_.lidar_with_centroid && tr.last_centroid && in.t0 > tr.last_centroid_t) {
          // The inter-frame cue: the displacement of the corrected clouds' centroids, an
          // independent measurement of the directions the intra-frame cost cannot see (the
          // aperture problem). Both in information form.
          const Vec3 v_c = (c_now - *tr.last_centroid) / (in.t0 - tr.last_centroid_t);
          const Mat3 info_c = Mat3::Identity() / (o_.centroid_velocity_sigma_mps * o_.centroid_velocity_sigma_mps);
          const Mat3 info_l = lv.covariance.inverse();
          meas[d].velocity_covariance = (info_l + info_c).inverse();
          meas[d].velocity = meas[d].velocity_covariance * (info_l * lv.v + info_c * v_c);
        }
        centroids[d] = c_now;
        centroid_t[d] = in.t0;
        if (o_.refine.enabled && !dets[d].fitted_to_points) {
          std::vector<Vec3> at_box(P.size());
          for (size_t k = 0; k < P.size(); ++k) at_box[k] = pts_t0[k] + (dets[d].t - in.t0) * lv.v;
          const detect::CentreRefinement cr = detect::RefineBoxCentre(meas[d].box, at_box, o_.refine);
          // Per refined axis of the box, the offset less its running mean: the detector's level,
          // the returns' changes.
          const Vec3 axes[2] = {meas[d].box.LengthAxis(), meas[d].box.WidthAxis()};
          const double sigmas[2] = {cr.sigma_along_m, cr.sigma_across_m};
          double* refined[2] = {&meas[d].refined_sigma_along_m, &meas[d].refined_sigma_across_m};
          RefineMemory& mem = refine_memory_[tr.id];
          for (int a = 0; a < 2; ++a) {
            if (sigmas[a] <= 0) continue;
            const double offset = axes[a].dot(cr.shift);
            mem.n[a] = std::min(mem.n[a] + 1, o_.refine.offset_frames);
            mem.mean_offset_m[a] += (offset - mem.mean_offset_m[a]) / mem.n[a];
            meas[d].box.bottom_center += (offset - mem.mean_offset_m[a]) * axes[a];
            *refined[a] = sigmas[a];
          }
          if (cr.sigma_along_m > 0 || cr.sigma_across_m > 0) ++r.counters["box_centre_refined"];
        }
        if (use_camera) {
          // The camera's tangential velocity between the previous image and this one, fused in
          // information form; without a usable camera measurement the lidar's stands alone.
          const auto mem = camera_memory_.find(tr.id);
          std::string reason;
          if (!rig_.camera) reason = "no_camera";
          else if (gray.empty()) reason = "no_image";
          else if (mem == camera_memory_.end()) reason = "no_previous";
          if (reason.empty()) {
            // The velocity that places the previous frame's returns at its image time and seeds the
            // tracking: the lidar's along the line of sight, the track's prediction across it, where
            // the camera has already measured it (the lidar's own tangential velocity is the poor
            // one; at a track's second sighting the track has no velocity yet and the lidar's stands).
            const Vec3 radial = c_now - ctx.sensor_world;
            Vec3 v_seed = lv.v;
            if (queries[d].velocity && !queries[d].velocity_rough && tr.hits >= o_.tracker.min_hits) {
              const Vec3 r_hat = radial.normalized();
              v_seed = r_hat * r_hat.dot(lv.v) + (*queries[d].velocity - r_hat * r_hat.dot(*queries[d].velocity));
            }
            std::vector<Vec3> prev_t0(mem->second.points_world.size());
            for (size_t k = 0; k < prev_t0.size(); ++k) prev_t0[k] = mem->second.points_world[k] - mem->second.points_dt[k] * v_seed;
            fusion::CameraView prev{&mem->second.gray, mem->second.T_W_C, std::move(prev_t0), mem->second.roi};
            fusion::CameraView cur{&gray, T_W_C, std::move(pts_t0), RoiRect(dets[d].roi)};
            if (ego_motion && ego_motion->valid && mem->second.t == frame_memory_->t) {
              cur.T_W_C = ego_motion->T_W_Ccur;
              cur.relative_rotation_sigma_rad = std::max(o_.camera_ego.relative_rotation_sigma_deg * kDegToRad, ego_motion->rotation_sigma_rad);
              cur.relative_translation_sigma_m = std::max(o_.camera_ego.relative_translation_sigma_m, ego_motion->translation_sigma_m);
            }
            camera_requests.push_back({std::move(prev), std::move(cur), in.t0 - mem->second.t, v_seed});
            camera_pending.push_back({d, radial, static_cast<size_t>(assoc[d]), 0.5 * (in.t0 + mem->second.t)});
          }
          if (!reason.empty()) ++r.counters["camera_fallback_" + reason];
        }
      }
    } else if (o_.method == "held" && assoc[d] >= 0 && !idx.empty()) {
      const auto& tr = tracker_.tracks()[static_cast<size_t>(assoc[d])];
      if (!tr.last_points.empty() && in.t0 > tr.last_points_t) {
        std::vector<Vec3> cur;
        for (int i : idx) cur.push_back(world.xyz[i]);
        meas[d].velocity = velocity::HeldVelocity(tr.last_points, cur, in.t0 - tr.last_points_t, o_.held);
        meas[d].velocity_covariance = Mat3::Identity() * o_.held.velocity_sigma_mps * o_.held.velocity_sigma_mps;
      }
    } else if (o_.method == "centroid" && assoc[d] >= 0 && !idx.empty()) {
      const auto& tr = tracker_.tracks()[static_cast<size_t>(assoc[d])];
      if (tr.last_centroid && centroid_t[d] > tr.last_centroid_t) {
        meas[d].velocity = (centroids[d] - *tr.last_centroid) / (centroid_t[d] - tr.last_centroid_t);
        meas[d].velocity_covariance = Mat3::Identity() * o_.centroid_velocity_sigma_mps * o_.centroid_velocity_sigma_mps;
      }
    }
  }
  // The camera stage: every object's image measurement at once, then each gated and fused.
  const std::vector<fusion::CameraVelocity> camera_results =
      camera_requests.empty() ? std::vector<fusion::CameraVelocity>{} : fusion::EstimateCameraVelocities(camera_requests, *rig_.camera, o_.camera);
  for (size_t q = 0; q < camera_pending.size(); ++q) {
    const CameraPending& pend = camera_pending[q];
    const fusion::CameraVelocity& cv = camera_results[q];
    const Vec3& radial = pend.radial;
    track::Track& tr = tracker_.tracks()[pend.track];
    const size_t d = pend.detection;
    const auto B = fusion::TangentBasis(radial);
    std::string reason;
    bool consistent = cv.valid;
    if (cv.valid) {
      // Innovation gate in the tangential plane: a camera velocity that neither the lidar's
      // nor (for an established track) the track's prediction can explain — features on
      // the background or an occluder, a wrong depth — is dropped, not fused. Gating on the
      // prediction also breaks the loop of a misplaced mask feeding a wrong velocity.
      auto passes = [&](const Vec3& v_ref, const Mat3& cov_ref) {
        const Eigen::Vector2d e = B * (cv.v - v_ref);
        const Eigen::Matrix2d S = B * (cv.covariance + cov_ref) * B.transpose();
        return Mahalanobis2(e, S) <= o_.camera.gate_chi2;
      };
      consistent = passes(meas[d].velocity.value(), meas[d].velocity_covariance) &&
                   (tr.hits < o_.tracker.min_hits || passes(tr.kf.velocity(), tr.kf.velocity_covariance()));
    }
    if (consistent && o_.camera.update_at_image_time && tr.kf_before_predict) {
      // The track updated at the camera velocity's own time, then carried to mid-frame, where the
      // box and the lidar velocity update it as usual.
      track::KalmanBox k = *tr.kf_before_predict;
      k.Predict(pend.t_camera);
      k.UpdateVelocityInPlane(B, cv.v, cv.covariance);
      k.Predict(t_meas);
      tr.kf = k;
      ++r.counters["camera_used"];
    } else if (consistent) {
      const fusion::Gaussian3 f = fusion::FuseInformation({meas[d].velocity.value(), meas[d].velocity_covariance},
                                                          {cv.v, cv.covariance}, radial);
      meas[d].velocity = f.mean;
      meas[d].velocity_covariance = f.covariance;
      ++r.counters["camera_used"];
    } else {
      reason = cv.valid ? "inconsistent" : cv.reason;
    }
    if (!reason.empty()) ++r.counters["camera_fallback_" + reason];
  }
  timer.Lap("velocity");
  // The low returns under each object, left out of its velocity (and of its camera mask), are
  // corrected with it.
  std::vector<std::vector<int>> corrected_points = object_points;
  for (size_t d = 0; d < dets.size(); ++d) {
    if (low_points[d].empty()) continue;
    corrected_points[d].insert(corrected_points[d].end(), low_points[d].begin(), low_points[d].end());
    std::sort(corrected_points[d].begin(), corrected_points[d].end());
  }

  // 4. Tracking.
  std::vector<int> ids_before;
  for (const auto& t : tracker_.tracks()) ids_before.push_back(t.id);
  std::vector<int> det_track_id(dets.size(), -1);
  for (size_t d = 0; d < dets.size(); ++d)
    if (assoc[d] >= 0) det_track_id[d] = ids_before[static_cast<size_t>(assoc[d])];
  const std::vector<int> born = tracker_.Update(assoc, meas, dets);
  {
    size_t b = 0;
    for (size_t d = 0; d < dets.size(); ++d)
      if (assoc[d] < 0) det_track_id[d] = tracker_.tracks()[static_cast<size_t>(born[b++])].id;
  }
  timer.Lap("track");

  // 5. Object undistortion with the tracked velocity, box re-fit.
  r.point_track.assign(world.size(), -1);
  for (size_t d = 0; d < dets.size(); ++d) {
    track::Track* tr = nullptr;
    for (auto& t : tracker_.tracks())
      if (t.id == det_track_id[d]) tr = &t;
    if (!tr) continue;
    if (!object_points[d].empty()) {
      if (o_.method == "held") {
        tr->last_points.clear();
        for (int i : object_points[d]) tr->last_points.push_back(world.xyz[i]);
        tr->last_points_t = in.t0;
      }
      tr->last_centroid = centroids[d];
      tr->last_centroid_t = centroid_t[d];
      if (use_camera && !gray.empty()) {
        CameraMemory& mem = camera_memory_[tr->id];
        mem.gray = gray;
        mem.T_W_C = T_W_C;
        mem.t = in.t0;
        mem.roi = RoiRect(dets[d].roi);
        mem.points_world.clear();
        mem.points_dt.clear();
        for (int i : object_points[d]) {
          mem.points_world.push_back(world.xyz[i]);
          mem.points_dt.push_back(world.t[i]);
        }
      }
    }
    if (!tracker_.Reportable(*tr)) continue;
    TrackReport rep;
    rep.track_id = tr->id;
    rep.cls = tr->cls;
    rep.velocity = o_.method == "none" ? Vec3::Zero() : tr->kf.velocity();
    rep.velocity_covariance = tr->kf.velocity_covariance();
    rep.box = tr->kf.box();
    rep.box.bottom_center -= (t_meas - r.t_ref) * rep.velocity;
    rep.points = static_cast<int>(corrected_points[d].size());
    rep.velocity_measured = meas[d].velocity.has_value();
    // Moving: fast enough, and significantly so (the horizontal speed beyond its own uncertainty).
    const Eigen::Vector2d vh = rep.velocity.head<2>();
    const double significance = vh.dot(rep.velocity_covariance.topLeftCorner<2, 2>().ldlt().solve(vh));
    rep.corrected = o_.method != "none" && vh.norm() >= o_.undistort.moving_speed_mps &&
                    significance >= o_.undistort.moving_significance_chi2;
    if (rep.corrected) undistort::UndistortPoints(r.corrected_world, corrected_points[d], in.t0, r.t_ref, rep.velocity);
    std::vector<Vec3> pts;
    for (int i : corrected_points[d]) {
      r.point_track[static_cast<size_t>(i)] = rep.track_id;
      pts.push_back(r.corrected_world.xyz[i]);
    }
    rep.refit = undistort::RefitBox(rep.box, pts);
    r.tracks.push_back(rep);
  }
  // Per-track memories of tracks that have ended are dropped.
  auto forget_ended = [&](auto& memory) {
    for (auto it = memory.begin(); it != memory.end();) {
      bool alive = false;
      for (const auto& t : tracker_.tracks()) alive |= t.id == it->first;
      it = alive ? std::next(it) : memory.erase(it);
    }
  };
  forget_ended(camera_memory_);
  forget_ended(refine_memory_);
  forget_ended(search_memory_);
  if (use_camera && !gray.empty() && o_.camera_ego.enabled) {
    std::vector<bool> on_object(world.size(), false);
    for (const auto& idx : corrected_points)
      for (int i : idx) on_object[static_cast<size_t>(i)] = true;
    FrameMemory m{gray, T_W_C, in.t0, {}};
    m.static_world.reserve(world.size());
    for (size_t i = 0; i < world.size(); ++i)
      if (!on_object[i]) m.static_world.push_back(world.xyz[i]);
    frame_memory_ = std::move(m);
  }
  timer.Lap("undistort");
  return r;
}

}  // namespace lidvel::pipeline
