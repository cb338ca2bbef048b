#pragma once
// Object undistortion (SPEC §3.7): P_is = P_i − (t_i − t_ref) v for each point of a tracked moving
// object (translation only, as in the paper), then the box re-fitted on the crisp points. With a
// yaw rate ω (beyond the paper), each point is also turned back about the vertical through the
// box centre c at t_ref: P_is = c + R(−ω Δt_i)(P_i − c − Δt_i v).
#include <vector>

#include "geometry/box.hpp"
#include "geometry/point_cloud.hpp"
#include "undistort/static_map.hpp"

namespace lidvel::undistort {

struct UndistortOptions {
  // frame_start: t0 (default); frame_end: t1; camera: t0 + camera_time_offset_s (the exposure).
  enum class Reference { kFrameStart, kFrameEnd, kCamera } reference = Reference::kFrameStart;
  double camera_time_offset_s = 0.0;
  double moving_speed_mps = 0.5;   // slower tracks are treated as static: no correction
  // ... and so are tracks whose speed is not significant: vᵀΣ⁻¹v below this χ²(2) value (99 %: 9.21).
  double moving_significance_chi2 = 9.21;
  // ... and so are tracks not surely faster than moving_speed_mps: the speed's lower bound, this
  // many σ of the speed (along the velocity) below it, is under moving_speed_mps (0: off). 1,
  // fitted on the calibration drives against 1.64 (which left slow objects smeared).
  double moving_speed_margin_sigma = 1.0;
  // A track is reported moving once both tests have held in this many of its frames in a row, and
  // static again once they have failed in as many (1: each frame by itself).
  int moving_frames = 1;
  // A cluster not corrected whose returns lie, at least half of them, inside a moving track's box
  // where it was at each return's time (a ghost copy clustered apart) is corrected with that track.
  bool absorb_fragments = true;
  // ... and so are the returns of no object inside the predicted box of a confirmed track claimed
  // moving that has missed its detection in at most this many frames in a row, this one included
  // (0: only the reported tracks').
  int absorb_coasting_frames = 2;
  StaticMapOptions static_map;   // … and not while it stands where the map has long been occupied
};

double ReferenceTime(const UndistortOptions& o, double t0, double t1);
// The speed's test of a moving claim: the horizontal velocity v (covariance P) surely faster than
// o.moving_speed_mps — |v| − moving_speed_margin_sigma × σ_|v| at least that, σ_|v|² = v̂ᵀ P v̂ — and
// significant, vᵀ P⁻¹ v ≥ o.moving_significance_chi2.
bool FastEnough(const Eigen::Vector2d& v, const Eigen::Matrix2d& P, const UndistortOptions& o);

// Moves the points `indices` of `cloud_world` (t relative to t0) to the reference time.
void UndistortPoints(PointCloud& cloud_world, const std::vector<int>& indices, double t0, double t_ref, const Vec3& v,
                     double yaw_rate = 0, const Vec3& centre_at_t_ref = Vec3::Zero());

// The points `indices` of `cloud_world` (t relative to t0) that lie inside a moving object's box
// where it was at each point's time: `box` is at t_ref and moves with v, turned onto v's heading
// (a moving road user's length lies along its motion; a box fitted to part of it can be turned
// off by tens of degrees), grown by `margin` and cut `ground_clear` above its bottom (the road).
std::vector<int> InsideSweptBox(const PointCloud& cloud_world, const std::vector<int>& indices, double t0, double t_ref,
                                const Box3& box, const Vec3& v, double margin, double ground_clear);

// The box of `prior` (heading, size) slid so that it holds the corrected points: along each axis,
// the smallest shift that puts the points' extent inside the box (a visible face stays on its face).
Box3 RefitBox(const Box3& prior, const std::vector<Vec3>& points);

}  // namespace lidvel::undistort
