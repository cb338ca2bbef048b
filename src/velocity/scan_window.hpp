#pragma once
// The lidar estimate over several frames (the paper's §IV-D, for rotating lidars): a spinning
// scanner sees a car once per turn, within a few milliseconds, so one frame holds no intra-frame
// motion to measure. The object points of the last N frames, each with its absolute time, enter
// the velocity estimator together; the current frame alone is corrected. On an oscillating lidar
// two frames (beyond the paper) double the returns and the time the faces are seen to move.
#include <deque>
#include <vector>

#include "geometry/point_cloud.hpp"

namespace lidvel::velocity {

// Rotating or oscillating, told from one frame in the lidar frame: a rotating lidar sees each
// azimuth once per turn, within a small fraction of the frame; an oscillating one (Livox) comes
// back to it across the whole frame. The median time spread of the points within 0.5° azimuth
// bins below a tenth of the frame span means rotating. Fewer than 100 points: not rotating.
bool LooksRotating(const PointCloud& cloud_lidar, double frame_span_s);

// One frame of a track's window: its object points (ego-undistorted, world frame) and their
// times relative to that frame's start t0.
struct WindowFrame {
  double t0 = 0;
  std::vector<Vec3> points;
  std::vector<double> dt;
};

// A track's last frames, oldest first, at most `frames − 1` of them (the current frame makes N).
// Which of them join an estimate is decided by their age there (AppendTo): a frame the track
// missed leaves a gap, not a stale cloud.
class ScanWindow {
 public:
  void Push(WindowFrame f, int frames);
  // Appends the points of the window's frames that started within max_age_s before t0 to P, and
  // their times relative to t0 to dt; returns the number of frames appended.
  int AppendTo(double t0, double max_age_s, std::vector<Vec3>& P, std::vector<double>& dt) const;
  size_t size() const { return frames_.size(); }

 private:
  std::deque<WindowFrame> frames_;
};

}  // namespace lidvel::velocity
