#include "velocity/lidar_velocity.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>

#include "geometry/voxel_key.hpp"

namespace lidvel::velocity {

namespace {

std::vector<std::vector<int>> Voxelise(const std::vector<Vec3>& q, double h, int min_points) {
  std::vector<std::pair<uint64_t, int>> keyed(q.size());
  for (size_t i = 0; i < q.size(); ++i) keyed[i] = {VoxelKey(q[i], h), static_cast<int>(i)};
  std::sort(keyed.begin(), keyed.end());
  std::vector<std::vector<int>> out;
  for (size_t a = 0; a < keyed.size();) {
    size_t b = a;
    while (b < keyed.size() && keyed[b].first == keyed[a].first) ++b;
    if (static_cast<int>(b - a) >= min_points) {
      out.emplace_back();
      for (size_t k = a; k < b; ++k) out.back().push_back(keyed[k].second);
    }
    a = b;
  }
  return out;
}

double RobustWeight(Loss loss, double r, double k) {
  switch (loss) {
    case Loss::kNone: return 1.0;
    case Loss::kHuber: return r <= k ? 1.0 : k / r;
    case Loss::kCauchy: return 1.0 / (1.0 + (r / k) * (r / k));
  }
  return 1.0;
}

struct SetMeans {
  double W = 0, t = 0;
  Vec3 P = Vec3::Zero();
};

SetMeans Means(const std::vector<int>& set, const std::vector<Vec3>& P, const std::vector<double>& dt,
               const std::vector<double>& w) {
  SetMeans m;
  for (int i : set) {
    m.W += w[i];
    m.t += w[i] * dt[i];
    m.P += w[i] * P[i];
  }
  if (m.W > 0) {
    m.t /= m.W;
    m.P /= m.W;
  }
  return m;
}

// The scan passes over a set: runs of point times without a gap longer than `gap_s`.
int ScanPasses(const std::vector<int>& idx, const std::vector<double>& dt, double gap_s) {
  std::vector<double> t;
  t.reserve(idx.size());
  for (int i : idx) t.push_back(dt[i]);
  std::sort(t.begin(), t.end());
  int passes = t.empty() ? 0 : 1;
  for (size_t k = 1; k < t.size(); ++k) passes += t[k] - t[k - 1] > gap_s ? 1 : 0;
  return passes;
}

}  // namespace

PointSets VoxelSets(const std::vector<Vec3>& points, double h, double global_weight, int min_points) {
  PointSets s;
  s.sets = Voxelise(points, h, min_points);
  s.set_weight.assign(s.sets.size(), 1.0);
  if (global_weight > 0) {
    s.global_set = static_cast<int>(s.sets.size());
    s.sets.emplace_back(points.size());
    for (size_t i = 0; i < points.size(); ++i) s.sets.back()[i] = static_cast<int>(i);
    s.set_weight.push_back(global_weight);
  }
  return s;
}

Vec3 SolveVarianceClosedForm(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& S,
                             const std::vector<double>& w) {
  // ∂E/∂v = 0  ⇔  [Σ_S ω_S Σ_i w_i δt_i²] v = Σ_S ω_S Σ_i w_i δt_i δP_i, δ relative to the set's weighted means.
  double a = 0;
  Vec3 b = Vec3::Zero();
  for (size_t s = 0; s < S.sets.size(); ++s) {
    const SetMeans m = Means(S.sets[s], P, dt, w);
    for (int i : S.sets[s]) {
      const double d = dt[i] - m.t;
      a += S.set_weight[s] * w[i] * d * d;
      b += S.set_weight[s] * w[i] * d * (P[i] - m.P);
    }
  }
  return a > 0 ? Vec3(b / a) : Vec3::Zero();
}

double VarianceCost(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& S,
                    const std::vector<double>& w, const Vec3& v) {
  double e = 0;
  for (size_t s = 0; s < S.sets.size(); ++s) {
    const SetMeans m = Means(S.sets[s], P, dt, w);
    for (int i : S.sets[s]) e += S.set_weight[s] * w[i] * ((P[i] - m.P) - (dt[i] - m.t) * v).squaredNorm();
  }
  return e;
}

namespace {

// One pass of the paper's variance cost (closed form) and its sandwich covariance.
struct VariancePass {
  Vec3 v = Vec3::Zero();
  Mat3 covariance = Mat3::Identity();
  std::vector<double> residual;   // per point, the largest over its sets
  double rms = 0;
};

VariancePass SolveVariancePass(const std::vector<Vec3>& P, const std::vector<double>& dt, const PointSets& S,
                               const std::vector<double>& w) {
  const size_t n = P.size();
  VariancePass out;
  out.v = SolveVarianceClosedForm(P, dt, S, w);
  // JᵀJ = a I for the isotropic cost; the meat Σ g_i g_iᵀ carries the per-direction residuals.
  double a = 0, sq = 0, sw = 0;
  std::vector<Vec3> g(n, Vec3::Zero());
  out.residual.assign(n, 0.0);
  for (size_t s = 0; s < S.sets.size(); ++s) {
    const SetMeans m = Means(S.sets[s], P, dt, w);
    for (int i : S.sets[s]) {
      const double d = dt[i] - m.t;
      const Vec3 r = (P[i] - m.P) - d * out.v;
      a += S.set_weight[s] * w[i] * d * d;
      g[i] += S.set_weight[s] * w[i] * d * r;
      // The IRLS residual is the point's distance within its voxel: in the whole-object set every
      // point lies metres from the mean.
      if (static_cast<int>(s) != S.global_set) out.residual[i] = std::max(out.residual[i], r.norm());
      sq += w[i] * r.squaredNorm();
      sw += w[i];
    }
  }
  Mat3 meat = Mat3::Zero();
  for (const Vec3& gi : g) meat += gi * gi.transpose();
  out.covariance = meat / (a * a);
  out.rms = sw > 0 ? std::sqrt(sq / sw) : 0.0;
  return out;
}

}  // namespace

namespace {

struct PlanarSet {
  std::vector<int> idx;
  Vec3 normal;
  Vec3 axis_u, axis_w;   // in-plane axes
  Vec3 mean;             // of the corrected points
};

// Adaptive voxels: a voxel whose corrected points are planar is kept whole (a large flat patch
// is the strongest constraint); a non-planar one is split in eight, down to `min_size`.
// `thin`: whether a planar cell must also be as thin as the range noise explains.
void PartitionPlanar(const std::vector<Vec3>& q, const std::vector<double>& w, std::vector<int> idx, const Vec3& lo,
                     double size, double min_size, const LidarVelocityOptions& o, bool thin, std::vector<PlanarSet>& out) {
  if (static_cast<int>(idx.size()) < o.min_plane_points) return;
  double W = 0;
  Vec3 mean = Vec3::Zero();
  for (int i : idx) {
    W += w[i];
    mean += w[i] * q[i];
  }
  if (W <= 0) return;
  mean /= W;
  Mat3 C = Mat3::Zero();
  for (int i : idx) C += w[i] * (q[i] - mean) * (q[i] - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(C / W);
  const Vec3 ev = es.eigenvalues();
  // Thin as well as flat: a cell across two surfaces (a body side and the cabin set 6 cm back, a
  // panel and a wheel) passes the ratio test when it is large, and the sliding of those steps
  // through the scan passes reads as normal motion. Its spread across the plane must be what the
  // range noise explains (the χ² 99 % bound for its points).
  const double dof = std::max(1.0, static_cast<double>(idx.size()) - 3.0);
  const double max_var = thin ? o.plane_thickness_sigmas * o.plane_thickness_sigmas * o.range_noise_m * o.range_noise_m *
                                   (1.0 + 2.33 * std::sqrt(2.0 / dof))
                              : std::numeric_limits<double>::infinity();
  if (ev(0) < o.planarity_ratio * ev(1) && ev(0) <= max_var && ev(1) >= o.min_plane_extent_m * o.min_plane_extent_m) {
    out.push_back({std::move(idx), es.eigenvectors().col(0), es.eigenvectors().col(2), es.eigenvectors().col(1), mean});
    return;
  }
  const double half = 0.5 * size;
  if (half < min_size - 1e-9) return;
  std::vector<int> child[8];
  for (int i : idx) {
    const Vec3 r = q[i] - lo;
    const int c = (r.x() >= half ? 1 : 0) | (r.y() >= half ? 2 : 0) | (r.z() >= half ? 4 : 0);
    child[c].push_back(i);
  }
  for (int c = 0; c < 8; ++c)
    PartitionPlanar(q, w, std::move(child[c]), lo + half * Vec3(c & 1, (c >> 1) & 1, (c >> 2) & 1), half, min_size, o, thin, out);
}

}  // namespace

namespace {

int CountOccupied(const std::vector<Vec3>& P, const std::vector<double>& dt, const Vec3& v, double h, std::vector<uint64_t>& keys) {
  keys.resize(P.size());
  for (size_t i = 0; i < P.size(); ++i) keys[i] = VoxelKey(P[i] - dt[i] * v, h);
  std::sort(keys.begin(), keys.end());
  return static_cast<int>(std::unique(keys.begin(), keys.end()) - keys.begin());
}

}  // namespace

int OccupiedVoxels(const std::vector<Vec3>& P, const std::vector<double>& dt, const Vec3& v, double voxel_m) {
  std::vector<uint64_t> keys;
  return CountOccupied(P, dt, v, voxel_m, keys);
}

Vec3 SearchCrispestVelocity(const std::vector<Vec3>& P, const std::vector<double>& dt, double vmax, double h, const Vec3& centre,
                            int levels) {
  std::vector<uint64_t> keys(P.size());
  auto occupied = [&](const Vec3& v) { return static_cast<double>(CountOccupied(P, dt, v, h, keys)); };
  Vec3 best(centre.x(), centre.y(), 0);
  double best_score = occupied(best);
  // Steps of 2, 0.5 and 0.125 m/s: each level searches ±2 steps of the level above around the best.
  double step = 2.0, reach = vmax;
  for (int level = 0; level < levels; ++level) {
    const Vec3 around = best;
    const int k = static_cast<int>(std::ceil(reach / step));
    for (int ix = -k; ix <= k; ++ix)
      for (int iy = -k; iy <= k; ++iy) {
        const Vec3 v = around + Vec3(ix * step, iy * step, 0);
        const double score = occupied(v);
        // Ties go to the slower candidate: no evidence of motion is no motion.
        if (score < best_score || (score == best_score && v.norm() < best.norm())) {
          best_score = score;
          best = v;
        }
      }
    reach = 2 * step;
    step /= 4;
  }
  return best;
}

namespace {

// The point-to-plane system of one pass over the planar sets of an adaptive partition of the
// corrected cloud q (root cells of the coarse size): A v = b with A = Σ w δt'² n nᵀ,
// b = Σ w δt' n (n·δP).
struct PlanarSystem {
  Mat3 A = Mat3::Zero();
  Vec3 b = Vec3::Zero();
  // The yaw rate's terms (options.yaw_rate), with h' its regressor (see AddPatch).
  Vec3 a_w = Vec3::Zero();      // Σ w δt' h' n: the coupling of v and ω
  double alpha = 0, b_w = 0;    // Σ w h'², Σ w h' (n·δP)
  struct Term { int i; double d; Vec3 dP; Vec3 normal; double h; };   // d, h: the true δt and δ(Δt ℓ) (residuals)
  std::vector<Term> terms;
  std::vector<std::pair<double, Vec3>> used_sets;   // (Σ w δt'², normal) of each patch used
  std::vector<double> used_coupling;                // Σ w δt' h' of each (the yaw rate's share)
  int planar = 0;                                   // planar cells found, used or not
};

std::vector<PlanarSet> PlanarCells(const std::vector<Vec3>& q, const std::vector<double>& w, const LidarVelocityOptions& o,
                                   bool thin) {
  std::vector<PlanarSet> planes;
  std::map<uint64_t, std::vector<int>> roots;
  for (size_t i = 0; i < q.size(); ++i) roots[VoxelKey(q[i], o.coarse_voxel_size_m)].push_back(static_cast<int>(i));
  for (auto& [key, idx] : roots) {
    const Vec3 lo = (q[idx.front()] / o.coarse_voxel_size_m).array().floor().matrix() * o.coarse_voxel_size_m;
    PartitionPlanar(q, w, std::move(idx), lo, o.coarse_voxel_size_m, o.voxel_size_m, o, thin, planes);
  }
  return planes;
}

// One patch's terms. Decorrelate time from in-plane position: the scan sweeps across a patch, so
// where a point lies on it depends on when it was taken; through the slightest error of the
// estimated normal that sweep would read as motion. Regressing δt on the in-plane coordinates
// (u, w) and keeping the residual δt' as the regressor removes that leak; the normal motion,
// independent of (u, w), is measured unbiased: A = Σ w δt'² n nᵀ, b = Σ w δt' n (n·δP).
// With the yaw rate, a point moves along the normal by Δt (n·v + ω ℓ_i), ℓ_i = ẑ·((q_i − c) × n)
// its own lever arm: ω's regressor is h = Δt ℓ about the patch's mean, decorrelated from (u, w)
// the same way (h'). Regressors orthogonal to (u, w) against data that are not give the same
// normal equations at the truth (Σ δt' δt = Σ δt'², Σ h' h = Σ h'²): no bias from the in-plane
// part of either.
void AddPatch(const PlanarSet& ps, const std::vector<Vec3>& P, const std::vector<double>& dt, const std::vector<Vec3>& q,
              const std::vector<double>& w, const LidarVelocityOptions& o, const Vec3& centre, PlanarSystem& sys) {
  const SetMeans m = Means(ps.idx, P, dt, w);
  const Vec3& nrm = ps.normal;
  // h_i = Δt_i ℓ_i about its weighted mean (0 without the yaw rate).
  std::vector<double> h;
  if (o.yaw_rate) {
    h.assign(ps.idx.size(), 0.0);
    double sh = 0, sw = 0;
    for (size_t k = 0; k < ps.idx.size(); ++k) {
      const int i = ps.idx[k];
      h[k] = dt[i] * (q[i] - centre).cross(nrm).z();
      sh += w[i] * h[k];
      sw += w[i];
    }
    for (double& x : h) x -= sh / sw;
  }
  Eigen::Matrix2d UU = Eigen::Matrix2d::Zero();
  Eigen::Vector2d Ut = Eigen::Vector2d::Zero(), Uh = Eigen::Vector2d::Zero();
  for (size_t k = 0; k < ps.idx.size(); ++k) {
    const int i = ps.idx[k];
    const Eigen::Vector2d uw(ps.axis_u.dot(q[i] - ps.mean), ps.axis_w.dot(q[i] - ps.mean));
    UU += w[i] * uw * uw.transpose();
    Ut += w[i] * uw * (dt[i] - m.t);
    if (!h.empty()) Uh += w[i] * uw * h[k];
  }
  const auto ldlt = UU.ldlt();
  const Eigen::Vector2d c = o.decorrelate_time ? Eigen::Vector2d(ldlt.solve(Ut)) : Eigen::Vector2d::Zero();
  const Eigen::Vector2d ch = o.decorrelate_time && o.yaw_rate ? Eigen::Vector2d(ldlt.solve(Uh)) : Eigen::Vector2d::Zero();
  double a_set = 0, c_set = 0;
  for (size_t k = 0; k < ps.idx.size(); ++k) {
    const int i = ps.idx[k];
    const Eigen::Vector2d uw(ps.axis_u.dot(q[i] - ps.mean), ps.axis_w.dot(q[i] - ps.mean));
    const double d = dt[i] - m.t - c.dot(uw);
    const Vec3 dP = P[i] - m.P;
    a_set += w[i] * d * d;
    sys.A += w[i] * d * d * nrm * nrm.transpose();
    sys.b += w[i] * d * nrm * nrm.dot(dP);
    if (o.yaw_rate) {
      const double hd = h[k] - ch.dot(uw);
      sys.a_w += w[i] * d * hd * nrm;
      c_set += w[i] * d * hd;
      sys.alpha += w[i] * hd * hd;
      sys.b_w += w[i] * hd * nrm.dot(dP);
    }
    sys.terms.push_back({i, dt[i] - m.t, dP, nrm, h.empty() ? 0.0 : h[k]});
  }
  sys.used_sets.emplace_back(a_set, nrm);
  sys.used_coupling.push_back(c_set);
}

// The first passes bring the velocity in with the ratio test alone (a cloud corrected with a
// wrong start is smeared far beyond the range noise); the thickness test from the third pass,
// unless it leaves no plane at all. A patch counts only when enough scan passes cross it.
PlanarSystem BuildPlanarSystem(const std::vector<Vec3>& P, const std::vector<double>& dt, const std::vector<Vec3>& q,
                               const std::vector<double>& w, const LidarVelocityOptions& o, int pass, const Vec3& centre) {
  const bool thin = o.plane_thickness_sigmas > 0 && pass >= std::min(2, o.passes - 1);
  std::vector<PlanarSet> planes = PlanarCells(q, w, o, thin);
  if (thin && planes.empty()) planes = PlanarCells(q, w, o, false);
  PlanarSystem sys;
  sys.planar = static_cast<int>(planes.size());
  for (const PlanarSet& ps : planes) {
    if (o.min_plane_passes > 1 && ScanPasses(ps.idx, dt, o.pass_gap_s) < o.min_plane_passes) continue;
    AddPatch(ps, P, dt, q, w, o, centre, sys);
  }
  return sys;
}

// σ̂² of the point-to-plane residuals at `v`, floored by the range noise; with `per_point`, each
// point's largest absolute residual (for the IRLS weights).
double ResidualVariance(const PlanarSystem& sys, const std::vector<double>& w, size_t n, const Vec3& v, double omega,
                        const LidarVelocityOptions& o, std::vector<double>* per_point, bool joint = false) {
  double sq = 0, sw = 0;
  if (per_point) per_point->assign(n, 0.0);
  for (const PlanarSystem::Term& t : sys.terms) {
    const double r = t.normal.dot(t.dP - t.d * v) - t.h * omega;
    sq += w[t.i] * r * r;
    sw += w[t.i];
    if (per_point) (*per_point)[t.i] = std::max((*per_point)[t.i], std::abs(r));
  }
  const double dof = std::max(1.0, sw - (joint ? 4.0 : 3.0));
  return std::max(sq / dof, o.range_noise_m * o.range_noise_m);
}

// The prior: weak around the guess horizontally, tight around zero vertically.
struct Prior {
  Mat3 info;
  Vec3 mean;
};
Prior MakePrior(const Vec3& v_start, const LidarVelocityOptions& o) {
  Prior p{Mat3::Identity() / (o.prior_sigma_mps * o.prior_sigma_mps), v_start};
  if (o.vertical_prior_sigma_mps > 0) {
    p.info(2, 2) = 1.0 / (o.vertical_prior_sigma_mps * o.vertical_prior_sigma_mps);
    p.mean.z() = 0;
  }
  return p;
}

// The prior regularises the passes, but what goes to the filter is only what the returns say: the
// horizontal prior is centred on the track's own prediction, which the filter already holds, so
// keeping it would count the prediction twice in every direction the surfaces leave open. The
// vertical prior stays (objects on the ground: v_z ≈ 0 is a fact about the world, not the
// track's). In information form J = A/σ̂² + Π_z, eigenvector by eigenvector: a direction holding
// more than 1/kUnconstrainedSigma² of information is measured, v = J⁺ b/σ̂² there; a direction
// below it is not (a face seen alone leaves its in-plane directions open), and is reported with
// σ = kUnconstrainedSigma around the pass's solution — no information, as the covariance says.
constexpr double kUnconstrainedSigma_mps = 100.0;   // beyond any road user's speed

// The solve of information J, right-hand side rhs, eigen-direction by eigen-direction: a direction
// `measured` says holds information gets J⁺ rhs there; any other is reported as no information,
// σ = kUnconstrainedSigma_mps around `fallback`'s component. Returns the covariance; sets v.
template <class Measured>
Mat3 SolveByDirection(const Mat3& J, const Vec3& rhs, const Vec3& fallback, Measured measured, Vec3& v) {
  const Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (J + J.transpose()));
  const double min_info = 1.0 / (kUnconstrainedSigma_mps * kUnconstrainedSigma_mps);
  Mat3 C = Mat3::Zero();
  v.setZero();
  for (int k = 0; k < 3; ++k) {
    const Vec3 e = es.eigenvectors().col(k);
    const double lambda = es.eigenvalues()(k);
    const bool yes = lambda > min_info && measured(e, lambda);
    v += e * (yes ? e.dot(rhs) / lambda : e.dot(fallback));
    C += e * e.transpose() * (yes ? 1.0 / lambda : kUnconstrainedSigma_mps * kUnconstrainedSigma_mps);
  }
  return C;
}

// Var ω of the block elimination below: the returns' noise, o.covariance_inflation/α', plus the
// normals' model error (see PlanarPass): it moves each patch's apparent normal velocity by
// e_s = σ_θ u_s, which through ω = (b_ω − aᵀ M b)/α' is (c_s − a_s (M a)·n_s) e_s/(σ̂² α') a patch.
double YawVariance(const PlanarSystem& sys, double s2, double info, const Vec3& Ma, const Vec3& v, const LidarVelocityOptions& o) {
  double leak = 0;
  for (size_t k = 0; k < sys.used_sets.size(); ++k) {
    const auto& [a_set, nrm] = sys.used_sets[k];
    const double e = o.normal_sigma_rad * (v - nrm.dot(v) * nrm).norm();
    const double g = (sys.used_coupling[k] - a_set * Ma.dot(nrm)) * e / s2 / info;
    leak += g * g;
  }
  return o.covariance_inflation / info + leak;
}

// With the yaw rate, ω by block elimination: with M the velocity's returns-only covariance, ω's
// information once v is solved for is α' = α − aᵀ M a (a, α: the coupling and ω's own terms,
// over σ̂²), ω = (b_ω − aᵀ M b)/α'. Below 1/yaw_rate_max_sigma² the returns do not constrain ω:
// it is reported as 0, not measured, and v as without it. Otherwise v solves A v = b − a ω
// (direction by direction, as above) and the covariance is the block inverse:
// Cov(v) = M + (M a)(M a)ᵀ/α', Cov(v, ω) = −M a/α', Var(ω) = 1/α'.
void ReturnsOnlyMeasurement(const PlanarSystem& sys, double s2, const Prior& prior, const Mat3& leak, const LidarVelocityOptions& o,
                            Vec3& v, double& omega, LidarVelocity& out) {
  Mat3 vertical = Mat3::Zero();
  if (o.vertical_prior_sigma_mps > 0) vertical(2, 2) = prior.info(2, 2);
  // The vertical prior's mean is 0: it adds nothing to the right-hand side.
  const Vec3 start = v;
  const Mat3 J = sys.A / s2 + vertical;
  const auto all = [](const Vec3&, double) { return true; };
  Mat3 M = SolveByDirection(J, sys.b / s2, start, all, v);
  omega = 0;
  out.yaw_rate_valid = false;
  if (o.yaw_rate) {
    const Vec3 a = sys.a_w / s2, Ma = M * a;
    const double info = sys.alpha / s2 - a.dot(Ma);
    const double min_info = 1.0 / (o.yaw_rate_max_sigma_radps * o.yaw_rate_max_sigma_radps);
    if (info > min_info) {
      const double w_hat = (sys.b_w / s2 - Ma.dot(sys.b / s2)) / info;
      const double var_w = YawVariance(sys, s2, info, Ma, v, o);
      LidarVelocity::Joint& j = out.joint;
      j.v = start;
      Mat3 Mj = SolveByDirection(J, sys.b / s2 - a * w_hat, start, all, j.v);
      const Vec3 Ma2 = Mj * a;
      Mj += Ma2 * Ma2.transpose() / info;
      j.valid = true;
      j.yaw_rate = w_hat;
      j.yaw_rate_variance = var_w;
      j.velocity_yaw_covariance = -o.covariance_inflation * Ma2 / info;
      j.covariance = o.covariance_inflation * Mj + Mj * leak * Mj;
      if (w_hat * w_hat >= o.yaw_rate_significance_chi2 * var_w) {
        omega = w_hat;
        v = j.v;
        M = Mj;
        out.yaw_rate_valid = true;
        out.yaw_rate = omega;
        out.yaw_rate_variance = var_w;
      }
    }
  }
  out.covariance = o.covariance_inflation * M + M * leak * M;
}

// One planar pass: the solve with the prior, its covariance (the sandwich of the normals' model
// error included) and the next pass's IRLS weights. False when no plane was found. `joint`: v and
// ω solved together (ω with its weak prior around 0); `last`: the returns-only measurement.
struct PassKind {
  bool last = false, joint = false;
};
bool PlanarPass(const std::vector<Vec3>& P, const std::vector<double>& dt, const std::vector<Vec3>& q, std::vector<double>& w,
                const LidarVelocityOptions& o, const Prior& prior, int pass, PassKind kind, const Vec3& centre, Vec3& v,
                double& omega, LidarVelocity& out) {
  const bool last = kind.last;
  const PlanarSystem sys = BuildPlanarSystem(P, dt, q, w, o, pass, centre);
  out.voxels = sys.planar;
  out.planar_voxels = sys.planar;
  out.planes_used = static_cast<int>(sys.used_sets.size());
  if (sys.planar == 0) return false;
  const size_t n = P.size();
  const double s2 = ResidualVariance(sys, w, n, v, omega, o, nullptr, kind.joint);
  const Mat3 info = sys.A / s2 + prior.info;
  if (kind.joint) {
    Eigen::Matrix4d J;
    J << info, sys.a_w / s2, sys.a_w.transpose() / s2,
        sys.alpha / s2 + 1.0 / (o.yaw_rate_prior_sigma_radps * o.yaw_rate_prior_sigma_radps);
    Eigen::Vector4d rhs;
    rhs << sys.b / s2 + prior.info * prior.mean, sys.b_w / s2;
    const Eigen::Vector4d x = J.ldlt().solve(rhs);
    v = x.head<3>();
    omega = x(3);
  } else {
    v = info.ldlt().solve(sys.b / s2 + prior.info * prior.mean);
  }
  std::vector<double> res;
  const double s2_new = ResidualVariance(sys, w, n, v, omega, o, &res, kind.joint);
  const Mat3 info_new = sys.A / s2_new + prior.info;
  const Mat3 M = info_new.inverse();
  // A surface moving along itself: a normal off by δθ reads δθ·|v_along| of its sliding as
  // normal motion. Each patch's share, through the solve: M (Σ (a_s/σ̂²)² σ_θ² u_s² n nᵀ) M.
  Mat3 leak = Mat3::Zero();
  for (const auto& [a_set, nrm] : sys.used_sets) {
    const double u = (v - nrm.dot(v) * nrm).norm();
    const double g = a_set / s2_new * o.normal_sigma_rad * u;
    leak += g * g * nrm * nrm.transpose();
  }
  out.covariance = o.covariance_inflation * M + M * leak * M;
  out.rms_residual_m = std::sqrt(s2_new);
  if (last && !sys.used_sets.empty()) ReturnsOnlyMeasurement(sys, s2_new, prior, leak, o, v, omega, out);
  if (!last)
    for (size_t i = 0; i < n; ++i) w[i] = res[i] > 0 ? RobustWeight(o.loss, res[i], o.planar_loss_scale_m) : 1.0;
  return true;
}

// Objects on the ground: v_z = 0 ± σ_z as a pseudo-measurement of the solve (a Kalman update of
// (v, C) by z = 0). The vertical oscillation of the scan moves each laser up and down a voxel in
// step with time, which the isotropic cost reads as vertical motion; the sandwich covariance says
// how much, and this update weighs it against the ground. The same fact the planar cost's vertical
// prior states.
void ApplyGroundConstraint(double sigma_z, Vec3& v, Mat3& C) {
  const Vec3 k = C.col(2) / (C(2, 2) + sigma_z * sigma_z);
  v -= k * v.z();
  C -= k * C.row(2);
}

// One pass of the paper's cost, on a grid coarse to fine without a guess: voxels larger than the
// smear of a wrong start, halving down to the fine size.
// The paper's schedule: voxels larger than the smear of a wrong start, halving down to the fine
// size. They are drawn again only when their size changes: drawn on the cloud corrected with the
// current estimate, they group returns by where that estimate puts them, so redrawing them at
// every pass of one size walks the estimate away by its own noise; the passes at one size
// re-weight (IRLS) within fixed sets. Every set keeps the paper's weight: weighting the voxels by
// their spread under the current estimate feeds back (the voxels that estimate makes crisp gain
// weight), and down-weighting the whole-object set lets the scan pattern's drift inside each
// voxel read as motion along the surfaces (measured in docs/experiments.md).
struct VarianceSets {
  double h = 0;        // the voxel size the sets were drawn at (0: none yet)
  Vec3 u = Vec3::Zero();   // the velocity whose corrected cloud they were drawn on
  PointSets sets;
};

// The paper's iteration is a map F(u): draw the voxels on the cloud corrected by u, solve. Where
// a surface continues beyond its voxels, the voxels drawn at u hold the points that u puts
// together, and the solve returns u itself: ∂F/∂u = 1 along the surface, and no pass of the
// iteration moves the estimate there (it walks by its noise instead). Only the surfaces' normals,
// their edges and the whole-object set pull F towards the truth. Around the drawing velocity u,
// F(u') ≈ F(u) + A (u' − u), and the fixed point v = F(v) solves (I − A) v = F(u) − A u: a linear
// measurement of v with the solve's noise Σ_F (the sandwich, scaled by
// variance_covariance_inflation). A is the central difference of F over ±ε per axis, ε moving the
// frame's extreme points by a quarter voxel (the voxel draw is a step function of u; the
// difference has to span many steps). A pull |M e| (M = I − A) below kMinPull is within that
// difference's own error and counts as none. In information form J = Mᵀ Σ_F⁻¹ M plus the ground's
// v_z = 0 ± σ_z, eigen-direction by eigen-direction as for the planar cost: where there is
// information, the fixed point; where not (a face seen without its edges), σ = kUnconstrainedSigma_mps
// around the start's component.
constexpr double kMinPull = 0.1;

void VarianceFixedPoint(const std::vector<Vec3>& P, const std::vector<double>& dt, const std::vector<double>& w,
                        const LidarVelocityOptions& o, const VarianceSets& drawn, const VariancePass& at_u, Vec3& v,
                        LidarVelocity& out) {
  const size_t n = P.size();
  const double dt_mean = std::accumulate(dt.begin(), dt.end(), 0.0) / static_cast<double>(n);
  double reach = 0;
  for (double t : dt) reach = std::max(reach, std::abs(t - dt_mean));
  const double eps = 0.25 * drawn.h / std::max(reach, 1e-3);
  std::vector<Vec3> q(n);
  // F at u; nullopt when no set is left to solve (then that column carries no pull: A = I there).
  auto F = [&](const Vec3& u) -> std::optional<Vec3> {
    for (size_t i = 0; i < n; ++i) q[i] = P[i] - dt[i] * u;
    const PointSets sets = VoxelSets(q, drawn.h, o.global_weight, o.min_voxel_points);
    if (sets.sets.empty()) return std::nullopt;
    return SolveVarianceClosedForm(P, dt, sets, w);
  };
  Mat3 A = Mat3::Identity();
  for (int k = 0; k < 3; ++k) {
    const auto hi = F(drawn.u + eps * Vec3::Unit(k)), lo = F(drawn.u - eps * Vec3::Unit(k));
    if (hi && lo) A.col(k) = (*hi - *lo) / (2 * eps);
  }
  const Mat3 M = Mat3::Identity() - A;
  const Vec3 r = at_u.v - A * drawn.u;
  const Mat3 info_F = (o.variance_covariance_inflation * at_u.covariance + Mat3::Identity() * 1e-12).inverse();
  Mat3 ground = Mat3::Zero();
  if (o.vertical_prior_sigma_mps > 0) ground(2, 2) = 1.0 / (o.vertical_prior_sigma_mps * o.vertical_prior_sigma_mps);
  // Measured: pulled by the returns, or held mostly by the ground.
  auto measured = [&](const Vec3& e, double lambda) { return (M * e).norm() >= kMinPull || e.dot(ground * e) >= 0.5 * lambda; };
  out.covariance = SolveByDirection(M.transpose() * info_F * M + ground, M.transpose() * info_F * r, drawn.u, measured, v);
}

void VarianceCostPass(const std::vector<Vec3>& P, const std::vector<double>& dt, const std::vector<Vec3>& q,
                      std::vector<double>& w, const LidarVelocityOptions& o, int pass, VarianceSets& drawn, Vec3& v,
                      LidarVelocity& out) {
  const bool last = pass + 1 == o.passes;
  const double h = std::max(o.voxel_size_m, o.coarse_voxel_size_m / static_cast<double>(1 << std::min(pass, 10)));
  if (h != drawn.h) drawn = {h, v, VoxelSets(q, h, o.global_weight, o.min_voxel_points)};
  const PointSets& sets = drawn.sets;
  out.voxels = static_cast<int>(sets.sets.size()) - (o.global_weight > 0 ? 1 : 0);
  VariancePass vp = SolveVariancePass(P, dt, sets, w);
  out.rms_residual_m = vp.rms;
  if (last) {
    VarianceFixedPoint(P, dt, w, o, drawn, vp, v, out);
    return;
  }
  v = vp.v;
  out.covariance = o.variance_covariance_inflation * vp.covariance;
  if (o.vertical_prior_sigma_mps > 0) ApplyGroundConstraint(o.vertical_prior_sigma_mps, v, out.covariance);
  for (size_t i = 0; i < P.size(); ++i) w[i] = RobustWeight(o.loss, vp.residual[i], o.loss_scale_m);
}

}  // namespace

LidarVelocity EstimateLidarVelocity(const std::vector<Vec3>& P, const std::vector<double>& dt,
                                    const LidarVelocityOptions& o, const std::optional<Vec3>& guess,
                                    const std::optional<Vec3>& centre_at_t0) {
  LidarVelocity out;
  const size_t n = P.size();
  out.points = static_cast<int>(n);
  if (static_cast<int>(n) < o.min_points) {
    out.reason = "too few points";
    return out;
  }
  const auto [tmin, tmax] = std::minmax_element(dt.begin(), dt.end());
  if (*tmax - *tmin < o.min_time_span_s) {
    out.reason = "points span too short a time";
    return out;
  }
  std::vector<double> w(n, 1.0);
  std::vector<Vec3> q(n);
  Vec3 v = guess.value_or(Vec3::Zero());
  if (!guess && o.cost == Cost::kPlanar) v = SearchCrispestVelocity(P, dt, o.search_max_speed_mps, o.search_voxel_m);
  const Prior prior = MakePrior(v, o);
  VarianceSets variance_sets;
  // With the yaw rate every pass solves (v, ω) together; the last keeps ω only where the returns
  // constrain it and it is significant, else reports the translation-only v of its patches.
  const bool yaw = o.yaw_rate && o.cost == Cost::kPlanar;
  const bool joint = yaw;
  const int total = o.passes;
  double omega = 0;
  Vec3 centre = centre_at_t0.value_or(Vec3::Zero());
  std::vector<Vec3> P_lin(yaw ? n : 0);
  for (int pass = 0; pass < total; ++pass) {
    for (size_t i = 0; i < n; ++i) q[i] = joint ? RigidCorrection(P[i], dt[i], v, omega, centre) : P[i] - dt[i] * v;
    if (yaw && !centre_at_t0) {
      centre = std::accumulate(q.begin(), q.end(), Vec3(Vec3::Zero())) / static_cast<double>(n);
      if (joint)
        for (size_t i = 0; i < n; ++i) q[i] = RigidCorrection(P[i], dt[i], v, omega, centre);
    }
    // In the joint passes the solve is linear about the current estimate: the returns re-expanded
    // from their corrected positions to first order, P̃ = q + Δt v + Δt ω ẑ×(q − c), which the
    // planar system reads as it reads the raw returns without ω.
    if (joint)
      for (size_t i = 0; i < n; ++i) P_lin[i] = q[i] + dt[i] * (v + omega * Vec3::UnitZ().cross(q[i] - centre));
    out.passes = pass + 1;
    const PassKind kind{pass + 1 == total, joint};
    if (o.cost == Cost::kVariance) {
      VarianceCostPass(P, dt, q, w, o, pass, variance_sets, v, out);
    } else if (!PlanarPass(joint ? P_lin : P, dt, q, w, o, prior, pass, kind, centre, v, omega, out) && kind.last) {
      // Coarse voxels may straddle several faces; finer passes may still find planes.
      out.reason = "no planar surface on the object";
      return out;
    } else if (kind.last && out.planes_used == 0) {
      // Planar cells, but none crossed by enough scan passes: the returns carry no velocity.
      out.reason = "no planar patch crossed by enough scan passes";
      return out;
    }
  }
  const double floor_mps = std::hypot(o.covariance_floor_mps, o.covariance_speed_fraction * v.head<2>().norm());
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose()) + Mat3::Identity() * floor_mps * floor_mps;
  if (out.joint.valid) {
    Mat3& C = out.joint.covariance;
    const double floor_j = std::hypot(o.covariance_floor_mps, o.covariance_speed_fraction * out.joint.v.head<2>().norm());
    C = 0.5 * (C + C.transpose()) + Mat3::Identity() * floor_j * floor_j;
    out.joint.valid = out.joint.v.allFinite() && C.allFinite() && std::isfinite(out.joint.yaw_rate_variance);
  }
  out.v = v;
  out.valid = v.allFinite() && out.covariance.allFinite();
  if (!out.valid) out.reason = "non-finite solution";
  if (out.valid && o.max_speed_mps > 0 && std::max(v.head<2>().norm(), out.joint.valid ? out.joint.v.head<2>().norm() : 0.0) > o.max_speed_mps) {
    out.valid = out.joint.valid = out.yaw_rate_valid = false;
    out.reason = "faster than any road user: patches that do not constrain the velocity";
  }
  return out;
}

}  // namespace lidvel::velocity
