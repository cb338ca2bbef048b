#include "fusion/camera_ego.hpp"

#include "fusion/klt.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace lidvel::fusion {

namespace {

// A sparse depth image of the static returns in image k−1 (nearest return per pixel).
cv::Mat StaticDepth(const std::vector<Vec3>& statics, const Iso3& T_W_C0, const cv::Size& size, const CameraIntrinsics& K,
                    const CameraEgoOptions& o) {
  const Iso3 T_C0_W = T_W_C0.inverse();
  cv::Mat depth(size, CV_32F, cv::Scalar(0));
  for (const Vec3& p : statics) {
    const Vec3 c = T_C0_W * p;
    if (c.z() < o.min_depth_m || c.z() > o.max_depth_m) continue;
    const int u = static_cast<int>(std::lround(K.fx * c.x() / c.z() + K.cx));
    const int v = static_cast<int>(std::lround(K.fy * c.y() / c.z() + K.cy));
    if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
    float& d = depth.at<float>(v, u);
    if (d == 0 || c.z() < d) d = static_cast<float>(c.z());
  }
  return depth;
}

// Corners of image k−1 with a static return's depth: their points in camera k−1's frame and
// their full-resolution pixels.
struct StaticCorners {
  std::vector<cv::Point3f> X;
  std::vector<cv::Point2f> q0;
};

StaticCorners FindStaticCorners(const cv::Mat& h0, const cv::Mat& depth, const CameraIntrinsics& K, const CameraEgoOptions& o) {
  const int r = std::max(1, static_cast<int>(std::lround(o.depth_radius_px)));
  cv::Mat mask, half_mask;
  cv::dilate(depth > 0, mask, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  cv::resize(mask, half_mask, h0.size(), 0, 0, cv::INTER_NEAREST);
  std::vector<cv::Point2f> p0;
  cv::goodFeaturesToTrack(h0, p0, o.max_corners, o.corner_quality, 0.5 * o.corner_min_distance_px, half_mask);
  for (cv::Point2f& q : p0) q = 2.0f * q + cv::Point2f(0.5f, 0.5f);
  // Each corner's depth: the returns within the radius, if they agree (not across a depth edge).
  StaticCorners out;
  for (const cv::Point2f& q : p0) {
    float lo = 1e9f, hi = 0, best = 0, best_d2 = 1e9f;
    for (int dv = -r; dv <= r; ++dv)
      for (int du = -r; du <= r; ++du) {
        const int u = static_cast<int>(std::lround(q.x)) + du, v = static_cast<int>(std::lround(q.y)) + dv;
        if (u < 0 || v < 0 || u >= depth.cols || v >= depth.rows) continue;
        const float d = depth.at<float>(v, u);
        if (d <= 0) continue;
        lo = std::min(lo, d);
        hi = std::max(hi, d);
        const float d2 = static_cast<float>((u - q.x) * (u - q.x) + (v - q.y) * (v - q.y));
        if (d2 < best_d2) best_d2 = d2, best = d;
      }
    if (best <= 0 || hi > lo * (1 + o.depth_consistency)) continue;
    out.X.emplace_back(static_cast<float>(best * (q.x - K.cx) / K.fx), static_cast<float>(best * (q.y - K.cy) / K.fy), best);
    out.q0.push_back(q);
  }
  return out;
}

// Tracked on the half-resolution pair too (sub-pixel there is still a fifth of a pixel here, and
// the PnP averages over the corners), in its coordinates. Each track starts where the INS
// relative pose puts it (a turning ego rotates the whole image by tens of pixels per frame).
// The tracked corners' points (Xk) and full-resolution pixels in image k (qk).
void TrackStaticCorners(const cv::Mat& h0, const cv::Mat& h1, const StaticCorners& c, const Iso3& T_C1_C0_ins,
                        const CameraIntrinsics& K, const CameraEgoOptions& o, std::vector<cv::Point3f>& Xk,
                        std::vector<cv::Point2f>& qk) {
  std::vector<cv::Point2f> hq0(c.q0.size()), start(c.q0.size());
  for (size_t i = 0; i < c.q0.size(); ++i) {
    hq0[i] = 0.5f * (c.q0[i] - cv::Point2f(0.5f, 0.5f));
    const Vec3 Y = T_C1_C0_ins * Vec3(c.X[i].x, c.X[i].y, c.X[i].z);
    const cv::Point2f pred = Y.z() > 0.5 ? cv::Point2f(static_cast<float>(K.fx * Y.x() / Y.z() + K.cx), static_cast<float>(K.fy * Y.y() / Y.z() + K.cy))
                                         : c.q0[i];
    start[i] = 0.5f * (pred - cv::Point2f(0.5f, 0.5f));
  }
  const KltTracks tracks = TrackForwardBackward(h0, h1, hq0, start, o.lk_window_px, o.lk_levels - 1, 0.5 * o.forward_backward_px);
  for (size_t i = 0; i < c.q0.size(); ++i)
    if (tracks.ok[i]) {
      Xk.push_back(c.X[i]);
      qk.push_back(2.0f * tracks.p1[i] + cv::Point2f(0.5f, 0.5f));
    }
}

// PnP of camera k against the points in camera k−1's frame, from the INS guess (rvec, tvec):
// Levenberg–Marquardt with shrinking inlier gates (the guess is good to a fraction of a degree, so
// no minimal-set RANSAC is needed): 8 px, 3 px, then ransac_px. Returns the final inliers.
std::vector<int> RefinePnP(const std::vector<cv::Point3f>& Xk, const std::vector<cv::Point2f>& qk, const cv::Mat& Kcv,
                           const CameraEgoOptions& o, cv::Mat& rvec, cv::Mat& tvec) {
  std::vector<int> inliers(Xk.size());
  for (size_t i = 0; i < Xk.size(); ++i) inliers[i] = static_cast<int>(i);
  for (const double gate : {8.0, 3.0, o.ransac_px}) {
    std::vector<cv::Point3f> Xi;
    std::vector<cv::Point2f> qi;
    for (int i : inliers) {
      Xi.push_back(Xk[static_cast<size_t>(i)]);
      qi.push_back(qk[static_cast<size_t>(i)]);
    }
    if (static_cast<int>(Xi.size()) < o.min_inliers) break;
    cv::solvePnPRefineLM(Xi, qi, Kcv, cv::noArray(), rvec, tvec);
    std::vector<cv::Point2f> proj;
    cv::projectPoints(Xk, rvec, tvec, Kcv, cv::noArray(), proj);
    inliers.clear();
    for (size_t i = 0; i < Xk.size(); ++i)
      if (std::hypot(proj[i].x - qk[i].x, proj[i].y - qk[i].y) <= gate) inliers.push_back(static_cast<int>(i));
  }
  return inliers;
}

// The PnP's own uncertainty on its inliers: σ² (JᵀJ)⁻¹ with σ the reprojection RMS. The rotation
// vector's σ is the relative rotation's; the translation is camera k's, the same frame the
// velocity's position error is in up to a rotation. Each the largest axis of its block.
void PnPUncertainty(const std::vector<cv::Point3f>& Xk, const std::vector<cv::Point2f>& qk, const std::vector<int>& inliers,
                    const cv::Mat& Kcv, const cv::Mat& rvec, const cv::Mat& tvec, CameraEgoMotion& out) {
  std::vector<cv::Point3f> Xi;
  std::vector<cv::Point2f> qi;
  for (int i : inliers) {
    Xi.push_back(Xk[static_cast<size_t>(i)]);
    qi.push_back(qk[static_cast<size_t>(i)]);
  }
  std::vector<cv::Point2f> proj;
  cv::Mat J;
  cv::projectPoints(Xi, rvec, tvec, Kcv, cv::noArray(), proj, J);
  double sq = 0;
  for (size_t i = 0; i < Xi.size(); ++i) sq += std::pow(proj[i].x - qi[i].x, 2) + std::pow(proj[i].y - qi[i].y, 2);
  const double s2 = sq / std::max<double>(1.0, 2.0 * static_cast<double>(Xi.size()) - 6.0);
  Eigen::MatrixXd Je;
  cv::cv2eigen(J.colRange(0, 6), Je);
  const Eigen::Matrix<double, 6, 6> cov = s2 * (Je.transpose() * Je).inverse();
  out.rotation_sigma_rad = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Mat3>(cov.topLeftCorner<3, 3>()).eigenvalues().maxCoeff()));
  out.translation_sigma_m = std::sqrt(std::max(0.0, Eigen::SelfAdjointEigenSolver<Mat3>(cov.bottomRightCorner<3, 3>()).eigenvalues().maxCoeff()));
}

