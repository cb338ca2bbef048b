#pragma once
// Ego-motion undistortion (SPEC §3.1): every point to the world with the vehicle pose at its own
// time, P_i = T_W_B(t_i) T_B_L p'_i.
#include "geometry/point_cloud.hpp"
#include "geometry/pose_stream.hpp"

namespace lidvel::ego {

struct EgoOptions {
  // ins: the dataset's poses.csv. odometry: the lidar odometry (src/odometry/), world = the body
  // frame at the first frame's start; a dataset without poses.csv uses it whatever this says.
  enum class Source { kIns, kOdometry } source = Source::kIns;
  // per_point: T_W_B(t_i) interpolated between the bracketing INS samples.
  // frame_constant_velocity: the paper's model, one constant velocity between T_W_B(t0), T_W_B(t1).
  enum class Model { kPerPoint, kFrameConstantVelocity } model = Model::kPerPoint;
  // Local quadratic smoothing of the pose stream over this window (0: off). An INS pose carries
  // sample-to-sample noise that a velocity estimate over one frame differentiates; vehicle motion
  // is smooth over a fifth of a second, so the fit removes the noise and keeps the motion.
  double smoothing_window_s = 0.2;
};

// Each sample replaced by a least-squares quadratic in time through the samples within
// ±window/2 (translation per axis; rotation in the tangent space at the sample). Samples with
// fewer than `min_samples` neighbours in the window stay as they are (a pose per frame is not
// smoothed). window_s <= 0 returns the stream unchanged.
PoseStream SmoothPoses(const PoseStream& poses, double window_s, int min_samples = 7);

// Points of `cloud_lidar` (t relative to t0) to the world frame. Throws RangeError (naming the
// time) when the pose stream does not cover [t0, t1].
PointCloud ToWorld(const PointCloud& cloud_lidar, double t0, double t1, const PoseStream& T_W_B, const Iso3& T_B_L,
                   const EgoOptions& options = {});

}  // namespace lidvel::ego
