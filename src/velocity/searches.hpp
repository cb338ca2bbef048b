#pragma once
// When the lidar estimate started from a track's velocity guess cannot be trusted, the guess-free
// crispest-velocity search (EstimateLidarVelocity without a guess) may find the right basin. Three
// such moments, each with its own rule for when the search's result is taken.
#include <optional>
#include <vector>

#include "velocity/lidar_velocity.hpp"

namespace lidvel::velocity {

// A track's second sighting starts from two boxes' displacement only (`guess`, with horizontal
// covariance `guess_covariance_xy`): the search is taken when it stays within that displacement's
// own noise (χ²₂ 99.9 %; beyond, an alias of the scan pattern is likelier). Else `from_guess`.
LidarVelocity SecondSightingSearch(const std::vector<Vec3>& points_world, const std::vector<double>& dt_s,
                                   const LidarVelocityOptions& options, const LidarVelocity& from_guess, const Vec3& guess,
                                   const Eigen::Matrix2d& guess_covariance_xy);

// A young track's prediction rests on a few boxes, and a partial view that grows (a car seen from
// behind whose roof and bonnet come into view) moves their centres by more than the object moved:
// the estimate started from such a prediction can settle in the wrong basin, which then feeds the
// prediction. While the track is young the search runs too — on a 2 m/s grid within `reach_mps`
// of the prediction and at most 512 of the returns, estimated from there only when that start is
// already crisper (the whole speed range to 0.125 m/s on every return, and an estimate each time,
// made the lidar frame 80 % slower) — and is taken when its correction is crisper — leaves fewer
// occupied voxels of `options.search_voxel_m` — than both the prediction's
// (`guess`) and `from_guess`'s by the fraction `margin`, and its best-constrained horizontal
// direction (the smallest eigenvalue of its horizontal covariance) is better constrained than
// `from_guess`'s: the right basin collapses the returns onto their patches, and crispness along a
// face the motion slides along (a car's side) is the scan pattern's, not the motion's — a turning
// car or a walking person is no rigid translation either. *taken tells whether it was.
LidarVelocity YoungTrackSearch(const std::vector<Vec3>& points_world, const std::vector<double>& dt_s,
                               const LidarVelocityOptions& options, const LidarVelocity& from_guess, const Vec3& guess,
                               const std::optional<Vec3>& centre, double reach_mps, double margin, bool* taken);

// What the recovery search remembers of a track: its last search result and when it was made.
struct SearchMemory {
  int hits = 0;                     // the track's updates then: consecutive frames differ by one
  Vec3 v = Vec3::Zero();
  Mat3 covariance = Mat3::Identity();
};

// A track whose velocity is far off smears the returns beyond any plane, or onto the wrong one,
// and the estimate started from its prediction (`from_guess`) then finds nothing or contradicts
// the prediction (`track_v`, `track_covariance`): the prediction would stand. The search runs
// then, and is taken when it agrees with the track's previous search at most `window_updates`
// updates back (an alias of the scan pattern does not repeat from frame to frame). `memory` is
// the track's: updated whenever the search found a plane. *recovered tells whether it was taken.
LidarVelocity RecoverySearch(const std::vector<Vec3>& points_world, const std::vector<double>& dt_s,
                             const LidarVelocityOptions& options, const LidarVelocity& from_guess, const Vec3& track_v,
                             const Mat3& track_covariance, int track_hits, int window_updates,
                             std::optional<SearchMemory>& memory, bool* recovered);

}  // namespace lidvel::velocity
