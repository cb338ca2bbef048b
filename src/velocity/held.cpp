#include "velocity/held.hpp"

#include <cmath>
#include <unordered_set>

#include "geometry/voxel_key.hpp"

namespace lidvel::velocity {

Vec3 HeldVelocity(const std::vector<Vec3>& prev, const std::vector<Vec3>& cur, double dt, const HeldOptions& o) {
  if (prev.empty() || cur.empty() || dt <= 0) return Vec3::Zero();
  // Occupancy of the current cloud, dilated by one cell so that the score is smooth.
  std::unordered_set<uint64_t> occ;
  for (const Vec3& p : cur)
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) occ.insert(VoxelKey(p + o.voxel_m * Vec3(dx, dy, dz), o.voxel_m));
  auto score = [&](const Vec3& shift) {
    int s = 0;
    for (const Vec3& p : prev) s += static_cast<int>(occ.count(VoxelKey(p + shift, o.voxel_m)));
    return s;
  };
  // Centroid difference as the centre of the first, coarse level.
  Vec3 cp = Vec3::Zero(), cc = Vec3::Zero();
  for (const Vec3& p : prev) cp += p;
  for (const Vec3& p : cur) cc += p;
  Vec3 best = cc / cur.size() - cp / prev.size();
  best.z() = 0;
  int best_score = score(best);
  const double reach0 = std::min(o.max_speed_mps * dt, 3.0);
  double step = 0.25, reach = reach0;
  for (int level = 0; level < 3; ++level) {
    const Vec3 centre = best;
    const int k = static_cast<int>(std::ceil(reach / step));
    for (int ix = -k; ix <= k; ++ix)
      for (int iy = -k; iy <= k; ++iy) {
        const Vec3 s = centre + Vec3(ix * step, iy * step, 0);
        const int sc = score(s);
        if (sc > best_score || (sc == best_score && (s - centre).norm() < (best - centre).norm())) {
          best_score = sc;
          best = s;
        }
      }
    reach = 2 * step;
    step /= 5;
  }
  return best / dt;
}

}  // namespace lidvel::velocity
