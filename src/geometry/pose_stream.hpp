#pragma once
// A stream of timestamped poses T_W_B(t) (the INS) with SE(3) interpolation between the
// bracketing samples. Asking for a time outside the stream is an error: a silent clamp would
// turn a gap in the INS log into a wrong undistortion.
#include <vector>

#include "geometry/so3.hpp"

namespace lidvel {

struct StampedPose {
  double t = 0;
  Iso3 T = Iso3::Identity();
};

class PoseStream {
 public:
  PoseStream() = default;
  explicit PoseStream(std::vector<StampedPose> samples);  // throws if times are not increasing

  // Extends the stream (a pose source that grows frame by frame, the odometry): the samples must
  // be in time order and after the last one (RangeError otherwise).
  void Append(const std::vector<StampedPose>& samples);

  bool Covers(double t) const;
  bool Covers(double t_begin, double t_end) const { return Covers(t_begin) && Covers(t_end); }
  Iso3 At(double t) const;  // throws RangeError outside [front, back]
  double begin_time() const { return samples_.front().t; }
  double end_time() const { return samples_.back().t; }
  bool empty() const { return samples_.empty(); }
  const std::vector<StampedPose>& samples() const { return samples_; }

 private:
  std::vector<StampedPose> samples_;
};

// The samples with one more at each end, `before_s` before the first and `after_s` after the last,
// continuing the motion between the two end samples at constant velocity (a pose stream sampled
// once per frame, whose frames start before the first sample or end after the last). Fewer than
// two samples: returned unchanged.
std::vector<StampedPose> ExtrapolateEnds(std::vector<StampedPose> samples, double before_s, double after_s);

}  // namespace lidvel
