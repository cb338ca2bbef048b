#include "odometry/registration.hpp"

#include <Eigen/Cholesky>

namespace lidvel::odometry {

namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat36 = Eigen::Matrix<double, 3, 6>;

// The Jacobian of T p under the left perturbation T ← exp(δ) T: [I, −[T p]×] (p here is T p).
Mat36 PointJacobian(const Vec3& p) {
  Mat36 J;
  J.leftCols<3>().setIdentity();
  J.rightCols<3>() = -Hat(p);
  return J;
}

// The sideways and vertical velocity: r = P (R_midᵀ Δt / span − ω × ℓ), Δt = t − t0, P the body's
// y and z rows, ω = log(R0ᵀ R) / span the frame's rate and ℓ the body origin seen from the rear
// axle (what the origin moves sideways in a turn). Under T ← exp(δ) T, Δt moves as the point t
// (PointJacobian), R_mid turns by about δθ/2 (turning R_midᵀ Δt by R_midᵀ ½[Δt]× δθ), and ω by
// R0ᵀ δθ / span.
void AddLateralPrior(const PosePrior& prior, const Iso3& T, Mat6& H, Vec6& g) {
  const Mat3& R0 = prior.T0.linear();
  const Vec3 dt = T.translation() - prior.T0.translation();
  const Vec3 phi = LogSO3(R0.transpose() * T.linear());
  const Mat3 R_mid = R0 * ExpSO3(0.5 * phi);
  const Vec3 omega = phi / prior.span_s;
  const Vec3 d = R_mid.transpose() * dt / prior.span_s - omega.cross(prior.lever_m);
  Mat36 Jd = R_mid.transpose() * PointJacobian(T.translation());
  Jd.rightCols<3>() += R_mid.transpose() * (0.5 * Hat(dt)) + Hat(prior.lever_m) * R0.transpose();
  Jd /= prior.span_s;
  const Eigen::Matrix<double, 2, 6> J = Jd.bottomRows<2>();
  const Eigen::Vector2d r = d.tail<2>();
  H.noalias() += prior.lateral_weight * J.transpose() * J;
  g.noalias() += prior.lateral_weight * J.transpose() * r;
}

// The priors' normal equations. Rotation: r = log(R_pᵀ R); under R ← exp(δθ) R, r ≈ r0 + Rᵀ δθ
// to first order. Translation: r = t − t_p, the body origin's point residual (PointJacobian).
void AddPrior(const PosePrior& prior, const Iso3& T, Mat6& H, Vec6& g) {
  if (prior.rotation_weight > 0) {
    const Vec3 r = LogSO3(prior.R.transpose() * T.linear());
    const Mat3 J = T.linear().transpose();
    H.bottomRightCorner<3, 3>().noalias() += prior.rotation_weight * J.transpose() * J;
    g.tail<3>().noalias() += prior.rotation_weight * J.transpose() * r;
  }
  if (prior.translation_weight > 0) {
    const Vec3 r = T.translation() - prior.t;
    const Mat36 J = PointJacobian(T.translation());
    H.noalias() += prior.translation_weight * J.transpose() * J;
    g.noalias() += prior.translation_weight * J.transpose() * r;
  }
  if (prior.lateral_weight > 0 && prior.span_s > 0) AddLateralPrior(prior, T, H, g);
}

}  // namespace

RegistrationSummary Register(const std::vector<Vec3>& source, const VoxelHashMap& map, const Iso3& initial,
                             double max_correspondence_m, double kernel_m, const OdometryOptions& o,
                             const PosePrior* prior) {
  RegistrationSummary s;
  s.T = initial;
  if (source.empty() || map.empty()) return s;
  const double k2 = kernel_m * kernel_m;
  CorrespondenceSearch search(map);
  for (s.iterations = 1; s.iterations <= o.max_iterations; ++s.iterations) {
    Mat6 H = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    s.correspondences = s.planar = 0;
    for (const Vec3& p_src : source) {
      const Vec3 p = s.T * p_src;
      const auto nb = search.Find(p, max_correspondence_m);
      if (!nb) continue;
      ++s.correspondences;
      if (nb->planar) {
        ++s.planar;
        const double r = nb->normal.dot(p - nb->point);
        Vec6 J;
        J.head<3>() = nb->normal;
        J.tail<3>() = p.cross(nb->normal);   // nᵀ(−[p]×) = (p × n)ᵀ
        const double w = k2 / ((kernel_m + r * r) * (kernel_m + r * r));
        H.noalias() += w * J * J.transpose();
        g.noalias() += w * r * J;
      } else {
        const Vec3 r = p - nb->point;
        const Mat36 J = PointJacobian(p);
        const double w = k2 / ((kernel_m + r.squaredNorm()) * (kernel_m + r.squaredNorm()));
        H.noalias() += w * J.transpose() * J;
        g.noalias() += w * J.transpose() * r;
      }
    }
    if (s.correspondences < 6) break;
    if (prior) AddPrior(*prior, s.T, H, g);
    const Vec6 d = -H.ldlt().solve(g);
    if (!d.allFinite()) break;
    const Mat3 dR = ExpSO3(d.tail<3>());
    s.T = MakePose(dR * s.T.translation() + d.head<3>(), dR * s.T.linear());
    if (d.norm() < o.convergence) {
      s.converged = true;
      break;
    }
  }
  s.iterations = std::min(s.iterations, o.max_iterations);
  return s;
}

}  // namespace lidvel::odometry
