#include "odometry/imu.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "common/error.hpp"

namespace lidvel::odometry {

namespace {

// Times are printed with 9 decimals: a query this close to the first or last sample is inside.
constexpr double kTimeEpsilon = 1e-9;

size_t SegmentIndex(const std::vector<ImuSample>& s, double t) {
  const auto it = std::upper_bound(s.begin(), s.end(), t, [](double v, const ImuSample& x) { return v < x.t; });
  const size_t k = static_cast<size_t>(it - s.begin());
  return std::clamp<size_t>(k, 1, s.size() - 1) - 1;
}

}  // namespace

bool ImuCovers(const std::vector<ImuSample>& s, double t_a, double t_b) {
  return s.size() >= 2 && t_a >= s.front().t - kTimeEpsilon && t_b <= s.back().t + kTimeEpsilon;
}

Vec3 GyroAt(const std::vector<ImuSample>& s, double t) {
  if (!ImuCovers(s, t, t))
    throw RangeError(fmt::format("IMU rate requested at t={:.9f}, outside the IMU samples", t));
  const size_t k = SegmentIndex(s, t);
  const double u = std::clamp((t - s[k].t) / (s[k + 1].t - s[k].t), 0.0, 1.0);
  return (1 - u) * s[k].gyro + u * s[k + 1].gyro;
}

Mat3 IntegrateGyro(const std::vector<ImuSample>& s, double t_a, double t_b, const Vec3& bias) {
  if (!ImuCovers(s, std::min(t_a, t_b), std::max(t_a, t_b)))
    throw RangeError(fmt::format("IMU samples do not cover [{:.9f}, {:.9f}]", t_a, t_b));
  if (t_b < t_a) return IntegrateGyro(s, t_b, t_a, bias).transpose();
  Mat3 R = Mat3::Identity();
  double t = t_a;
  size_t k = SegmentIndex(s, t_a);
  while (t < t_b) {
    const double t_end = std::min(t_b, k + 1 < s.size() ? s[k + 1].t : t_b);
    if (t_end > t) {
      // Mean of the linear rate over [t, t_end] is the rate at its midpoint.
      const Vec3 w = GyroAt(s, 0.5 * (t + t_end)) - bias;
      R = R * ExpSO3(w * (t_end - t));
    }
    t = t_end;
    if (k + 2 >= s.size()) break;
    ++k;
  }
  return R;
}

}  // namespace lidvel::odometry
