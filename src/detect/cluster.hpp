#pragma once
// The model-free detector (default): ground removal by a RANSAC plane, Euclidean clustering,
// an oriented box per cluster (minimum-area rectangle of the footprint). Smeared objects come
// out as longer boxes; the tracker and the velocity stage handle the rest.
#include <Eigen/Core>
#include <optional>

#include "detect/detector.hpp"
#include "detect/ground.hpp"
#include "detect/occlusion.hpp"

namespace lidvel::detect {

enum class BoxFit { kMinArea, kLShape };

struct ClusterOptions {
  double max_range_m = 60.0;         // beyond, returns are too sparse to cluster reliably
  GroundOptions ground;              // the ground under each return (detect/ground.hpp)
  BoxFit box_fit = BoxFit::kMinArea;   // the footprint rectangle (detect/box_fit.hpp)
  double ground_threshold_m = 0.25;  // points this close above the ground plane are ground
  double max_height_m = 4.0;         // above the ground: drop (trees, signs, building tops)
  double cluster_tolerance_m = 0.6;  // Euclidean clustering neighbour distance ...
  double cluster_tolerance_per_m = 0.02;   // ... at least this × the range (0: fixed)
  double voxel_m = 0.1;              // ... between the means of the returns in voxels this size (0: the returns themselves)
  int min_points = 15;
  int max_points = 30000;
  // Box gates: what is bigger than a truck or a pole is not an object we track.
  // A cluster's box follows the visible part of the object: its centre wanders with the view.
  double center_sigma_m = 0.3;
  double center_sigma_along_m = 1.5;
  double max_length_m = 13.0, max_width_m = 3.5, min_height_m = 0.5, max_box_height_m = 4.3;
  // A car seen end-on returns its near face and, a gap of unlit hood or boot behind, its cabin:
  // two clusters at the same bearings. They are one object when one lies behind the other
  // (bearing intervals overlapping by this fraction of the narrower), at most merge_gap_m apart
  // in range, and their union still fits a car's footprint. merge_gap_m ≤ 0: no merging.
  double merge_gap_m = 2.0;
  double merge_bearing_overlap = 0.5;
  double merge_max_length_m = 5.5, merge_max_width_m = 2.3;
  // ... unless they lie on two tracks moving this differently (a pedestrian passing behind a
  // parked car's corner; 0: off).
  double merge_apart_speed_mps = 1.0;
  // A cluster lying on a predicted track is boxed with its returns carried to mid-frame by that
  // track's velocity (each by its own time): the box of the object, not of its smear along the
  // motion (issue 18). Off: the smeared cloud's box, as before.
  bool deskew_with_tracks = true;
  // A person's or a bicycle's footprint is small, and its minimum-area rectangle turns with the
  // view: a person's is nearly square (an L with equal legs ties with the rectangle along its
  // hypotenuse), up to 45° off its heading, and a bicycle's side is a thin frame and a rider.
  // A cluster whose rectangle is no longer than motion_heading_max_length_m (the detector's
  // cyclist/pedestrian bound), on a predicted track moving at least motion_heading_min_speed_mps,
  // and no wider across that track's direction of motion than motion_heading_max_width_m (a
  // vehicle's face is wider: best_view.vehicle_min_width_m), is boxed at the direction of motion.
  // motion_heading_max_length_m 0: off.
  double motion_heading_max_length_m = 2.6;
  double motion_heading_max_width_m = 1.4;
  double motion_heading_min_speed_mps = 1.0;
  // What something nearer hides of each cluster (detect/occlusion.hpp): which of its box's faces
  // (placements keep the others, best_view.hpp), and with occlusion.widen_hidden, whether the
  // cluster as a whole is hidden (its centre then as uncertain across as along).
  OcclusionOptions occlusion;
};

// The ground plane n·p + d = 0 (n up, unit) of a frame: RANSAC on the returns below the sensor,
// the normal within 15° of vertical; a flat plane 1.8 m below the sensor when that fails.
Eigen::Vector4d FitGroundPlane(const PointCloud& points_world, const Vec3& sensor_world, const ClusterOptions& options);

// The frame's ground: the RANSAC plane, or the grid model (options.ground.kind) over the
// clustering range.
GroundModel FitGround(const PointCloud& points_world, const Vec3& sensor_world, const ClusterOptions& options);

// The oriented box of one object's points (minimum-area rectangle of the footprint, standing on
// the plane under its centre or the grid's lowest ground under its points) at time t, or nothing
// when it fails the size gates of `options`. With `motion` (the velocity of the predicted track
// the points lie on), a small footprint is boxed at its direction of motion
// (ClusterOptions::motion_heading_*).
std::optional<Detection> FootprintBox(const std::vector<Vec3>& points, const GroundModel& ground, double t,
                                      const ClusterOptions& options, const Vec3& motion = Vec3::Zero());

// The returns `idx` of `cloud` (t relative to t0) as the cluster's points: carried to time
// t_mid − t0 with the velocity of the predicted track their centroid lies on, when there is one.
std::vector<Vec3> DeskewedCluster(const PointCloud& cloud, const std::vector<size_t>& idx, double t_mid_rel,
                                  const FrameContext& frame);

// Euclidean clusters of `points` (indices, each cluster ascending; largest first): chains of
// voxel means (voxel_m ≤ 0: of the points) no farther apart than tolerance_m. A dense car holds
// a thousand returns within the tolerance of each other; its voxels a few hundred.
// With range.per_m > 0 a mean's tolerance is the larger of tolerance_m and range.per_m × its
// distance from range.sensor (the returns thin out with range, and on a surface seen at a grazing
// angle, as a truck's side from behind, they are far apart); two means are joined within the
// smaller of their tolerances.
struct RangeTolerance {
  Vec3 sensor = Vec3::Zero();
  double per_m = 0;
};
std::vector<std::vector<size_t>> EuclideanClusters(const std::vector<Vec3>& points, double tolerance_m, double voxel_m,
                                                   const RangeTolerance& range = {});

// Merges, nearest first, the clusters (points, world frame) that are parts of one object seen
// along the sensor's rays (see ClusterOptions::merge_gap_m); `members`, when given, holds each
// cluster's point indices and is merged alike. With `frame`, two clusters on different predicted
// tracks whose velocities differ by merge_apart_speed_mps are two road users, not merged.
void MergeAlongRays(std::vector<std::vector<Vec3>>& clusters, const Vec3& sensor_world, const ClusterOptions& options,
                    std::vector<std::vector<size_t>>* members = nullptr, const FrameContext* frame = nullptr);

class ClusterDetector final : public Detector {
 public:
  explicit ClusterDetector(ClusterOptions options) : options_(options) {}
  std::vector<Detection> Detect(const FrameContext& frame) override;
  std::string name() const override { return "cluster"; }

 private:
  ClusterOptions options_;
};

}  // namespace lidvel::detect
