#include "detect/file_detector.hpp"

#include <algorithm>
#include <cmath>

namespace lidvel::detect {

Box3 BoxFromCorners(const std::array<Vec3, 8>& c) {
  // Which face is the bottom: the one with the lower mean z.
  Vec3 f0 = Vec3::Zero(), f1 = Vec3::Zero();
  for (int i = 0; i < 4; ++i) {
    f0 += c[i] / 4.0;
    f1 += c[i + 4] / 4.0;
  }
  const bool lower_first = f0.z() <= f1.z();
  const int b = lower_first ? 0 : 4;
  const Vec3 e01 = c[b + 1] - c[b], e12 = c[b + 2] - c[b + 1];
  const double a = Vec3(e01.x(), e01.y(), 0).norm(), w = Vec3(e12.x(), e12.y(), 0).norm();
  Box3 box;
  const Vec3 along = a >= w ? e01 : e12;
  box.yaw = std::atan2(along.y(), along.x());
  box.l = std::max(a, w);
  box.w = std::min(a, w);
  box.h = std::abs(f1.z() - f0.z());
  const Vec3 bottom = lower_first ? f0 : f1;
  box.bottom_center = bottom;
  return box;
}

std::vector<Detection> FileDetector::Detect(const FrameContext& f) {
  std::vector<Detection> out;
  const auto it = boxes_.find(f.frame);
  if (it == boxes_.end()) return out;
  // A detector run on the frame's cloud describes it at mid-frame, like the others.
  const double t_mid = 0.5 * (f.t0 + f.t1);
  const Iso3 T_W_L = poses_->At(t_mid) * T_B_L_;
  for (const CornerBox& cb : it->second) {
    std::array<Vec3, 8> w;
    for (int i = 0; i < 8; ++i) w[i] = T_W_L * cb.corners[i];
    Detection d;
    d.box = BoxFromCorners(w);
    d.t = t_mid;
    d.cls = cb.cls;
    d.score = cb.score;
    out.push_back(d);
  }
  return out;
}

}  // namespace lidvel::detect
