#include "fusion/klt.hpp"

#include <cmath>
#include <opencv2/video/tracking.hpp>

namespace lidvel::fusion {

KltTracks TrackForwardBackward(const cv::Mat& g0, const cv::Mat& g1, const std::vector<cv::Point2f>& p0,
                               const std::vector<cv::Point2f>& start, int window_px, int max_level, double fb_px) {
  KltTracks out;
  out.p1 = start;
  out.ok.assign(p0.size(), false);
  if (p0.empty()) return out;
  const cv::Size win(window_px, window_px);
  const cv::TermCriteria term(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  std::vector<uchar> s1, s2;
  std::vector<float> err;
  cv::calcOpticalFlowPyrLK(g0, g1, p0, out.p1, s1, err, win, max_level, term, cv::OPTFLOW_USE_INITIAL_FLOW);
  std::vector<cv::Point2f> back(p0.size());
  for (size_t i = 0; i < p0.size(); ++i) back[i] = out.p1[i] - (start[i] - p0[i]);
  cv::calcOpticalFlowPyrLK(g1, g0, out.p1, back, s2, err, win, max_level, term, cv::OPTFLOW_USE_INITIAL_FLOW);
  for (size_t i = 0; i < p0.size(); ++i)
    out.ok[i] = s1[i] && s2[i] && std::hypot(back[i].x - p0[i].x, back[i].y - p0[i].y) <= fb_px;
  return out;
}

}  // namespace lidvel::fusion
