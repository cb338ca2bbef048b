#include "odometry/threshold.hpp"

#include <algorithm>
#include <cmath>

namespace lidvel::odometry {

void AdaptiveThreshold::Update(const Iso3& dev) {
  const double theta = LogSO3(dev.linear()).norm();
  const double err = 2.0 * o_.max_range_m * std::sin(0.5 * theta) + dev.translation().norm();
  sum_sq_ += err * err;
  ++n_;
}

double AdaptiveThreshold::Value() const {
  if (n_ == 0) return std::max(o_.min_threshold_m, o_.initial_threshold_m);
  return std::max(o_.min_threshold_m, 3.0 * std::sqrt(sum_sq_ / n_));
}

}  // namespace lidvel::odometry
