#pragma once
// The camera's own motion between two images, from the static scene (an improvement over the
// paper, which takes it from the INS). The camera velocity of an object is the difference of two
// back-projections made with the camera poses of the two images, so any error of the relative
// pose goes straight into it: an INS with 1 cm / 0.02° of noise per pose puts 0.1–0.3 m/s of
// error on a car 15–50 m away, more than the flow itself. Here the relative pose is measured
// instead: corners on the static returns of image k−1 (depth from the lidar), tracked into image
// k by pyramidal Lucas–Kanade (forward–backward checked), then PnP from the INS
// guess: Levenberg–Marquardt with shrinking inlier gates, no minimal-set RANSAC (see the .cpp).
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "geometry/point_cloud.hpp"

namespace lidvel::fusion {

struct CameraEgoOptions {
  bool enabled = true;
  int max_corners = 300;
  double corner_quality = 0.01;
  double corner_min_distance_px = 12.0;   // spread the corners over the whole image
  double depth_radius_px = 2.0;           // a corner takes the depth of a static return this close
  double depth_consistency = 0.05;        // ... and only where the nearby returns agree to 5 %
  double min_depth_m = 2.0, max_depth_m = 80.0;
  int lk_window_px = 11;                  // on the half-resolution images
  int lk_levels = 3;
  double forward_backward_px = 0.5;      // full-resolution pixels
  double ransac_px = 1.0;
  int min_inliers = 40;                   // fewer: keep the INS poses
  double max_correction_deg = 1.0;        // a PnP result this far from the INS is not trusted
  double max_correction_m = 0.3;
  // Floors of the measured relative pose's uncertainty, for the camera velocity's covariance; above
  // them, each frame's own from the PnP (the inliers' reprojection σ through the Jacobian).
  double relative_rotation_sigma_deg = 0.005;
  double relative_translation_sigma_m = 0.003;
};

struct CameraEgoMotion {
  bool valid = false;
  std::string reason;
  Iso3 T_W_Ccur = Iso3::Identity();   // the current camera pose, relative to the previous one
  int inliers = 0;
  // The PnP's own uncertainty: σ² (JᵀJ)⁻¹ with σ the inliers' reprojection RMS, its rotation and
  // translation blocks' largest axes (a pitch and a vertical shift trade off on far corners).
  double rotation_sigma_rad = 0, translation_sigma_m = 0;
};

// prev_static_world: the static returns of frame k−1 (world frame, any time: they do not move);
// T_W_Cprev the INS pose of image k−1, T_W_Ccur_ins that of image k (the guess).
CameraEgoMotion EstimateCameraEgoMotion(const cv::Mat& gray_prev, const cv::Mat& gray_cur,
                                        const std::vector<Vec3>& prev_static_world, const Iso3& T_W_Cprev,
                                        const Iso3& T_W_Ccur_ins, const CameraIntrinsics& K, const CameraEgoOptions& o);

}  // namespace lidvel::fusion
