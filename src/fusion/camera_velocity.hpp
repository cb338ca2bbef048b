#pragma once
// Camera velocity (SPEC §3.4): Shi–Tomasi corners on the object in image k−1, pyramidal
// Lucas–Kanade to image k with a forward–backward check, RANSAC on a similarity of the image
// motion; each surviving track back-projected at its depth with the camera pose of each image
// time, so the ego-motion (rotation included) drops out exactly; the velocity is the robust mean of
// the world displacements over dt, its covariance the standard error plus the depth uncertainty.
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "geometry/point_cloud.hpp"

namespace lidvel::fusion {

struct CameraVelocityOptions {
  int max_corners = 80;
  // Relative to the strongest corner on the object's mask: texture far away is weak, and the
  // forward–backward check and the RANSAC remove what does not track.
  double corner_quality = 0.001;
  double corner_min_distance_px = 4.0;
  int lk_window_px = 11;
  int lk_levels = 2;
  // A pyramid whose top level is lk_levels reaches about lk_window_px / 2 · (2^(levels+1) − 1)
  // pixels from its seed. When the seed velocity is uncertain (typically a new track's: the
  // lidar's tangential velocity, which one face seen edge-on hardly constrains) its error in the
  // image can exceed that, and every track is lost. Then the tracking is tried once more with a pyramid deep enough (up to lk_max_levels) to
  // reach seed_reach_sigmas σ of the seed's tangential error at the object's depth. Only then: the
  // deeper pyramid on every request measured worse where the shallow one holds (a car ahead on
  // cal_turning, docs/experiments.md). lk_max_levels ≤ lk_levels or seed_reach_sigmas 0: no second try.
  int lk_max_levels = 4;
  double seed_reach_sigmas = 3.0;
  // A track not yet established seeds the tracking across the line of sight with the lidar's
  // velocity (false) or with the lidar's and the track's prediction combined (true,
  // fusion::CombinedSeed). Measured both ways (docs/experiments.md): the combination helps the
  // cluster detector's new tracks and costs the oracle's pedestrians; off by default.
  bool seed_with_prediction = false;
  double forward_backward_px = 0.7;     // a track must come back to within this
  double ransac_px = 1.0;               // similarity RANSAC inlier threshold
  int min_features = 8;                 // fewer surviving tracks: no camera measurement
  double mask_radius_px = 3.0;          // features only this close to a projected object point
  // When that mask gives too few corners or tracks (an object of a few dozen returns, each a
  // small disc): once more with discs of this radius, cut to the returns' outline grown by
  // mask_radius_px. Only then, as a second try: a wider mask on every object reaches past a car's
  // edge onto the one beside it (dense traffic, docs/experiments.md). Its features do not drive
  // the still cue. ≤ mask_radius_px: no second try.
  double sparse_mask_radius_px = 6.0;
  // A mask pixel within mask_radius_px of a return of something else nearer than the object's
  // nearest return by this much (an occluder, the road in front) is not the object's, in either
  // try: a car behind another, or behind a wall, keeps its features off them (each frame's returns
  // projected once, NearestReturns). 0: no test.
  double occluder_margin_m = 1.0;
  // Floor of a feature's relative depth uncertainty; above it, the depth slope of the returns
  // around the feature times its distance to the nearest one (a feature on a depth edge or an
  // oblique face is that uncertain).
  double depth_sigma_rel = 0.005;
  // Flow noise floor of the whole estimate (shared by every feature: pyramid drift, blur).
  // Maximum likelihood on the simulated suite's single measurements gives 0.05 px; the filter
  // fares better with 0.2 (one object's camera errors repeat from frame to frame, its features
  // being the same), and a real camera's motion blur and rolling shutter need more still.
  double flow_sigma_px = 0.2;
  // Rotation noise of each image's camera pose (the INS): over one frame it moves a feature at
  // depth d by d·σ·√2, the largest camera error beyond ~30 m.
  double pose_rotation_sigma_deg = 0.02;
  double pose_translation_sigma_m = 0.01;   // ... and its position noise
  double roi_margin_px = 3.0;           // growth of a 2D detection's box before it cuts the mask
  double gate_chi2 = 13.8;              // reject a camera velocity this far from the lidar's (χ²₂, 99.9 %)
  // The camera velocity is the mean between its two images, i.e. of the time midway between them,
  // a frame before the lidar's (mid-frame). false: fused with the lidar velocity in information
  // form into one measurement at mid-frame (SPEC §3.5 as written); true: a track update at its own
  // time, then carried to mid-frame by the filter (and its process noise) before the frame's box
  // and lidar update. See the README's measurements of both.
  bool update_at_image_time = false;
  // An established track whose returns give no lidar velocity this frame (a car seen over the roof
  // of the one in front, a face seen edge-on) still asks the camera, seeded and gated by its
  // prediction: the camera's velocity across the line of sight is then the frame's velocity
  // measurement, its radial part left unconstrained.
  // From this many track updates on: a young track's filter correlates its velocity's components
  // (and ω) through a few noisy boxes, and a precise tangential measurement alone moves its radial
  // velocity through them (a car over a roof turned 4 m/s backwards in cal_park_queue).
  bool without_lidar = true;
  int without_lidar_min_updates = 6;
  // The camera as a cue to motion (JudgeMotion, camera_stage.hpp): a track whose features stand
  // still against the static scene (v_scene within still_chi2 of zero, χ²₃ 99 %) while the camera
  // rejects its velocity (beyond still_reject_chi2, χ²₃ 99.9 %) is not reported moving that frame.
  bool still_cue = true;
  double still_chi2 = 11.34;
  double still_reject_chi2 = 16.27;
};

// The nearest lidar return on each pixel of an image: its camera depth (CV_32F, +∞ where none)
// and the object it belongs to (CV_32S, −1: none). Built once per frame from all its returns.
struct NearestReturns {
  cv::Mat depth, label;
};
NearestReturns ProjectNearestReturns(const std::vector<Vec3>& points_world, const std::vector<int>& label, const Iso3& T_W_C,
                                     const CameraIntrinsics& K);

struct CameraView {
  const cv::Mat* gray = nullptr;        // 8-bit single channel
  Iso3 T_W_C = Iso3::Identity();        // camera pose at the image time
  std::vector<Vec3> object_points_world;  // the object's lidar points at the image time
  // The object's 2D detection in this image, when there is one: features are taken only inside it
  // (grown by roi_margin_px), which keeps a mask point that leaked onto the background out.
  std::optional<cv::Rect2d> roi;
  // The frame's returns on this image and which of them are this object's (`label`): where
  // another one nearer than the object's nearest return by occluder_margin_m lies, its features
  // are not the object's. Null: not known (no occlusion test).
  const NearestReturns* nearest = nullptr;
  int label = -1;
  // The uncertainty of this view's pose relative to the other view's; negative: two independent
  // INS poses (√2 × the options' per-pose σ).
  double relative_rotation_sigma_rad = -1;
  double relative_translation_sigma_m = -1;
};

struct CameraVelocity {
  bool valid = false;
  std::string reason;
  Vec3 v = Vec3::Zero();
  Mat3 covariance = Mat3::Identity() * 1e4;
  Vec3 depth_jacobian = Vec3::Zero();   // ∂v/∂ε for a relative error ε of the features' depths (see the .cpp)
  int features = 0;
  int levels = 0;                       // the pyramid's top level of the try that made it
  bool wider_mask = false;              // made by the second try's sparse_mask_radius_px
  // The features' motion against the static scene's flow, from the camera alone: where each
  // feature's point would be seen in image k had it stood still, and the velocity that explains
  // the tracked corners' offsets from there (SceneRelativeVelocity). Along the line of sight it
  // rests on the features' spread (an approaching object looms), so it is weak there.
  bool scene_valid = false;
  Vec3 v_scene = Vec3::Zero();
  Mat3 scene_covariance = Mat3::Identity() * 1e4;
};

// The least-squares velocity v of points X_i (world, seen at a_i in image k−1 at depth d_i) whose
// corners are tracked to b_i in image k, dt later: b_i − π_k(X_i) = J_i v dt, J_i = ∂π_k/∂X at
// X_i. Its covariance: the residuals' scatter (floored at flow_sigma_px) through (Σ JᵀJ dt²)⁻¹,
// the relative depth error σ_ε (depth_sigma_rel, or the depth slope at the corner) through
// ∂v/∂ε, and as the camera velocity's the flow floor (undivided: shared errors) and the poses'
// noise. Fewer than 3 features: not valid.
struct SceneFeature {
  cv::Point2f a, b;
  double depth = 0, depth_sigma_rel = 0;
};
struct SceneVelocity {
  bool valid = false;
  Vec3 v = Vec3::Zero();
  Mat3 covariance = Mat3::Identity() * 1e4;
};
SceneVelocity SceneRelativeVelocity(const std::vector<SceneFeature>& features, const CameraView& prev, const CameraView& cur,
                                    const CameraIntrinsics& K, double dt, const CameraVelocityOptions& o);

// v_depth: a velocity (the lidar's, accurate radially) whose component along each feature's line
// of sight places the feature's 3D point on its ray in image k; its other components only seed
// the tracking, with the tangential σ seed_sigma_mps (m/s; it sets the pyramid's depth).
CameraVelocity EstimateCameraVelocity(const CameraView& prev, const CameraView& cur, const CameraIntrinsics& K,
                                      double dt_s, const Vec3& v_depth, const CameraVelocityOptions& options,
                                      double seed_sigma_mps = 0);

// The pyramid levels that reach `reach_sigmas` × seed_sigma_px from the seed (options above).
int PyramidLevels(double seed_sigma_px, const CameraVelocityOptions& options);

// One object's camera measurement to make: its two views, the time between the images, v_depth
// and the σ of its tangential components.
struct CameraRequest {
  CameraView prev, cur;
  double dt_s = 0;
  Vec3 v_depth = Vec3::Zero();
  double seed_sigma_mps = 0;
  // The wider second try (sparse_mask_radius_px) allowed: not without a lidar velocity, where
  // only the prediction gates the result and the features must be surely the object's.
  bool second_try_wider = true;
};

// The camera stage of a frame: every object's EstimateCameraVelocity, the objects in parallel
// (each result depends only on its own request, so the output does not depend on the scheduling).
std::vector<CameraVelocity> EstimateCameraVelocities(const std::vector<CameraRequest>& requests, const CameraIntrinsics& K,
                                                     const CameraVelocityOptions& options);

}  // namespace lidvel::fusion
