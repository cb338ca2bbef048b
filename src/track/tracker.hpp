#pragma once
// Multi-object tracking (SPEC §3.6): predicted boxes against detections by rotated-box 3D IoU,
// Hungarian assignment with a gate, birth after min_hits, death after max_age misses.
#include <optional>
#include <string>
#include <vector>

#include "geometry/detection.hpp"
#include "track/kalman.hpp"

namespace lidvel::track {

struct TrackerOptions {
  KalmanOptions kalman;
  double iou_threshold = 0.01;     // below: no match by overlap (AB3DMOT's 3D-IoU gate)
  double gate_distance_m = 2.5;    // fast or small objects may not overlap their prediction: centre gate
  int min_hits = 3;                // a track is reported after this many updates (AB3DMOT)
  // Deleted after this many frames without a detection. AB3DMOT's 2 lost the cluster detector's
  // occluded cars and started them again at rest; 4 fitted on the calibration drives (cluster:
  // v RMSE 0.864 → 0.807 m/s, recall 0.902 → 0.917; 3 as 2, 6 as 4; the oracle's unchanged).
  int max_age = 4;
  // Detections that overlap one confirmed track's predicted box, their centres inside it grown by
  // half merge_slack_m, are parts of that object (a cluster split at a gap in its returns, or by
  // the shadow of something in front: an end part's centre is as far out as its own half-length,
  // and the prediction is off by its error, a turning car's heading too): merged into one box
  // before association, when their union is no longer nor wider than the track's box plus
  // merge_slack_m. Conversely, one
  // detection holding the predicted centres of two or more confirmed, non-overlapping tracks
  // (grown by half the slack) and at least 1.5× the footprint of the largest is split into their
  // predicted boxes.
  bool merge_split_detections = true;
  double merge_slack_m = 1.0;
};

struct Track {
  int id = 0;
  std::string cls;
  KalmanBox kf;
  int hits = 1;
  int misses = 0;
  bool updated = true;             // matched in the current frame
  double last_update_t = 0;        // time of the last matched detection
  std::optional<KalmanBox> kf_before_predict{};  // the filter as the last update left it
};

class Tracker {
 public:
  explicit Tracker(TrackerOptions options) : o_(std::move(options)) {}

  void Predict(double t);
  // After Predict: the detections with the parts of one confirmed track's object merged (see
  // TrackerOptions::merge_split_detections); the others unchanged and in order.
  std::vector<Detection> MergeSplitDetections(std::vector<Detection> detections) const;
  // For each detection, the index of its track in tracks(), or -1.
  std::vector<int> Associate(const std::vector<Detection>& detections) const;
  // Updates matched tracks, starts tracks for unmatched detections (returns their indices in
  // tracks()), ages and deletes the rest.
  std::vector<int> Update(const std::vector<int>& association, const std::vector<BoxMeasurement>& measurements,
                          const std::vector<Detection>& detections);
  const std::vector<Track>& tracks() const { return tracks_; }
  std::vector<Track>& tracks() { return tracks_; }
  bool Reportable(const Track& t) const { return t.hits >= o_.min_hits; }

 private:
  TrackerOptions o_;
  std::vector<Track> tracks_;
  int next_id_ = 1;
};

}  // namespace lidvel::track
