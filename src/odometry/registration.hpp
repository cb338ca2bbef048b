#pragma once
// Scan-to-map registration: point-to-plane ICP by Gauss–Newton with a robust kernel. Each
// keypoint's correspondence is its nearest map point within the threshold; where that point's
// voxel is a plane the residual is the distance along the plane's normal, nᵀ(T p − q), else the
// full 3D difference T p − q. The update is a left perturbation T ← exp(δ) T, δ = (δt, δθ), so the
// Jacobian of T p is [I, −[T p]×]. Each residual is weighted by the Geman–McClure kernel
// w(r) = κ² / (κ + r²)² (KISS-ICP's), κ the kernel scale.
#include <vector>

#include "odometry/odometry_options.hpp"
#include "odometry/voxel_map.hpp"

namespace lidvel::odometry {

struct RegistrationSummary {
  Iso3 T = Iso3::Identity();     // the registered pose: source frame to the map's
  int iterations = 0;
  int correspondences = 0;       // at the last iteration
  int planar = 0;                // of which point-to-plane
  bool converged = false;        // the update fell below the tolerance
};

// Priors on the registered pose, each with the information `weight` per axis in the units of the
// point residuals' (their kernel weight being 1 near zero): σ_point² / σ_prior²; a weight of 0 is
// no prior.
// - rotation (the gyro's): the residual log(R_priorᵀ R). With a forward-looking 81.7° field of
//   view, far structure ahead hardly tells a yaw from a sideways shift; the gyro does.
// - translation (the constant-velocity prediction's): the residual t − t_prior. Where the scene
//   leaves a direction weak (walls seen edge-on, a few boxes in view), the registration follows its
//   noise there; the vehicle's inertia does not.
// - sideways and vertical velocity (a wheeled vehicle's): the frame's displacement t − T0.t over
//   `span`, in the body frame at mid-frame (R_mid = R0 exp(½ log(R0ᵀ R))), has no y and z
//   component but the turn's ω × ℓ, ℓ the body origin seen from the rear axle (a car does not
//   move sideways; a point ahead of its rear axle does, in a turn). Without the gyro, a narrow
//   field of view trades a yaw for a sideways shift (structure 50 m ahead moves 8.7 cm for 0.1°
//   or for 8.7 cm); this breaks the tie.
struct PosePrior {
  Mat3 R = Mat3::Identity();
  double rotation_weight = 0;
  Vec3 t = Vec3::Zero();
  double translation_weight = 0;
  Iso3 T0 = Iso3::Identity();   // the frame's start pose
  double span_s = 0;
  Vec3 lever_m = Vec3::Zero();  // ℓ
  double lateral_weight = 0;
};

RegistrationSummary Register(const std::vector<Vec3>& source, const VoxelHashMap& map, const Iso3& initial,
                             double max_correspondence_m, double kernel_m, const OdometryOptions& o,
                             const PosePrior* prior = nullptr);

}  // namespace lidvel::odometry
