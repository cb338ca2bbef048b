#pragma once
// The χ²₂ gates of the pipeline (second sighting, recovery search, camera innovation): a 2D
// difference measured against its covariance.
#include <Eigen/Cholesky>
#include <Eigen/Core>

namespace lidvel {

constexpr double kChi2TwoDof999 = 13.8;   // χ² with 2 degrees of freedom at 99.9 %

// eᵀ S⁻¹ e, the squared Mahalanobis distance of e with covariance S.
inline double Mahalanobis2(const Eigen::Vector2d& e, const Eigen::Matrix2d& S) { return e.dot(S.ldlt().solve(e)); }

}  // namespace lidvel
