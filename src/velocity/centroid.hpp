#pragma once
// The centroid-difference baseline (SPEC §4 `centroid`): an object's velocity as the displacement
// of its points' centroid between two frames. Also the inter-frame cue that `lidar_with_centroid`
// adds to the intra-frame estimate.
#include "geometry/so3.hpp"

namespace lidvel::velocity {

// (c − c_prev) / (t − t_prev); t > t_prev.
Vec3 CentroidVelocity(const Vec3& c_prev, double t_prev, const Vec3& c, double t);

// The intra-frame lidar estimate (v_lidar, its covariance) joined in information form with a
// centroid velocity of isotropic σ: the displacement sees the directions the intra-frame cost
// cannot (the aperture problem).
void CombineWithCentroid(const Vec3& v_lidar, const Mat3& covariance_lidar, const Vec3& v_centroid, double sigma_mps,
                         Vec3* v, Mat3* covariance);

}  // namespace lidvel::velocity