CameraEgoMotion Fallback(const Iso3& T_W_C1_ins, const char* reason) {
  CameraEgoMotion out;
  out.T_W_Ccur = T_W_C1_ins;
  out.reason = reason;
  return out;
}

}  // namespace

CameraEgoMotion EstimateCameraEgoMotion(const cv::Mat& g0, const cv::Mat& g1, const std::vector<Vec3>& statics,
                                        const Iso3& T_W_C0, const Iso3& T_W_C1_ins, const CameraIntrinsics& K,
                                        const CameraEgoOptions& o) {
  if (g0.empty() || g1.empty() || g0.size() != g1.size()) return Fallback(T_W_C1_ins, "no_image");
  const cv::Mat depth = StaticDepth(statics, T_W_C0, g0.size(), K, o);
  // Corners on the half-resolution image: the sensor noise makes full-resolution Shi–Tomasi
  // return a flood of weak maxima whose sorting dominates the cost (≈ 25× slower here).
  cv::Mat h0, h1;
  cv::resize(g0, h0, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
  cv::resize(g1, h1, h0.size(), 0, 0, cv::INTER_AREA);
  const StaticCorners corners = FindStaticCorners(h0, depth, K, o);
  if (static_cast<int>(corners.q0.size()) < o.min_inliers) return Fallback(T_W_C1_ins, "few_static_features");
  const Iso3 T_C1_C0_ins = T_W_C1_ins.inverse() * T_W_C0;
  std::vector<cv::Point3f> Xk;
  std::vector<cv::Point2f> qk;
  TrackStaticCorners(h0, h1, corners, T_C1_C0_ins, K, o, Xk, qk);
  if (static_cast<int>(qk.size()) < o.min_inliers) return Fallback(T_W_C1_ins, "few_static_features");
  cv::Mat R_cv, rvec, tvec;
  cv::eigen2cv(Eigen::Matrix3d(T_C1_C0_ins.linear()), R_cv);
  cv::Rodrigues(R_cv, rvec);
  const Vec3 t_ins = T_C1_C0_ins.translation();
  tvec = (cv::Mat_<double>(3, 1) << t_ins.x(), t_ins.y(), t_ins.z());
  const cv::Mat Kcv = (cv::Mat_<double>(3, 3) << K.fx, 0, K.cx, 0, K.fy, K.cy, 0, 0, 1);
  const std::vector<int> inliers = RefinePnP(Xk, qk, Kcv, o, rvec, tvec);
  if (static_cast<int>(inliers.size()) < o.min_inliers) return Fallback(T_W_C1_ins, "pnp_failed");
  cv::Rodrigues(rvec, R_cv);
  Mat3 R;
  cv::cv2eigen(R_cv, R);
  Iso3 T_C1_C0 = Iso3::Identity();
  T_C1_C0.linear() = R;
  T_C1_C0.translation() = Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  // Against the INS: a large disagreement means the PnP locked onto something moving.
  const Iso3 d = T_C1_C0_ins.inverse() * T_C1_C0;
  const double angle = Eigen::AngleAxisd(d.linear()).angle();
  if (angle > o.max_correction_deg * kDegToRad || d.translation().norm() > o.max_correction_m)
    return Fallback(T_W_C1_ins, "disagrees_with_ins");
  CameraEgoMotion out;
  out.T_W_Ccur = T_W_C0 * T_C1_C0.inverse();
  out.inliers = static_cast<int>(inliers.size());
  PnPUncertainty(Xk, qk, inliers, Kcv, rvec, tvec, out);
  out.valid = true;
  return out;
}

}  // namespace lidvel::fusion
