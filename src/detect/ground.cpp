#include "detect/ground.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace lidvel::detect {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

double PlaneZ(const Eigen::Vector4d& n, double x, double y) { return -(n.x() * x + n.y() * y + n.w()) / n.z(); }

}  // namespace

GroundModel GroundModel::FitGrid(const PointCloud& in, const Vec3& s, const Eigen::Vector4d& global, const GroundOptions& o) {
  GroundModel g(global);
  g.cell_ = o.cell_m;
  g.nx_ = g.ny_ = std::clamp(static_cast<int>(std::ceil(2 * o.extent_m / o.cell_m)), 1, 2048);   // beyond: the plane
  g.x0_ = s.x() - 0.5 * g.nx_ * g.cell_;
  g.y0_ = s.y() - 0.5 * g.ny_ * g.cell_;
  const size_t n = static_cast<size_t>(g.nx_) * static_cast<size_t>(g.ny_);
  // Each cell's robust lowest return: the (rank + 1)-th lowest (the highest of those kept).
  const int keep = std::max(1, o.rank + 1);
  std::vector<double> lows(n * static_cast<size_t>(keep), kInf);
  std::vector<int> count(n, 0);
  for (const Vec3& p : in.xyz) {
    const int c = g.Cell(p.x(), p.y());
    if (c < 0) continue;
    double* l = &lows[static_cast<size_t>(c) * static_cast<size_t>(keep)];
    double z = p.z();
    for (int k = 0; k < keep; ++k)
      if (z < l[k]) std::swap(z, l[k]);
    ++count[static_cast<size_t>(c)];
  }
  std::vector<double> low(n, kInf);
  for (size_t c = 0; c < n; ++c)
    if (count[c] > 0) low[c] = lows[c * static_cast<size_t>(keep) + static_cast<size_t>(std::min(count[c], keep) - 1)];
  // The lower envelope under the slope bound, over the cells within reach.
  const int r = static_cast<int>(std::floor(o.reach_m / o.cell_m));
  struct Offset { int dx, dy; double rise; };
  std::vector<Offset> offsets;
  for (int dy = -r; dy <= r; ++dy)
    for (int dx = -r; dx <= r; ++dx) {
      const double d = o.cell_m * std::hypot(dx, dy);
      if (d <= o.reach_m + 1e-9) offsets.push_back({dx, dy, o.max_grade * d});
    }
  g.ground_.assign(n, std::numeric_limits<double>::quiet_NaN());
  for (int cy = 0; cy < g.ny_; ++cy)
    for (int cx = 0; cx < g.nx_; ++cx) {
      const size_t c = static_cast<size_t>(cy) * static_cast<size_t>(g.nx_) + static_cast<size_t>(cx);
      if (count[c] == 0) continue;   // no return to classify here
      double best = kInf;
      for (const Offset& off : offsets) {
        const int x = cx + off.dx, y = cy + off.dy;
        if (x < 0 || y < 0 || x >= g.nx_ || y >= g.ny_) continue;
        best = std::min(best, low[static_cast<size_t>(y) * static_cast<size_t>(g.nx_) + static_cast<size_t>(x)] + off.rise);
      }
      g.ground_[c] = best;
    }
  return g;
}

int GroundModel::Cell(double x, double y) const {
  if (nx_ == 0) return -1;
  const double fx = (x - x0_) / cell_, fy = (y - y0_) / cell_;
  if (!(fx >= 0 && fy >= 0 && fx < nx_ && fy < ny_)) return -1;
  return static_cast<int>(fy) * nx_ + static_cast<int>(fx);
}

double GroundModel::GroundZ(double x, double y) const {
  const int c = Cell(x, y);
  if (c >= 0 && std::isfinite(ground_[static_cast<size_t>(c)])) return ground_[static_cast<size_t>(c)];
  return PlaneZ(global_, x, y);
}

double GroundModel::HeightAbove(const Vec3& p) const {
  const int c = Cell(p.x(), p.y());
  if (c >= 0 && std::isfinite(ground_[static_cast<size_t>(c)])) return p.z() - ground_[static_cast<size_t>(c)];
  return global_.head<3>().dot(p) + global_.w();
}

int GroundModel::cells_with_ground() const {
  return static_cast<int>(std::count_if(ground_.begin(), ground_.end(), [](double z) { return std::isfinite(z); }));
}

}  // namespace lidvel::detect
