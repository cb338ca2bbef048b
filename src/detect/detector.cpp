#include "detect/detector.hpp"

#include <cmath>
#include <limits>

namespace lidvel::detect {

Vec3 PredictedVelocityAt(const FrameContext& frame, const Vec3& centre) {
  Vec3 v = Vec3::Zero();
  double best = std::numeric_limits<double>::infinity();
  for (const FrameContext::PredictedMotion& m : frame.predicted) {
    const double d = (m.centre - centre).head<2>().norm();
    if (d <= m.radius_m && d < best) {
      best = d;
      v = m.velocity;
    }
  }
  return v;
}

Box3 AtImageTime(const FrameContext& frame, const Box3& box, double t) {
  Box3 out = box;
  if (std::isfinite(frame.t_image)) out.bottom_center += (frame.t_image - t) * PredictedVelocityAt(frame, box.bottom_center);
  return out;
}

}  // namespace lidvel::detect
