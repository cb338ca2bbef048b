#include "fusion/camera_stage.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "fusion/fusion.hpp"
#include "geometry/mahalanobis.hpp"

namespace lidvel::fusion {

std::optional<cv::Rect2d> RoiRect(const std::optional<Box2D>& b) {
  if (!b) return std::nullopt;
  return cv::Rect2d(b->x1, b->y1, b->x2 - b->x1, b->y2 - b->y1);
}

Vec3 CameraSeedVelocity(const Vec3& v_lidar, const Vec3& radial, const std::optional<Vec3>& v_track) {
  if (!v_track) return v_lidar;
  const Vec3 r_hat = radial.normalized();
  return r_hat * r_hat.dot(v_lidar) + (*v_track - r_hat * r_hat.dot(*v_track));
}

Gaussian3 CombinedSeed(const Gaussian3& lidar, const Gaussian3& predicted) {
  // The Kalman form, one solve with the sum (positive definite when either is): a lidar
  // covariance left unconstrained in a direction (1e4) is never inverted on its own.
  const Mat3 K = (lidar.covariance + predicted.covariance).ldlt().solve(lidar.covariance).transpose();
  Gaussian3 out;
  out.mean = lidar.mean + K * (predicted.mean - lidar.mean);
  out.covariance = lidar.covariance - K * lidar.covariance;
  out.covariance = 0.5 * (out.covariance + out.covariance.transpose());
  return out;
}

double TangentialSigma(const Mat3& covariance, const Vec3& radial) {
  const Eigen::Matrix<double, 2, 3> B = TangentBasis(radial);
  const Eigen::Matrix2d S = B * covariance * B.transpose();
  return std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues()(1)));
}

CameraRequest MakeCameraRequest(const CameraMemory& mem, const cv::Mat& gray, const Iso3& T_W_C, double t0,
                                std::vector<Vec3> points_t0, std::optional<cv::Rect2d> roi, const Vec3& v_seed,
                                double seed_sigma_mps, const CameraEgoMotion* ego, const CameraEgoOptions& eo) {
  std::vector<Vec3> prev_t0(mem.points_world.size());
  for (size_t k = 0; k < prev_t0.size(); ++k) prev_t0[k] = mem.points_world[k] - mem.points_dt[k] * v_seed;
  CameraView prev{&mem.gray, mem.T_W_C, std::move(prev_t0), mem.roi, mem.nearest.get(), mem.label};
  CameraView cur{&gray, T_W_C, std::move(points_t0), roi};
  if (ego) {
    cur.T_W_C = ego->T_W_Ccur;
    cur.relative_rotation_sigma_rad = std::max(eo.relative_rotation_sigma_deg * kDegToRad, ego->rotation_sigma_rad);
    cur.relative_translation_sigma_m = std::max(eo.relative_translation_sigma_m, ego->translation_sigma_m);
  }
  return {std::move(prev), std::move(cur), t0 - mem.t, v_seed, seed_sigma_mps};
}

bool CameraConsistent(const CameraVelocity& c, const Eigen::Matrix<double, 2, 3>& B, const VelocityEstimate& lidar,
                      const VelocityEstimate* track, double gate_chi2) {
  if (!c.valid) return false;
  auto passes = [&](const VelocityEstimate& ref) {
    const Eigen::Vector2d e = B * (c.v - ref.v);
    const Eigen::Matrix2d S = B * (c.covariance + ref.covariance) * B.transpose();
    return Mahalanobis2(e, S) <= gate_chi2;
  };
  return passes(lidar) && (!track || passes(*track));
}

CameraVerdict JudgeMotion(const Gaussian3& scene, const VelocityEstimate& track, double still_chi2, double reject_chi2) {
  const Vec3 e = scene.mean - track.v;
  const double standing = scene.mean.dot(scene.covariance.ldlt().solve(scene.mean));
  const double against_track = e.dot((scene.covariance + track.covariance).ldlt().solve(e));
  // The camera contradicts only a motion it could have seen: the track's velocity, measured as
  // precisely as the features' motion, would be as far from standing.
  const double visible = track.v.dot(scene.covariance.ldlt().solve(track.v));
  return standing < still_chi2 && against_track >= reject_chi2 && visible >= reject_chi2 ? CameraVerdict::kStill
                                                                                         : CameraVerdict::kNone;
}

}  // namespace lidvel::fusion
