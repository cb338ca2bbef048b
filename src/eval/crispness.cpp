#include "eval/crispness.hpp"

#include <cmath>
#include <memory>
#include <nanoflann.hpp>
#include <numbers>

namespace lidvel::eval {

namespace {

struct CloudAdaptor {
  const std::vector<Vec3>& pts;
  size_t kdtree_get_point_count() const { return pts.size(); }
  double kdtree_get_pt(size_t i, size_t d) const { return pts[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};

using Tree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, CloudAdaptor>, CloudAdaptor, 3>;

struct Indexed {
  explicit Indexed(const std::vector<Vec3>& p) : adaptor{p}, tree(3, adaptor, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    tree.buildIndex();
  }
  double NearestSq(const Vec3& q) const {
    size_t idx = 0;
    double d2 = 0;
    nanoflann::KNNResultSet<double> rs(1);
    rs.init(&idx, &d2);
    tree.findNeighbors(rs, q.data(), nanoflann::SearchParams());
    return d2;
  }
  CloudAdaptor adaptor;
  Tree tree;
};

}  // namespace

double CrispnessKernel(double d, const CrispnessOptions& o) {
  const double s2 = o.sigma_m * o.sigma_m;
  return std::pow(4.0 * std::numbers::pi * s2, -1.5) * std::exp(-d * d / (4.0 * s2)) / o.normaliser;
}

double Crispness(const std::vector<std::vector<Vec3>>& all, const CrispnessOptions& o) {
  std::vector<const std::vector<Vec3>*> clouds;
  for (const auto& c : all)
    if (!c.empty()) clouds.push_back(&c);
  const size_t T = clouds.size();
  if (T == 0) return 0.0;
  std::vector<std::unique_ptr<Indexed>> trees;
  for (const auto* c : clouds) trees.push_back(std::make_unique<Indexed>(*c));
  double total = 0;
  for (size_t i = 0; i < T; ++i)
    for (size_t j = 0; j < T; ++j) {
      double s = 0;
      for (const Vec3& p : *clouds[i]) s += CrispnessKernel(std::sqrt(trees[j]->NearestSq(p)), o);
      total += s / static_cast<double>(clouds[i]->size());
    }
  return total / static_cast<double>(T * T);
}

double WindowedCrispness(const std::vector<std::vector<Vec3>>& clouds, const CrispnessOptions& o) {
  if (clouds.empty()) return 0.0;
  const size_t W = static_cast<size_t>(std::max(1, o.window_frames));
  double sum = 0;
  int windows = 0;
  for (size_t a = 0; a < clouds.size(); a += W) {
    const size_t b = std::min(clouds.size(), a + W);
    std::vector<std::vector<Vec3>> win(clouds.begin() + a, clouds.begin() + b);
    sum += Crispness(win, o);
    ++windows;
  }
  return sum / windows;
}

double Chamfer(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  if (a.empty() || b.empty()) return 0.0;
  const Indexed ta(a), tb(b);
  double sa = 0, sb = 0;
  for (const Vec3& p : a) sa += std::sqrt(tb.NearestSq(p));
  for (const Vec3& p : b) sb += std::sqrt(ta.NearestSq(p));
  return 0.5 * (sa / a.size() + sb / b.size());
}

}  // namespace lidvel::eval
