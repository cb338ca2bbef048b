#pragma once
// The camera stage around EstimateCameraVelocity: what it remembers of a track's last image, the
// velocity that seeds the tracking, the request of one object, and the innovation gate that
// decides whether its measurement is fused.
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "fusion/camera_ego.hpp"
#include "fusion/camera_velocity.hpp"
#include "fusion/fusion.hpp"
#include "geometry/detection.hpp"

namespace lidvel::fusion {

// What the camera branch keeps of a track's last frame: the image and the object's returns.
struct CameraMemory {
  cv::Mat gray;
  Iso3 T_W_C = Iso3::Identity();
  double t = 0;
  // The object's returns as measured (world frame) and their times since that frame's t0: they
  // are carried to the image time with the best velocity known when they are used.
  std::vector<Vec3> points_world;
  std::vector<double> points_dt;
  std::optional<cv::Rect2d> roi;   // the 2D detection in that image, when there was one
  // That frame's returns on the image (shared by its objects) and which are this object's.
  std::shared_ptr<const NearestReturns> nearest;
  int label = -1;
};

// The previous frame's image and static returns, for the camera's own motion (camera_ego).
struct FrameMemory {
  cv::Mat gray;
  Iso3 T_W_C = Iso3::Identity();
  double t = 0;
  std::vector<Vec3> static_world;
};

std::optional<cv::Rect2d> RoiRect(const std::optional<Box2D>& box);

// The velocity that places the previous frame's returns at its image time and seeds the tracking:
// the lidar's along the line of sight `radial`, `v_track` across it: the established track's,
// where the camera has already measured it (the lidar's own tangential velocity is the poor one),
// or for a new track the lidar's (or the lidar's combined with the prediction, CombinedSeed).
Vec3 CameraSeedVelocity(const Vec3& v_lidar, const Vec3& radial, const std::optional<Vec3>& v_track);

// The velocity a track not yet established is seeded with across the line of sight: the lidar's
// and the track's prediction combined in information form, so that a direction the returns
// leave unconstrained (a face seen edge-on) is the prediction's, not the lidar's noise.
Gaussian3 CombinedSeed(const Gaussian3& lidar, const Gaussian3& predicted);

// The largest σ of a velocity covariance across the line of sight `radial` (m/s): the seed's
// uncertainty in the image, which sets the tracking pyramid's depth (CameraVelocityOptions).
double TangentialSigma(const Mat3& covariance, const Vec3& radial);

// One object's request: the previous view from the track's memory (its returns carried to t0 of
// that frame with v_seed), the current view with this frame's returns at t0. With `ego_motion`
// (measured between exactly these two images) the current pose and its uncertainty are the
// measured ones, floored by the options' σs.
CameraRequest MakeCameraRequest(const CameraMemory& previous, const cv::Mat& gray, const Iso3& T_W_C, double t0,
                                std::vector<Vec3> points_t0, std::optional<cv::Rect2d> roi, const Vec3& v_seed,
                                double seed_sigma_mps, const CameraEgoMotion* ego_motion, const CameraEgoOptions& ego_options);

// The innovation gate in the tangential plane (rows of B): a camera velocity that neither the
// lidar's nor (for an established track, `track` non-null) the track's prediction can explain —
// features on the background or an occluder, a wrong depth — is dropped, not fused. Gating on the
// prediction also breaks the loop of a misplaced mask feeding a wrong velocity.
struct VelocityEstimate {
  Vec3 v = Vec3::Zero();
  Mat3 covariance = Mat3::Identity();
};
bool CameraConsistent(const CameraVelocity& camera, const Eigen::Matrix<double, 2, 3>& B, const VelocityEstimate& lidar,
                      const VelocityEstimate* track, double gate_chi2);

// The camera's own word on motion (issue 18): whether the object's features move against the
// static scene's flow (CameraVelocity::v_scene, from the camera alone). kStill: they stand still
// (v_scene within still_chi2 of zero, χ²₃) and the camera rejects the track's velocity (beyond
// reject_chi2), a velocity it would have seen (the track's, at the camera's precision, as far from
// standing: a far object's looming is too weak to deny its motion along the line of sight);
// the track's motion is then the lidar's alone — a view that grows or changes as the ego
// passes, an alias — and it is not taken as motion this frame.
enum class CameraVerdict { kNone, kStill };
CameraVerdict JudgeMotion(const Gaussian3& scene, const VelocityEstimate& track, double still_chi2, double reject_chi2);

}  // namespace lidvel::fusion
