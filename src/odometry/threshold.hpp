#pragma once
// The adaptive correspondence threshold of KISS-ICP (Vizzo et al. 2023, §III-C): how far the
// motion prediction typically misses the registered pose bounds where a true correspondence
// can lie. A pose error (R, t) moves a point at range r by at most 2 r sin(θ/2) + ‖t‖; the
// threshold is 3σ of that over the frames seen, σ² the mean of its squares.
#include "geometry/so3.hpp"
#include "odometry/odometry_options.hpp"

namespace lidvel::odometry {

class AdaptiveThreshold {
 public:
  explicit AdaptiveThreshold(const OdometryOptions& o) : o_(o) {}
  // The deviation of the registered pose from the prediction, T_pred⁻¹ T_registered. A frame in
  // which the vehicle hardly moved says nothing about the prediction (KISS-ICP's
  // min_motion_th): the caller leaves those out.
  void Update(const Iso3& model_deviation);
  double Value() const;

 private:
  OdometryOptions o_;
  double sum_sq_ = 0;
  int n_ = 0;
};

}  // namespace lidvel::odometry
