#include "fusion/camera_velocity.hpp"

#include "fusion/klt.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <tbb/parallel_for.h>

namespace lidvel::fusion {

namespace {

struct Projected {
  std::vector<cv::Point2f> px;
  std::vector<double> depth;   // camera z
};

Projected Project(const std::vector<Vec3>& pts_world, const Iso3& T_W_C, const CameraIntrinsics& K) {
  const Iso3 T_C_W = T_W_C.inverse();
  Projected out;
  for (const Vec3& p : pts_world) {
    const Vec3 c = T_C_W * p;
    if (c.z() < 0.5) continue;
    const double u = K.fx * c.x() / c.z() + K.cx, v = K.fy * c.y() / c.z() + K.cy;
    if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
    out.px.emplace_back(static_cast<float>(u), static_cast<float>(v));
    out.depth.push_back(c.z());
  }
  return out;
}

// Depth of the projected object point nearest to `q` (negative beyond `max_px`), and how
// uncertain that depth is at `q`: the depth slope across the points within `max_px` (their depth
// spread over the disc's diameter) times the distance from `q` to that nearest point.
struct FeatureDepth {
  double depth = -1, sigma = 0;
};
FeatureDepth NearestDepth(const Projected& p, const cv::Point2f& q, double max_px) {
  double best = max_px * max_px, lo = 1e18, hi = -1e18;
  FeatureDepth out;
  for (size_t i = 0; i < p.px.size(); ++i) {
    const double dx = p.px[i].x - q.x, dy = p.px[i].y - q.y, d2 = dx * dx + dy * dy;
    if (d2 > max_px * max_px) continue;
    lo = std::min(lo, p.depth[i]);
    hi = std::max(hi, p.depth[i]);
    if (d2 < best) {
      best = d2;
      out.depth = p.depth[i];
    }
  }
  if (out.depth > 0) out.sigma = (hi - lo) / (2 * max_px) * std::sqrt(best);
  return out;
}

Vec3 BackProject(const cv::Point2f& q, double depth, const Iso3& T_W_C, const CameraIntrinsics& K) {
  return T_W_C * Vec3(depth * (q.x - K.cx) / K.fx, depth * (q.y - K.cy) / K.fy, depth);
}

}  // namespace

CameraVelocity EstimateCameraVelocity(const CameraView& prev, const CameraView& cur, const CameraIntrinsics& K,
                                      double dt, const Vec3& v_depth, const CameraVelocityOptions& o) {
  CameraVelocity out;
  if (!prev.gray || !cur.gray || prev.gray->empty() || cur.gray->empty()) {
    out.reason = "no_image";
    return out;
  }
  if (cv::mean(*prev.gray)[0] < 3.0 || cv::mean(*cur.gray)[0] < 3.0) {
    out.reason = "black_image";
    return out;
  }
  if (dt <= 0) {
    out.reason = "no_previous";
    return out;
  }
  const Projected pp = Project(prev.object_points_world, prev.T_W_C, K);
  const Projected pc = Project(cur.object_points_world, cur.T_W_C, K);
  if (pp.px.size() < 5 || pc.px.size() < 5) {
    out.reason = "outside_image";
    return out;
  }
  // Work on the crop around the object in both images (plus the LK search reach), in its coordinates.
  cv::Rect roi = cv::boundingRect(pp.px) | cv::boundingRect(pc.px);
  const int pad = o.lk_window_px * (1 << std::max(0, o.lk_levels - 1)) / 2 + 8;
  roi = cv::Rect(roi.x - pad, roi.y - pad, roi.width + 2 * pad, roi.height + 2 * pad) & cv::Rect(0, 0, K.width, K.height);
  const cv::Point2f off(static_cast<float>(roi.x), static_cast<float>(roi.y));
  const cv::Mat g0 = (*prev.gray)(roi), g1 = (*cur.gray)(roi);
  // Corners only on the object: a mask of its projected lidar returns.
  cv::Mat mask = cv::Mat::zeros(g0.size(), CV_8U);
  const int r = std::max(1, static_cast<int>(std::lround(o.mask_radius_px)));
  for (const auto& q : pp.px) cv::circle(mask, q - off, r, cv::Scalar(255), cv::FILLED);
  if (prev.roi) {
    const double m = o.roi_margin_px;
    const cv::Rect box(cv::Point(static_cast<int>(std::floor(prev.roi->x - m - off.x)), static_cast<int>(std::floor(prev.roi->y - m - off.y))),
                       cv::Point(static_cast<int>(std::ceil(prev.roi->br().x + m - off.x)), static_cast<int>(std::ceil(prev.roi->br().y + m - off.y))));
    cv::Mat keep = cv::Mat::zeros(mask.size(), CV_8U);
    keep(box & cv::Rect(0, 0, mask.cols, mask.rows)).setTo(255);
    mask &= keep;
  }
  std::vector<cv::Point2f> p0;
  cv::goodFeaturesToTrack(g0, p0, o.max_corners, o.corner_quality, o.corner_min_distance_px, mask);
  if (static_cast<int>(p0.size()) < o.min_features) {
    out.reason = "few_features";
    return out;
  }
  // Each corner's depth in image k−1 from its nearest lidar return, looked up once.
  std::vector<FeatureDepth> depth0(p0.size());
  for (size_t i = 0; i < p0.size(); ++i) depth0[i] = NearestDepth(pp, p0[i] + off, 3 * o.mask_radius_px + 2);
  // Start each track where the lidar velocity (v_depth) and the camera poses put it: a near,
  // fast object moves tens of pixels between images, beyond what the pyramid finds on its own.
  // Corners without a nearby return start from the median of the predicted displacements.
  const Iso3 T_Ccur_W = cur.T_W_C.inverse();
  std::vector<cv::Point2f> p1(p0.size());
  std::vector<bool> predicted(p0.size(), false);
  std::vector<float> dx, dy;
  for (size_t i = 0; i < p0.size(); ++i) {
    p1[i] = p0[i];
    if (depth0[i].depth <= 0) continue;
    const Vec3 X1 = T_Ccur_W * (BackProject(p0[i] + off, depth0[i].depth, prev.T_W_C, K) + dt * v_depth);
    if (X1.z() <= 0.5) continue;
    p1[i] = cv::Point2f(static_cast<float>(K.fx * X1.x() / X1.z() + K.cx), static_cast<float>(K.fy * X1.y() / X1.z() + K.cy)) - off;
    predicted[i] = true;
    dx.push_back(p1[i].x - p0[i].x);
    dy.push_back(p1[i].y - p0[i].y);
  }
  if (!dx.empty()) {
    std::nth_element(dx.begin(), dx.begin() + static_cast<long>(dx.size() / 2), dx.end());
    std::nth_element(dy.begin(), dy.begin() + static_cast<long>(dy.size() / 2), dy.end());
    const cv::Point2f med(dx[dx.size() / 2], dy[dy.size() / 2]);
    for (size_t i = 0; i < p0.size(); ++i)
      if (!predicted[i]) p1[i] = p0[i] + med;
  }
  const KltTracks tracks = TrackForwardBackward(g0, g1, p0, p1, o.lk_window_px, o.lk_levels, o.forward_backward_px);
  std::vector<cv::Point2f> a, b;
  std::vector<size_t> source;   // the corner each surviving track started from
  for (size_t i = 0; i < p0.size(); ++i) {
    if (!tracks.ok[i]) continue;
    a.push_back(p0[i] + off);
    b.push_back(tracks.p1[i] + off);
    source.push_back(i);
  }
  if (static_cast<int>(a.size()) < o.min_features) {
    out.reason = "few_features";
    return out;
  }
  std::vector<uchar> inlier;
  const cv::Mat S = cv::estimateAffinePartial2D(a, b, inlier, cv::RANSAC, o.ransac_px);
  if (S.empty()) {
    out.reason = "few_features";
    return out;
  }
  // Back-projection at the corner's depth in image k−1; in image k the point lies on the ray of
  // its tracked corner, where its displacement along its line of sight is v_depth's (the lidar's
  // radial velocity is accurate, its tangential velocity is what the camera is for: only the
  // component along the line of sight enters; a depth taken from the returns of frame k could come
  // from another surface of the object).
  std::vector<Vec3> vel;
  std::vector<double> depth_rel;   // each kept feature's relative depth uncertainty, beside vel
  const Vec3 C0 = prev.T_W_C.translation(), C1 = cur.T_W_C.translation();
  for (size_t i = 0; i < a.size(); ++i) {
    if (!inlier[i]) continue;
    const FeatureDepth& fd = depth0[source[i]];
    if (fd.depth <= 0) continue;
    const Vec3 X0 = BackProject(a[i], fd.depth, prev.T_W_C, K);
    const Vec3 sight = (X0 - C0).normalized();
    const Vec3 ray1 = (BackProject(b[i], 1.0, cur.T_W_C, K) - C1).normalized();
    const double cos_rays = sight.dot(ray1);
    if (cos_rays < 0.5) continue;
    const double s1 = (sight.dot(X0 - C1) + dt * sight.dot(v_depth)) / cos_rays;
    if (s1 <= 0.5) continue;
    vel.push_back((C1 + s1 * ray1 - X0) / dt);
    depth_rel.push_back(std::max(o.depth_sigma_rel, fd.sigma / fd.depth));
  }
  const int n = static_cast<int>(vel.size());
  if (n < o.min_features) {
    out.reason = "few_features";
    return out;
  }
  // Robust mean: the median, then the mean of the tracks within 3 MAD of it.
  Vec3 med;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> c(n);
    for (int i = 0; i < n; ++i) c[i] = vel[i][k];
    std::nth_element(c.begin(), c.begin() + n / 2, c.end());
    med[k] = c[n / 2];
  }
  std::vector<double> dev(n);
  for (int i = 0; i < n; ++i) dev[i] = (vel[i] - med).norm();
  std::vector<double> sorted = dev;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  const double mad = std::max(1e-3, sorted[n / 2]);
  Vec3 mean = Vec3::Zero();
  int m = 0;
  double depth_sigma_rel = 0;
  for (int i = 0; i < n; ++i)
    if (dev[i] <= 3 * 1.4826 * mad) {
      mean += vel[i];
      depth_sigma_rel += depth_rel[static_cast<size_t>(i)];
      ++m;
    }
  depth_sigma_rel /= m;
  mean /= m;
  Mat3 C = Mat3::Zero();
  for (int i = 0; i < n; ++i)
    if (dev[i] <= 3 * 1.4826 * mad) C += (vel[i] - mean) * (vel[i] - mean).transpose();
  // Standard error of the mean, floored by the flow noise, plus the depth uncertainty: the
  // tangential velocity scales with depth, so a relative depth error scales it alike (J = v).
  // The depth error is the features' mean relative depth uncertainty, not divided by m: the
  // features of one surface share it.
  double depth = 0;
  for (double d : pp.depth) depth += d;
  depth /= static_cast<double>(pp.depth.size());
  const double flow_floor = o.flow_sigma_px * depth / std::min(K.fx, K.fy) / dt;
  const double rot = cur.relative_rotation_sigma_rad >= 0 ? cur.relative_rotation_sigma_rad
                                                           : std::sqrt(2.0) * o.pose_rotation_sigma_deg * kDegToRad;
  const double trans = cur.relative_translation_sigma_m >= 0 ? cur.relative_translation_sigma_m
                                                             : std::sqrt(2.0) * o.pose_translation_sigma_m;
  const double pose_floor = std::hypot(depth * rot, trans) / dt;
  // The flow floor is not divided by m: errors shared by every feature (drift of the pyramid,
  // depth) do not average out.
  out.covariance = C / std::max(1, m - 1) / m + Mat3::Identity() * (flow_floor * flow_floor + pose_floor * pose_floor) +
                   depth_sigma_rel * depth_sigma_rel * mean * mean.transpose();
  out.v = mean;
  out.features = m;
  out.valid = true;
  return out;
}

std::vector<CameraVelocity> EstimateCameraVelocities(const std::vector<CameraRequest>& requests, const CameraIntrinsics& K,
                                                     const CameraVelocityOptions& o) {
  std::vector<CameraVelocity> out(requests.size());
  tbb::parallel_for(size_t{0}, requests.size(), [&](size_t i) {
    const CameraRequest& q = requests[i];
    out[i] = EstimateCameraVelocity(q.prev, q.cur, K, q.dt_s, q.v_depth, o);
  });
  return out;
}

}  // namespace lidvel::fusion
