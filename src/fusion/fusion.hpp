#pragma once
// Lidar–camera velocity fusion (SPEC §3.5). The camera informs only the tangential plane, B v
// with B (2×3) an orthonormal basis orthogonal to the radial unit vector r; in information form
//   Σ_f = (Σ_l⁻¹ + Bᵀ(BΣ_cBᵀ)⁻¹B)⁻¹,  v_f = Σ_f (Σ_l⁻¹ v_l + Bᵀ(BΣ_cBᵀ)⁻¹ B v_c).
// When the lidar's radial–tangential cross-covariance is zero this is the paper's
// K = Σ_l⊥(Σ_l⊥ + Σ_c⊥)⁻¹, v_f⊥ = v_l⊥ + K(v_c⊥ − v_l⊥), radial from the lidar, with the fused
// tangential covariance (I − K)Σ_l⊥ (the published code has the sign wrong).
#include <Eigen/Core>

#include "geometry/so3.hpp"

namespace lidvel::fusion {

struct Gaussian3 {
  Vec3 mean = Vec3::Zero();
  Mat3 covariance = Mat3::Identity();
};

// Orthonormal basis (rows) of the plane orthogonal to the unit vector r.
Eigen::Matrix<double, 2, 3> TangentBasis(const Vec3& r);

Gaussian3 FuseInformation(const Gaussian3& lidar, const Gaussian3& camera, const Vec3& radial);
// The camera alone as a 3-D measurement: its tangential part B v_c with covariance BΣ_cBᵀ, and
// along the line of sight its seed with σ `radial_sigma_mps` (100 m/s: no information) — the
// limit of FuseInformation as the lidar's information goes to zero, kept finite for the filter.
Gaussian3 AcrossTheLineOfSight(const Gaussian3& camera, const Vec3& radial, double radial_sigma_mps = 100.0);
// The lidar's joint (v, ω) — ω the turn rate about the vertical through the box centre — with the
// camera's velocity of the surface its features lie on, r (horizontal) from the centre: the camera
// sees B (v + ω ẑ×r). Information form as above with H = [B, B ẑ×r]; with r = 0 it is the above
// for v. The camera's surface velocity then informs ω against the lidar's centre velocity.
struct Gaussian4 {
  Eigen::Vector4d mean = Eigen::Vector4d::Zero();      // vx, vy, vz, ω
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();
};
Gaussian4 FuseWithYawRate(const Gaussian4& lidar, const Gaussian3& camera_surface, const Vec3& radial, const Vec3& lever);
// The paper's formulation, for comparison: radial from the lidar, tangential by the gain K.
Gaussian3 FusePaper(const Gaussian3& lidar, const Gaussian3& camera, const Vec3& radial);

}  // namespace lidvel::fusion
