#include "velocity/scan_window.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidvel::velocity {

bool LooksRotating(const PointCloud& cloud, double frame_span_s) {
  if (cloud.size() < 100 || !(frame_span_s > 0)) return false;
  constexpr int kBins = 720;
  std::vector<double> lo(kBins, std::numeric_limits<double>::infinity()), hi(kBins, -std::numeric_limits<double>::infinity());
  std::vector<int> count(kBins, 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Vec3& p = cloud.xyz[i];
    if (!(p.head<2>().squaredNorm() > 1e-6) || !std::isfinite(cloud.t[i])) continue;
    const double az = std::atan2(p.y(), p.x());   // (−π, π]
    const int b = std::clamp(static_cast<int>((az + M_PI) / (2 * M_PI) * kBins), 0, kBins - 1);
    lo[b] = std::min(lo[b], cloud.t[i]);
    hi[b] = std::max(hi[b], cloud.t[i]);
    ++count[b];
  }
  std::vector<double> spread;
  for (int b = 0; b < kBins; ++b)
    if (count[b] >= 3) spread.push_back(hi[b] - lo[b]);
  if (spread.size() < 10) return false;
  std::nth_element(spread.begin(), spread.begin() + static_cast<long>(spread.size() / 2), spread.end());
  return spread[spread.size() / 2] < 0.1 * frame_span_s;
}

void ScanWindow::Push(WindowFrame f, int frames) {
  frames_.push_back(std::move(f));
  while (!frames_.empty() && static_cast<int>(frames_.size()) > frames - 1) frames_.pop_front();
}

int ScanWindow::AppendTo(double t0, double max_age_s, std::vector<Vec3>& P, std::vector<double>& dt) const {
  int used = 0;
  for (const WindowFrame& f : frames_) {
    if (!(f.t0 < t0) || f.t0 < t0 - max_age_s) continue;
    ++used;
    const double shift = f.t0 - t0;
    P.insert(P.end(), f.points.begin(), f.points.end());
    for (double x : f.dt) dt.push_back(shift + x);
  }
  return used;
}

}  // namespace lidvel::velocity
