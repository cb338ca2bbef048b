#include "ego/ego_motion.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <fmt/format.h>
#include <tbb/parallel_for.h>

#include "common/error.hpp"

namespace lidvel::ego {

namespace {

// The pose samples bracketing one frame, each segment's rotation increment log(R_aᵀ R_b)
// computed once so that a point costs one Rodrigues exp instead of a log and an exp.
struct Segments {
  std::vector<double> t;
  std::vector<Iso3> T;
  std::vector<Vec3> omega;  // rotation vector from sample k to k+1

  Iso3 At(double time) const {
    size_t k = static_cast<size_t>(std::upper_bound(t.begin(), t.end(), time) - t.begin());
    k = std::clamp<size_t>(k, 1, t.size() - 1) - 1;
    const double s = std::clamp((time - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0);
    return MakePose((1 - s) * T[k].translation() + s * T[k + 1].translation(), T[k].linear() * ExpSO3(s * omega[k]));
  }
};

}  // namespace

PointCloud ToWorld(const PointCloud& in, double t0, double t1, const PoseStream& poses, const Iso3& T_B_L,
                   const EgoOptions& options) {
  if (!poses.Covers(t0, t1))
    throw RangeError(fmt::format("poses do not cover the frame [{:.6f}, {:.6f}] (pose stream spans [{:.6f}, {:.6f}])", t0,
                                 t1, poses.empty() ? 0.0 : poses.begin_time(), poses.empty() ? 0.0 : poses.end_time()));
  Segments seg;
  if (options.model == EgoOptions::Model::kFrameConstantVelocity) {
    seg.t = {t0, t1};
    seg.T = {poses.At(t0), poses.At(t1)};
  } else {
    seg.t.push_back(t0);
    seg.T.push_back(poses.At(t0));
    for (const StampedPose& p : poses.samples())
      if (p.t > t0 && p.t < t1) {
        seg.t.push_back(p.t);
        seg.T.push_back(p.T);
      }
    seg.t.push_back(t1);
    seg.T.push_back(poses.At(t1));
  }
  for (size_t k = 0; k + 1 < seg.T.size(); ++k) seg.omega.push_back(LogSO3(seg.T[k].linear().transpose() * seg.T[k + 1].linear()));

  PointCloud out = in;
  tbb::parallel_for(tbb::blocked_range<size_t>(0, in.size(), 2048), [&](const tbb::blocked_range<size_t>& r) {
    for (size_t i = r.begin(); i != r.end(); ++i) out.xyz[i] = seg.At(t0 + in.t[i]) * (T_B_L * in.xyz[i]);
  });
  return out;
}

PoseStream SmoothPoses(const PoseStream& poses, double window_s, int min_samples) {
  if (window_s <= 0 || poses.empty()) return poses;
  const auto& in = poses.samples();
  std::vector<StampedPose> out = in;
  const double h = 0.5 * window_s;
  size_t lo = 0, hi = 0;
  for (size_t i = 0; i < in.size(); ++i) {
    while (in[lo].t < in[i].t - h) ++lo;
    while (hi + 1 < in.size() && in[hi + 1].t <= in[i].t + h) ++hi;
    const int n = static_cast<int>(hi - lo + 1);
    if (n < min_samples) continue;
    // Quadratic in s = (t − t_i)/h; the value at s = 0 is the first coefficient.
    Eigen::MatrixXd A(n, 3);
    Eigen::MatrixXd Y(n, 6);
    const Mat3 Ri_t = in[i].T.linear().transpose();
    for (int k = 0; k < n; ++k) {
      const StampedPose& p = in[lo + static_cast<size_t>(k)];
      const double sk = (p.t - in[i].t) / h;
      A.row(k) << 1.0, sk, sk * sk;
      Y.row(k).head<3>() = p.T.translation().transpose();
      Y.row(k).tail<3>() = LogSO3(Ri_t * p.T.linear()).transpose();
    }
    const Eigen::MatrixXd C = A.colPivHouseholderQr().solve(Y);
    out[i].T.translation() = C.row(0).head<3>().transpose();
    out[i].T.linear() = in[i].T.linear() * ExpSO3(C.row(0).tail<3>().transpose());
  }
  return PoseStream(std::move(out));
}

}  // namespace lidvel::ego
