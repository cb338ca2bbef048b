#pragma once
// The metrics of SPEC §4 on simulated data: per matched (object, frame) records and their
// summaries. Pure computation: the loading lives in io/eval_run.
#include <functional>
#include <string>
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::eval {

struct ObjectFrameRecord {
  std::string scenario;
  int frame = 0;
  int gt_id = 0;
  std::string cls;
  int track_id = -1;
  double range_m = 0;              // sensor to object centre at the reference time
  Vec3 v_est = Vec3::Zero(), v_gt = Vec3::Zero();
  Vec3 radial = Vec3::UnitX();     // unit vector sensor → object
  Mat3 covariance = Mat3::Identity();
  double iou = 0;                  // 3D IoU of the tracked box with the truth at t_ref
  double mpe = 0, mpe_raw = 0;     // point correction error, corrected and uncorrected (m)
  double cde = 0;                  // Chamfer distance to the truth-corrected cloud (m)
  double far_error = 0;            // mean point error of the fifth of its points farthest from the centre (m)
  double yaw_rate_est = 0, yaw_rate_gt = 0, yaw_rate_variance = 0;   // rad/s (the run's 0, 0 without a turn model)
  int points = 0;
  bool moving_claim = false;       // the track was reported as moving (its points corrected)
  int track_age = 0;               // frames since the track's first row in tracks.csv (0: its first frame)

  Vec3 error() const { return v_est - v_gt; }
  double radial_error() const { return error().dot(radial); }
  double tangential_error() const { return (error() - radial_error() * radial).norm(); }
  double nees() const;
};

struct ObjectSummary {
  std::string scenario;
  int gt_id = 0;
  std::string cls;
  int frames_visible = 0, frames_tracked = 0, id_switches = 0;
  double distance_est_m = 0, distance_gt_m = 0;
  double crisp_raw = 0, crisp_corrected = 0, crisp_truth = 0, crisp_track_aligned = 0;
  double integrated_distance_error() const {
    return distance_gt_m > 0 ? std::abs(distance_est_m - distance_gt_m) / distance_gt_m : 0.0;
  }
};

struct Summary {
  int n = 0;
  double v_rmse = 0, v_median = 0, v_rmse_radial = 0, v_rmse_tangential = 0;
  double mpe = 0, mpe_raw = 0, cde = 0, nees = 0, iou = 0;
};

Summary Summarize(const std::vector<ObjectFrameRecord>& records,
                  const std::function<bool(const ObjectFrameRecord&)>& keep = nullptr);

struct CrispSummary {
  int n = 0;
  double raw = 0, corrected = 0, truth = 0, track_aligned = 0, distance_error = 0;
};
CrispSummary SummarizeObjects(const std::vector<ObjectSummary>& objects,
                              const std::function<bool(const ObjectSummary&)>& keep = nullptr);

struct TrackingCounts {
  int gt_object_frames = 0;   // visible ground-truth objects summed over frames
  int matched = 0, misses = 0, false_positives = 0, id_switches = 0;
  // Issue 18's detection figures, within EvalOptions::near_range_m of the sensor: visible moving
  // objects after their warm-up and how many a track holds; the tracks reported as moving
  // (corrected) and how many of those hold no moving object; of those, the fragments: their
  // returns are mostly a moving object's that they do not hold — another track does, or none
  // holds enough of it (the rest are static things).
  int near_moving = 0, near_moving_found = 0, moving_claims = 0, moving_claims_false = 0, moving_claims_fragment = 0;
  double recall() const { return near_moving > 0 ? static_cast<double>(near_moving_found) / near_moving : 0.0; }
  double false_moving_fraction() const {
    return moving_claims > 0 ? static_cast<double>(moving_claims_false) / moving_claims : 0.0;
  }
  TrackingCounts& operator+=(const TrackingCounts& o);
  double mota() const {
    return gt_object_frames > 0 ? 1.0 - static_cast<double>(misses + false_positives + id_switches) / gt_object_frames : 0.0;
  }
};

}  // namespace lidvel::eval
