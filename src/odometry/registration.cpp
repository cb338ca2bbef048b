#include "odometry/registration.hpp"

#include <Eigen/Cholesky>

namespace lidvel::odometry {

namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

// The priors' normal equations. Rotation: r = log(R_pᵀ R); under R ← exp(δθ) R, r ≈ r0 + Rᵀ δθ
// to first order. Translation: under T ← exp(δ) T the translation becomes exp(δθ) t + δt, so
// r = t − t_p moves by δt − [t]× δθ.
void AddPrior(const PosePrior& prior, const Iso3& T, Mat6& H, Vec6& g) {
  if (prior.rotation_weight > 0) {
    const Vec3 r = LogSO3(prior.R.transpose() * T.linear());
    const Mat3 J = T.linear().transpose();
    H.bottomRightCorner<3, 3>().noalias() += prior.rotation_weight * J.transpose() * J;
    g.tail<3>().noalias() += prior.rotation_weight * J.transpose() * r;
  }
  if (prior.translation_weight > 0) {
    const Vec3 r = T.translation() - prior.t;
    Eigen::Matrix<double, 3, 6> J;
    J.leftCols<3>().setIdentity();
    J.rightCols<3>() = -Hat(T.translation());
    H.noalias() += prior.translation_weight * J.transpose() * J;
    g.noalias() += prior.translation_weight * J.transpose() * r;
  }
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
        Eigen::Matrix<double, 3, 6> J;
        J.leftCols<3>().setIdentity();
        J.rightCols<3>() = -Hat(p);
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
