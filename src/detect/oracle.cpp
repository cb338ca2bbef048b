#include "detect/oracle.hpp"

#include <cmath>

#include "common/rng.hpp"

namespace lidvel::detect {

std::vector<Detection> OracleDetector::Detect(const FrameContext& f) {
  std::vector<Detection> out;
  const double t_mid = 0.5 * (f.t0 + f.t1);
  const CounterRng rng(options_.seed, static_cast<uint64_t>(f.frame) + 1);
  const PointCloud& pts = *f.points_world;
  for (int id : truth_.ids()) {
    const auto s = truth_.At(id, t_mid);
    if (!s) continue;
    // Visible: enough returns on the object, each compared with the true box at its own time.
    int inside = 0;
    for (size_t i = 0; i < pts.size() && inside < options_.min_points; ++i) {
      Box3 b = s->box;
      b.bottom_center += (f.t0 + pts.t[i] - t_mid) * s->velocity;
      inside += b.Contains(pts.xyz[i], 0.05) && pts.xyz[i].z() - b.bottom_center.z() > 0.15;
    }
    if (inside < options_.min_points) continue;
    const uint64_t k = static_cast<uint64_t>(id);
    if (rng.Uniform(k, 0) < options_.miss_rate) continue;
    Detection d;
    d.t = t_mid;
    d.cls = s->cls;
    d.box = s->box;
    d.box.bottom_center += options_.center_sigma_m * Vec3(rng.Normal(k, 1), rng.Normal(k, 2), rng.Normal(k, 3));
    d.box.yaw = WrapAngle(d.box.yaw + options_.heading_sigma_deg * kDegToRad * rng.Normal(k, 4));
    d.box.l = std::max(0.1, d.box.l + options_.size_sigma_m * rng.Normal(k, 5));
    d.box.w = std::max(0.1, d.box.w + options_.size_sigma_m * rng.Normal(k, 6));
    d.box.h = std::max(0.1, d.box.h + options_.size_sigma_m * rng.Normal(k, 7));
    d.score = 0.9;
    out.push_back(d);
  }
  // False alarms: car-sized boxes on random returns of the frame.
  const int n_false = static_cast<int>(std::floor(options_.false_alarms_per_frame + rng.Uniform(1u << 30, 0)));
  for (int j = 0; j < n_false && !pts.empty(); ++j) {
    const uint64_t k = (1ull << 31) + static_cast<uint64_t>(j);
    const size_t i = static_cast<size_t>(rng.Uniform(k, 0) * static_cast<double>(pts.size())) % pts.size();
    Detection d;
    d.t = t_mid;
    d.cls = "car";
    d.box.bottom_center = Vec3(pts.xyz[i].x(), pts.xyz[i].y(), 0.0);
    d.box.yaw = rng.Uniform(k, 1, -3.14159, 3.14159);
    d.box.l = 4.5;
    d.box.w = 1.8;
    d.box.h = 1.5;
    d.score = 0.3;
    out.push_back(d);
  }
  return out;
}

}  // namespace lidvel::detect
