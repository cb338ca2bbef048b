#pragma once
// Pyramidal Lucas–Kanade with a forward–backward check, started from predicted positions: the
// camera velocity (objects) and the camera ego-motion (static scene) track the same way.
#include <opencv2/core.hpp>
#include <vector>

namespace lidvel::fusion {

struct KltTracks {
  std::vector<cv::Point2f> p1;   // where each point went in image 1
  std::vector<bool> ok;          // both ways converged and the way back returned within the tolerance
};

// Tracks p0 from g0 into g1 starting at `start` (a prediction), then back from the result starting
// from the same displacement reversed — not from p0, which would make the check pass by
// construction. max_level: the pyramid's top level (0: no pyramid).
KltTracks TrackForwardBackward(const cv::Mat& g0, const cv::Mat& g1, const std::vector<cv::Point2f>& p0,
                               const std::vector<cv::Point2f>& start, int window_px, int max_level,
                               double forward_backward_px);

}  // namespace lidvel::fusion
