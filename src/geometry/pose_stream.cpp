#include "geometry/pose_stream.hpp"

#include <algorithm>
#include <fmt/format.h>

#include "common/error.hpp"

namespace lidvel {

// Timestamps are printed with 9 decimals in the files; a query this close to the ends of the
// stream is inside it, not an extrapolation.
constexpr double kTimeEpsilon = 1e-9;

PoseStream::PoseStream(std::vector<StampedPose> samples) : samples_(std::move(samples)) {
  for (size_t i = 1; i < samples_.size(); ++i)
    if (!(samples_[i].t > samples_[i - 1].t))
      throw RangeError(fmt::format("pose stream: sample {} at t={:.9f} is not after sample {} at t={:.9f}",
                                   i, samples_[i].t, i - 1, samples_[i - 1].t));
}

void PoseStream::Append(const std::vector<StampedPose>& more) {
  for (const StampedPose& p : more) {
    if (!samples_.empty() && !(p.t > samples_.back().t))
      throw RangeError(fmt::format("pose stream: appended sample at t={:.9f} is not after the last at t={:.9f}", p.t,
                                   samples_.back().t));
    samples_.push_back(p);
  }
}

bool PoseStream::Covers(double t) const {
  return !samples_.empty() && t >= samples_.front().t - kTimeEpsilon &&
         t <= samples_.back().t + kTimeEpsilon;
}

Iso3 PoseStream::At(double t) const {
  if (!Covers(t))
    throw RangeError(samples_.empty()
                         ? std::string("pose stream is empty")
                         : fmt::format("pose requested at t={:.9f}, outside the pose stream [{:.9f}, {:.9f}]",
                                       t, samples_.front().t, samples_.back().t));
  if (samples_.size() == 1) return samples_.front().T;
  auto it = std::upper_bound(samples_.begin(), samples_.end(), t,
                             [](double v, const StampedPose& p) { return v < p.t; });
  if (it == samples_.begin()) return samples_.front().T;
  if (it == samples_.end()) return samples_.back().T;
  const StampedPose& a = *(it - 1);
  const StampedPose& b = *it;
  return Interpolate(a.T, b.T, (t - a.t) / (b.t - a.t));
}

namespace {

// T_b moved on by `ahead` seconds at the velocity that took T_a to T_b in dt.
Iso3 Continue(const Iso3& T_a, const Iso3& T_b, double dt, double ahead) {
  const double s = ahead / dt;
  Iso3 T = Iso3::Identity();
  T.linear() = T_b.linear() * ExpSO3(s * LogSO3(T_a.linear().transpose() * T_b.linear()));
  T.translation() = T_b.translation() + s * (T_b.translation() - T_a.translation());
  return T;
}

}  // namespace

std::vector<StampedPose> ExtrapolateEnds(std::vector<StampedPose> samples, double before_s, double after_s) {
  const size_t n = samples.size();
  if (n < 2) return samples;
  const StampedPose first{samples[0].t - before_s, Continue(samples[1].T, samples[0].T, samples[1].t - samples[0].t, before_s)};
  const StampedPose last{samples[n - 1].t + after_s,
                         Continue(samples[n - 2].T, samples[n - 1].T, samples[n - 1].t - samples[n - 2].t, after_s)};
  samples.insert(samples.begin(), first);
  samples.push_back(last);
  return samples;
}

}  // namespace lidvel
