#include "detect/detector.hpp"

#include <cmath>
#include <limits>

namespace lidvel::detect {

int NearestPredicted(const FrameContext& frame, const Vec3& centre) {
  int nearest = -1;
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < frame.predicted.size(); ++k) {
    const FrameContext::PredictedMotion& m = frame.predicted[k];
    const double d = (m.centre - centre).head<2>().norm();
    if (d <= m.radius_m && d < best) {
      best = d;
      nearest = static_cast<int>(k);
    }
  }
  return nearest;
}

Vec3 PredictedVelocityAt(const FrameContext& frame, const Vec3& centre) {
  const int k = NearestPredicted(frame, centre);
  return k >= 0 ? frame.predicted[static_cast<size_t>(k)].velocity : Vec3::Zero();
}

Box3 AtImageTime(const FrameContext& frame, const Box3& box, double t) {
  Box3 out = box;
  if (std::isfinite(frame.t_image)) out.bottom_center += (frame.t_image - t) * PredictedVelocityAt(frame, box.bottom_center);
  return out;
}

}  // namespace lidvel::detect
