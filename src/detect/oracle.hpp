#pragma once
// The oracle detector: simulated truth boxes with a strong detector's errors (SPEC §5 defaults:
// σ 0.10 m on the centre, 0.05 m on each size, 2° on the heading, no misses, no false alarms).
#include "detect/detector.hpp"
#include "geometry/trajectories.hpp"

namespace lidvel::detect {

struct OracleOptions {
  double center_sigma_m = 0.10;
  double size_sigma_m = 0.05;
  double heading_sigma_deg = 2.0;
  double miss_rate = 0.0;               // probability that a visible object is not reported
  double false_alarms_per_frame = 0.0;  // mean number of spurious boxes
  int min_points = 10;                  // an object with fewer returns in the frame is not visible
  uint64_t seed = 1;
};

class OracleDetector final : public Detector {
 public:
  OracleDetector(Trajectories truth, OracleOptions options) : truth_(std::move(truth)), options_(options) {}
  std::vector<Detection> Detect(const FrameContext& frame) override;
  std::string name() const override { return "oracle"; }

 private:
  Trajectories truth_;
  OracleOptions options_;
};

}  // namespace lidvel::detect
