#pragma once
// Lidar velocity (SPEC §3.3): the velocity v that makes an object's points, each moved back by
// Δt_i v, collapse onto one crisp surface.
//
// The paper's cost is the variance of the corrected points in every voxel plus that of the whole
// object, E(v) = Σ_S ω_S Σ_{i∈S} w_i ‖(P_i − Δt_i v) − c_S(v)‖². It is quadratic in v, so each
// pass is a linear solve with the sets fixed; the corrected cloud is re-voxelised and the robust
// weights w_i updated (IRLS) between passes; the sets are redrawn only when their size changes, and
// a point's IRLS residual is its distance within its voxel. The last pass solves for the fixed
// point of "draw the voxels at u, solve" (the voxels follow the estimate along every surface; see
// the .cpp), with the sandwich (JᵀJ)⁻¹(Σ g_i g_iᵀ)(JᵀJ)⁻¹ as the solve's noise — JᵀJ of an
// isotropic cost is a multiple of I, the residuals are not: along a surface they hold where the
// scan happened to hit, across it only range noise — and v_z = 0 ± vertical_prior_sigma_mps.
//
// The `planar` cost (beyond the paper) keeps only the part of each residual along its voxel's
// surface normal, (n_Sᵀ((P_i − Δt_i v) − c_S))², so the along-surface scan pattern can no longer
// masquerade as motion; the covariance σ̂²(JᵀJ)⁻¹ — directional, as JᵀJ = Σ δt² n nᵀ — says which
// directions the visible surfaces really constrain. A weak prior around the guess keeps the passes
// defined; what is reported leaves it out (a direction no surface constrains is reported as
// unconstrained, not as the guess), and no planar patch at all is no measurement.
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel::velocity {

enum class Loss { kNone, kHuber, kCauchy };
enum class Cost { kVariance, kPlanar };

struct LidarVelocityOptions {
  Cost cost = Cost::kPlanar;
  double voxel_size_m = 0.25;        // the finest voxels (planar: smallest adaptive cell; variance: the grid after pass 1)
  double coarse_voxel_size_m = 2.0;  // first pass: larger than the smear of a fast object
  double global_weight = 1.0;        // ω of the whole-object set relative to each voxel
  int passes = 5;
  Loss loss = Loss::kHuber;
  double loss_scale_m = 0.3;         // variance residuals (spread within a voxel)
  double planar_loss_scale_m = 0.06; // point-to-plane residuals (≈ 3σ of the range noise)
  double planarity_ratio = 0.05;     // voxel is planar when λ_min < ratio · λ_mid ...
  double min_plane_extent_m = 0.05;  // ... and its second axis spans this much (a scan line is no plane)
  // A planar cell's spread across its plane must stay within this many range-noise σ (χ² 99 %
  // bound for its point count), from the third pass on (the last, with fewer passes); 0: the ratio
  // test alone. The σ is `range_noise_m`: set it to the sensor's.
  double plane_thickness_sigmas = 1.0;
  bool decorrelate_time = true;      // regress out the in-plane position from δt (see the .cpp)
  // Prior on the velocity around the initial guess: horizontal σ (weak: it only keeps directions
  // no visible surface constrains defined, and the covariance then says so) and vertical σ
  // around 0 (objects on the ground; ≤ 0 disables the vertical prior).
  double prior_sigma_mps = 5.0;
  double vertical_prior_sigma_mps = 0.3;
  double range_noise_m = 0.02;       // floor of the residual σ used for the planar covariance
  int min_points = 20;               // fewer object points: no estimate
  int min_voxel_points = 4;
  int min_plane_points = 8;         // a voxel needs this many points for its normal
  // A patch counts only when this many scan passes (runs of point times without a gap longer
  // than pass_gap_s) cross it: two lines at two heights fit a plane and a normal velocity exactly.
  int min_plane_passes = 3;
  double pass_gap_s = 1e-3;
  double min_time_span_s = 0.01;     // points spanning less time carry no velocity
  // Scale on the covariance σ̂²(JᵀJ)⁻¹: the planar model ignores the errors of the partition and
  // of the IRLS weights. With `normal_sigma_rad`, calibrated on the simulator's single-frame
  // errors and the tracks' NEES (README, "Covariance calibration").
  double covariance_inflation = 3.0;
  // The same scale for the variance cost's fixed-point covariance: its noise model treats the
  // returns as independent, the scan passes' are not. Fitted on the calibration drives
  // (scenarios/calibration; docs/experiments.md), not on the library.
  double variance_covariance_inflation = 20.0;
  double covariance_floor_mps = 0.0;       // isotropic σ added to the covariance (0: off)
  // σ of a patch normal's model error (a car's side is not flat): it turns the patch's sliding
  // along itself into apparent normal motion, added to the covariance through the solve.
  double normal_sigma_rad = 0.04;
  double covariance_speed_fraction = 0.0;  // ... and a σ of this fraction of the horizontal speed (0: off)
  // Without a guess (a new track), the planar cost starts from a search over horizontal
  // velocities for the one that leaves the fewest occupied small voxels (the crispest cloud).
  double search_max_speed_mps = 30.0;
  double search_voxel_m = 0.15;
  // A solution faster than this (horizontally) is no measurement: a few patches that leave a
  // direction unconstrained can throw the solve far from its prior (a head-on car's front and
  // bonnet at 45 m gave 91 m/s sideways, and its along-the-road part with a σ of 0.5 m/s, 5 m/s
  // off). 70 m/s is 250 km/h, beyond any road user. 0: no bound.
  double max_speed_mps = 70.0;
  // Beyond the paper: the object's yaw rate ω about the vertical through its centre (the box
  // centre at t0), estimated with v by the planar cost. A patch S moves along its normal at
  // n·v + ω ℓ_S, ℓ_S = ẑ·((x̄_S − c) × n) its lever arm about the centre, and the corrected points
  // follow the rigid motion c + R(−ω Δt)(P − c − Δt v). ω is reported only when the returns
  // constrain it (σ_ω ≤ yaw_rate_max_sigma_radps); otherwise ω = 0 and v as without it.
  // A model choice as well: ω is kept only when it is significant, ω²/σ_ω² above
  // yaw_rate_significance_chi2 (χ²₁; 0: always) — a straight object keeps the translation-only
  // estimate of the last pass instead of one with an extra unknown it cannot constrain beyond its
  // noise. σ_ω includes the normals' model error (normal_sigma_rad) through the lever arms.
  bool yaw_rate = false;
  double yaw_rate_prior_sigma_radps = 1.0;   // keeps the passes defined; left out of what is reported
  double yaw_rate_max_sigma_radps = 0.15;
  // Fitted on scenarios/calibration/cal_turns.yaml (0, 4, 9, 16: fused v RMSE 0.251, 0.251, 0.298,
  // 0.376 m/s; lidar 0.287, 0.284, 0.320, 0.370), docs/turning.md.
  double yaw_rate_significance_chi2 = 4.0;
};

struct LidarVelocity {
  bool valid = false;
  std::string reason;                // why not valid
  Vec3 v = Vec3::Zero();             // world frame, m/s
  Mat3 covariance = Mat3::Identity() * 1e4;
  int points = 0, voxels = 0, planar_voxels = 0, passes = 0;
  int planes_used = 0;               // planar patches that entered the last pass
  double rms_residual_m = 0;
  // The yaw rate (options.yaw_rate): ω about the vertical through the centre, counter-clockwise
  // seen from above; v is then the velocity of that centre.
  bool yaw_rate_valid = false;       // the returns constrain ω
  double yaw_rate = 0;               // rad/s
  double yaw_rate_variance = 1e4;    // rad²/s² (Cov(v, ω): joint.velocity_yaw_covariance)
  // (v, ω) solved together whenever the returns constrain ω, significant or not, with their 4×4
  // covariance: what a filter that carries ω takes (tracker.kalman.turn_model) — feeding it only
  // the significant ω would bias it away from 0. Equal to the above when ω was kept.
  struct Joint {
    bool valid = false;
    Vec3 v = Vec3::Zero();
    Mat3 covariance = Mat3::Identity() * 1e4;
    Vec3 velocity_yaw_covariance = Vec3::Zero();
    double yaw_rate = 0, yaw_rate_variance = 1e4;
  } joint;
};

// points_world: ego-undistorted object points; dt_s: t_i − t0 per point; guess: the track's
// predicted velocity (without one, a coarse search finds the basin); centre: the object's centre
// at t0, the axis of its yaw rate (options.yaw_rate; without one, the corrected points' centroid).
LidarVelocity EstimateLidarVelocity(const std::vector<Vec3>& points_world, const std::vector<double>& dt_s,
                                    const LidarVelocityOptions& options, const std::optional<Vec3>& guess = std::nullopt,
                                    const std::optional<Vec3>& centre = std::nullopt);

// A point taken Δt after t0 carried back to t0 under the rigid planar motion (v of the centre c,
// yaw rate ω): c + R(−ω Δt)(P − c − Δt v); with ω = 0, P − Δt v.
inline Vec3 RigidCorrection(const Vec3& P, double dt, const Vec3& v, double omega, const Vec3& c) {
  const Vec3 r = P - c - dt * v;
  if (omega == 0) return c + r;
  const double a = -omega * dt, ca = std::cos(a), sa = std::sin(a);
  return c + Vec3(ca * r.x() - sa * r.y(), sa * r.x() + ca * r.y(), r.z());
}

// How many voxels of size `voxel_m` the points corrected with v (P_i − Δt_i v) occupy: the
// crispness of a candidate velocity, fewer is crisper.
int OccupiedVoxels(const std::vector<Vec3>& P, const std::vector<double>& dt, const Vec3& v, double voxel_m);

// The horizontal velocity (v_z = 0) whose correction leaves the fewest occupied voxels of size
// `voxel_m`: coarse-to-fine grid over |v_x − c_x|, |v_y − c_y| ≤ max_speed (c: `centre`'s
// horizontal part; ties go to the slower candidate), to 2, 0.5, 0.125 m/s with `levels` 1, 2, 3.
Vec3 SearchCrispestVelocity(const std::vector<Vec3>& P, const std::vector<double>& dt, double max_speed_mps, double voxel_m,
                            const Vec3& centre = Vec3::Zero(), int levels = 3);

// One solve of the paper's variance cost for a fixed partition into sets, with fixed per-point
// weights: the closed form and the Ceres (autodiff) formulation of the same cost, the reference
// the closed form is tested and benchmarked against.
struct PointSets {
  std::vector<std::vector<int>> sets;
  std::vector<double> set_weight;
  int global_set = -1;   // the index of the whole-object set, −1 without one
};

PointSets VoxelSets(const std::vector<Vec3>& points, double voxel_size_m, double global_weight, int min_points);
Vec3 SolveVarianceClosedForm(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& sets,
                             const std::vector<double>& w);
Vec3 SolveVarianceCeres(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& sets,
                        const std::vector<double>& w, const Vec3& v_init = Vec3::Zero());
double VarianceCost(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& sets,
                    const std::vector<double>& w, const Vec3& v);

}  // namespace lidvel::velocity
