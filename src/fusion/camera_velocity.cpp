#include "fusion/camera_velocity.hpp"

#include "fusion/klt.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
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

// The mean camera depth of the projected returns (Project keeps at least one before it is used).
double MeanDepth(const Projected& p) {
  double depth = 0;
  for (double d : p.depth) depth += d;
  return depth / static_cast<double>(p.depth.size());
}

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

}  // namespace

NearestReturns ProjectNearestReturns(const std::vector<Vec3>& points_world, const std::vector<int>& label, const Iso3& T_W_C,
                                     const CameraIntrinsics& K) {
  NearestReturns n{cv::Mat(K.height, K.width, CV_32F, cv::Scalar(std::numeric_limits<float>::infinity())),
                   cv::Mat(K.height, K.width, CV_32S, cv::Scalar(-1))};
  const Iso3 T_C_W = T_W_C.inverse();
  for (size_t i = 0; i < points_world.size(); ++i) {
    const Vec3 c = T_C_W * points_world[i];
    if (c.z() < 0.5) continue;
    const double u = K.fx * c.x() / c.z() + K.cx, v = K.fy * c.y() / c.z() + K.cy;
    if (!(u >= 0 && v >= 0 && u < K.width && v < K.height)) continue;
    float& d = n.depth.at<float>(static_cast<int>(v), static_cast<int>(u));
    if (c.z() >= d) continue;
    d = static_cast<float>(c.z());
    n.label.at<int>(static_cast<int>(v), static_cast<int>(u)) = i < label.size() ? label[i] : -1;
  }
  return n;
}

namespace {

Vec3 BackProject(const cv::Point2f& q, double depth, const Iso3& T_W_C, const CameraIntrinsics& K) {
  return T_W_C * Vec3(depth * (q.x - K.cx) / K.fx, depth * (q.y - K.cy) / K.fy, depth);
}

// The pixels of `roi` within r of a return of something else nearer than the object's nearest
// return by `margin`: an occluder's (or the road's in front) footprint, as a mask of radius r
// draws the object's own.
cv::Mat Occluded(const NearestReturns& n, int label, const cv::Rect& roi, const Projected& pp, int r, double margin) {
  double nearest = 1e18;
  for (double d : pp.depth) nearest = std::min(nearest, d);
  cv::Mat occluder = n.depth(roi) < static_cast<float>(nearest - margin);
  occluder &= n.label(roi) != label;
  cv::dilate(occluder, occluder, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * r + 1, 2 * r + 1)));
  return occluder;
}

// The crop around the object in both images (plus the LK search reach) and the corners of image
// k−1 on the object: a mask of its projected lidar returns, cut by its 2D detection when it has one.
struct Corners {
  cv::Rect roi;
  cv::Point2f off;                  // the crop's origin: corner coordinates are relative to it
  std::vector<cv::Point2f> p0;
};

Corners FindCorners(const CameraView& prev, const Projected& pp, const Projected& pc, const CameraIntrinsics& K,
                    const CameraVelocityOptions& o, bool wider) {
  Corners c;
  c.roi = cv::boundingRect(pp.px) | cv::boundingRect(pc.px);
  const int pad = o.lk_window_px * (1 << std::max(0, o.lk_levels - 1)) / 2 + 8;
  c.roi = cv::Rect(c.roi.x - pad, c.roi.y - pad, c.roi.width + 2 * pad, c.roi.height + 2 * pad) & cv::Rect(0, 0, K.width, K.height);
  c.off = cv::Point2f(static_cast<float>(c.roi.x), static_cast<float>(c.roi.y));
  const cv::Mat g0 = (*prev.gray)(c.roi);
  cv::Mat mask = cv::Mat::zeros(g0.size(), CV_8U);
  const int first_r = std::max(1, static_cast<int>(std::lround(o.mask_radius_px)));
  const int r = wider ? std::max(1, static_cast<int>(std::lround(o.sparse_mask_radius_px))) : first_r;
  for (const auto& q : pp.px) cv::circle(mask, q - c.off, r, cv::Scalar(255), cv::FILLED);
  if (wider) {
    // The second try's wider discs fill the returns' outline but reach beyond it no farther than
    // the first try's: beyond lies the road or the next car, whose features move otherwise.
    std::vector<cv::Point> local, hull;
    for (const auto& q : pp.px) local.emplace_back(cvRound(q.x - c.off.x), cvRound(q.y - c.off.y));
    cv::convexHull(local, hull);
    cv::Mat inside = cv::Mat::zeros(mask.size(), CV_8U);
    cv::fillConvexPoly(inside, hull, cv::Scalar(255));
    cv::polylines(inside, hull, true, cv::Scalar(255), 2 * first_r + 1);
    mask &= inside;
  }
  if (prev.nearest && o.occluder_margin_m > 0) mask &= ~Occluded(*prev.nearest, prev.label, c.roi, pp, first_r, o.occluder_margin_m);
  if (prev.roi) {
    const double m = o.roi_margin_px;
    const cv::Point2f off = c.off;
    const cv::Rect box(cv::Point(static_cast<int>(std::floor(prev.roi->x - m - off.x)), static_cast<int>(std::floor(prev.roi->y - m - off.y))),
                       cv::Point(static_cast<int>(std::ceil(prev.roi->br().x + m - off.x)), static_cast<int>(std::ceil(prev.roi->br().y + m - off.y))));
    cv::Mat keep = cv::Mat::zeros(mask.size(), CV_8U);
    keep(box & cv::Rect(0, 0, mask.cols, mask.rows)).setTo(255);
    mask &= keep;
  }
  cv::goodFeaturesToTrack(g0, c.p0, o.max_corners, o.corner_quality, o.corner_min_distance_px, mask);
  return c;
}

// Start each track where the lidar velocity (v_depth) and the camera poses put it: a near, fast
// object moves tens of pixels between images, beyond what the pyramid finds on its own. Corners
// without a nearby return start from the median of the predicted displacements.
std::vector<cv::Point2f> SeedTracks(const Corners& c, const std::vector<FeatureDepth>& depth0, const CameraView& prev,
                                    const CameraView& cur, const CameraIntrinsics& K, double dt, const Vec3& v_depth) {
  const std::vector<cv::Point2f>& p0 = c.p0;
  const Iso3 T_Ccur_W = cur.T_W_C.inverse();
  std::vector<cv::Point2f> p1(p0.size());
  std::vector<bool> predicted(p0.size(), false);
  std::vector<float> dx, dy;
  for (size_t i = 0; i < p0.size(); ++i) {
    p1[i] = p0[i];
    if (depth0[i].depth <= 0) continue;
    const Vec3 X1 = T_Ccur_W * (BackProject(p0[i] + c.off, depth0[i].depth, prev.T_W_C, K) + dt * v_depth);
    if (X1.z() <= 0.5) continue;
    p1[i] = cv::Point2f(static_cast<float>(K.fx * X1.x() / X1.z() + K.cx), static_cast<float>(K.fy * X1.y() / X1.z() + K.cy)) - c.off;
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
  return p1;
}

// One feature's world velocity, its relative depth uncertainty, and the velocity's derivative
// with respect to a relative error ε of its depth in image k−1.
struct FeatureVelocity {
  Vec3 v;
  double depth_sigma_rel;
  Vec3 d_v_d_eps;
};

// Back-projection at the corner's depth in image k−1; in image k the point lies on the ray of
// its tracked corner, where its displacement along its line of sight is v_depth's (the lidar's
// radial velocity is accurate, its tangential velocity is what the camera is for: only the
// component along the line of sight enters; a depth taken from the returns of frame k could come
// from another surface of the object).
//
// A relative depth error ε moves X0 = C0 + d·s to C0 + (1+ε)d·s (s the unit sight line) and the
// distance along ray k, s1 = (s·(X0 − C1) + Δt s·v_depth) / cos, by ε d / cos, so that
// ∂v/∂ε = d (ray1 / cos − s) / Δt: the camera-relative displacement scales with the depth, the
// camera's own motion C1 − C0 does not. Across the line of sight this is v − (C1 − C0)/Δt, the
// relative velocity; along it the lidar's radial displacement does not scale either.
std::optional<FeatureVelocity> FeatureWorldVelocity(const cv::Point2f& a, const cv::Point2f& b, const FeatureDepth& fd,
                                                    const CameraView& prev, const CameraView& cur, const CameraIntrinsics& K,
                                                    double dt, const Vec3& v_depth, const CameraVelocityOptions& o) {
  if (fd.depth <= 0) return std::nullopt;
  const Vec3 C0 = prev.T_W_C.translation(), C1 = cur.T_W_C.translation();
  const Vec3 X0 = BackProject(a, fd.depth, prev.T_W_C, K);
  const Vec3 sight = (X0 - C0).normalized();
  const Vec3 ray1 = (BackProject(b, 1.0, cur.T_W_C, K) - C1).normalized();
  const double cos_rays = sight.dot(ray1);
  if (cos_rays < 0.5) return std::nullopt;
  const double s1 = (sight.dot(X0 - C1) + dt * sight.dot(v_depth)) / cos_rays;
  if (s1 <= 0.5) return std::nullopt;
  return FeatureVelocity{(C1 + s1 * ray1 - X0) / dt, std::max(o.depth_sigma_rel, fd.sigma / fd.depth),
                         fd.depth * (ray1 / cos_rays - sight) / dt};
}

// The flow noise every feature shares, as a velocity at depth `depth`: not divided by the features' count.
double FlowFloor(double depth, double dt, const CameraIntrinsics& K, const CameraVelocityOptions& o) {
  return o.flow_sigma_px * depth / std::min(K.fx, K.fy) / dt;
}

// The pose noise of the two images as a velocity at depth `depth` (RobustMean's floor).
double PoseFloor(const CameraView& cur, double depth, double dt, const CameraVelocityOptions& o) {
  const double rot = cur.relative_rotation_sigma_rad >= 0 ? cur.relative_rotation_sigma_rad
                                                           : std::sqrt(2.0) * o.pose_rotation_sigma_deg * kDegToRad;
  const double trans = cur.relative_translation_sigma_m >= 0 ? cur.relative_translation_sigma_m
                                                             : std::sqrt(2.0) * o.pose_translation_sigma_m;
  return std::hypot(depth * rot, trans) / dt;
}

// The features' robust mean and its covariance.
CameraVelocity RobustMean(const std::vector<FeatureVelocity>& f, const CameraView& cur, const Projected& pp,
                          const CameraIntrinsics& K, double dt, const CameraVelocityOptions& o) {
  CameraVelocity out;
  const int n = static_cast<int>(f.size());
  // The median per axis, then the mean of the features within kTrim · 1.4826 · MAD of it, the MAD
  // that of the 3-D deviations' norms. For isotropic Gaussian errors the norm's median is
  // 1.538 σ, so the bound is ≈ 6.8 σ: it drops gross outliers only (the RANSAC on the image
  // motion has removed the rest), and the mean keeps the efficiency of the inliers.
  constexpr double kTrim = 3.0;
  Vec3 med;
  for (int k = 0; k < 3; ++k) {
    std::vector<double> c(n);
    for (int i = 0; i < n; ++i) c[i] = f[i].v[k];
    std::nth_element(c.begin(), c.begin() + n / 2, c.end());
    med[k] = c[n / 2];
  }
  std::vector<double> dev(n);
  for (int i = 0; i < n; ++i) dev[i] = (f[i].v - med).norm();
  std::vector<double> sorted = dev;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  const double mad = std::max(1e-3, sorted[n / 2]);
  Vec3 mean = Vec3::Zero(), jacobian = Vec3::Zero();
  int m = 0;
  double depth_sigma_rel = 0;
  for (int i = 0; i < n; ++i)
    if (dev[i] <= kTrim * 1.4826 * mad) {
      mean += f[i].v;
      jacobian += f[i].d_v_d_eps;
      depth_sigma_rel += f[i].depth_sigma_rel;
      ++m;
    }
  depth_sigma_rel /= m;
  mean /= m;
  jacobian /= m;
  Mat3 C = Mat3::Zero();
  for (int i = 0; i < n; ++i)
    if (dev[i] <= kTrim * 1.4826 * mad) C += (f[i].v - mean) * (f[i].v - mean).transpose();
  // Standard error of the mean, floored by the flow and pose noise, plus the depth uncertainty
  // through the mean Jacobian ∂v/∂ε. The depth error is the features' mean relative depth
  // uncertainty, not divided by m: the features of one surface share it.
  const double depth = MeanDepth(pp);
  const double flow_floor = FlowFloor(depth, dt, K, o);
  const double pose_floor = PoseFloor(cur, depth, dt, o);
  // The flow floor is not divided by m: errors shared by every feature (drift of the pyramid,
  // depth) do not average out.
  out.covariance = C / std::max(1, m - 1) / m + Mat3::Identity() * (flow_floor * flow_floor + pose_floor * pose_floor) +
                   depth_sigma_rel * depth_sigma_rel * jacobian * jacobian.transpose();
  out.v = mean;
  out.depth_jacobian = jacobian;
  out.features = m;
  out.valid = true;
  return out;
}

CameraVelocity Invalid(const char* reason) {
  CameraVelocity out;
  out.reason = reason;
  return out;
}

}  // namespace

int PyramidLevels(double seed_sigma_px, const CameraVelocityOptions& o) {
  int levels = o.lk_levels;
  // Each level of the pyramid reaches half a window at its own scale: 2^0 + … + 2^l of them.
  const auto reach = [&](int l) { return 0.5 * o.lk_window_px * static_cast<double>((2 << l) - 1); };
  while (levels < o.lk_max_levels && reach(levels) < o.seed_reach_sigmas * seed_sigma_px) ++levels;
  return levels;
}

namespace {

// The corners of image k−1 tracked into image k and turned into the velocity.
CameraVelocity TrackAndMeasure(const CameraView& prev, const CameraView& cur, const Projected& pp, const Projected& pc,
                               const CameraIntrinsics& K, double dt, const Vec3& v_depth, const CameraVelocityOptions& o,
                               bool wider = false) {
  const Corners corners = FindCorners(prev, pp, pc, K, o, wider);
  const double r = wider ? o.sparse_mask_radius_px : o.mask_radius_px;
  const std::vector<cv::Point2f>& p0 = corners.p0;
  if (static_cast<int>(p0.size()) < o.min_features) return Invalid("few_corners");
  // Each corner's depth in image k−1 from its nearest lidar return, looked up once.
  std::vector<FeatureDepth> depth0(p0.size());
  for (size_t i = 0; i < p0.size(); ++i) depth0[i] = NearestDepth(pp, p0[i] + corners.off, 3 * r + 2);
  const std::vector<cv::Point2f> p1 = SeedTracks(corners, depth0, prev, cur, K, dt, v_depth);
  const cv::Mat g0 = (*prev.gray)(corners.roi), g1 = (*cur.gray)(corners.roi);
  const KltTracks tracks = TrackForwardBackward(g0, g1, p0, p1, o.lk_window_px, o.lk_levels, o.forward_backward_px);
  std::vector<cv::Point2f> a, b;
  std::vector<size_t> source;   // the corner each surviving track started from
  for (size_t i = 0; i < p0.size(); ++i) {
    if (!tracks.ok[i]) continue;
    a.push_back(p0[i] + corners.off);
    b.push_back(tracks.p1[i] + corners.off);
    source.push_back(i);
  }
  if (static_cast<int>(a.size()) < o.min_features) return Invalid("few_features");
  std::vector<uchar> inlier;
  const cv::Mat S = cv::estimateAffinePartial2D(a, b, inlier, cv::RANSAC, o.ransac_px);
  if (S.empty()) return Invalid("few_features");
  std::vector<FeatureVelocity> features;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!inlier[i]) continue;
    const auto f = FeatureWorldVelocity(a[i], b[i], depth0[source[i]], prev, cur, K, dt, v_depth, o);
    if (f) features.push_back(*f);
  }
  if (static_cast<int>(features.size()) < o.min_features) return Invalid("few_features");
  CameraVelocity out = RobustMean(features, cur, pp, K, dt, o);
  // The scene-relative velocity serves the still cue only, which a wider mask's features (some
  // of them, perhaps, the background's) must not drive.
  if (!o.still_cue || wider) return out;
  std::vector<SceneFeature> scene;
  for (size_t i = 0; i < a.size(); ++i) {
    const FeatureDepth& fd = depth0[source[i]];
    if (inlier[i] && fd.depth > 0) scene.push_back({a[i], b[i], fd.depth, std::max(o.depth_sigma_rel, fd.sigma / fd.depth)});
  }
  const SceneVelocity sv = SceneRelativeVelocity(scene, prev, cur, K, dt, o);
  out.scene_valid = sv.valid;
  out.v_scene = sv.v;
  out.scene_covariance = sv.covariance;
  return out;
}

}  // namespace

SceneVelocity SceneRelativeVelocity(const std::vector<SceneFeature>& features, const CameraView& prev, const CameraView& cur,
                                    const CameraIntrinsics& K, double dt, const CameraVelocityOptions& o) {
  SceneVelocity out;
  if (features.size() < 3 || dt <= 0) return out;
  const Iso3 T_C_W = cur.T_W_C.inverse();
  const Mat3 R_C_W = T_C_W.rotation();
  // π_k(X) and its Jacobian ∂π_k/∂X (pixels per metre, world frame).
  const auto project = [&](const Vec3& X, Eigen::Matrix<double, 2, 3>* J) {
    const Vec3 c = T_C_W * X;
    if (J) {
      Eigen::Matrix<double, 2, 3> Jc;
      Jc << K.fx / c.z(), 0, -K.fx * c.x() / (c.z() * c.z()), 0, K.fy / c.z(), -K.fy * c.y() / (c.z() * c.z());
      *J = Jc * R_C_W;
    }
    return Eigen::Vector2d(K.fx * c.x() / c.z() + K.cx, K.fy * c.y() / c.z() + K.cy);
  };
  constexpr double kEps = 1e-3;   // the relative depth step of ∂v/∂ε
  Mat3 A = Mat3::Zero();
  Vec3 g = Vec3::Zero(), g_eps = Vec3::Zero();
  std::vector<Eigen::Matrix<double, 2, 3>> Js;
  std::vector<Eigen::Vector2d> rs;
  double depth = 0, sigma_eps = 0;
  for (const SceneFeature& f : features) {
    const Vec3 X = BackProject(f.a, f.depth, prev.T_W_C, K);
    const Vec3 X_eps = BackProject(f.a, f.depth * (1 + kEps), prev.T_W_C, K);
    if ((T_C_W * X).z() < 0.5 || (T_C_W * X_eps).z() < 0.5) continue;
    Eigen::Matrix<double, 2, 3> J;
    const Eigen::Vector2d b0 = project(X, &J);
    const Eigen::Vector2d d_b0 = (project(X_eps, nullptr) - b0) / kEps;
    const Eigen::Vector2d r(f.b.x - b0.x(), f.b.y - b0.y());
    A += J.transpose() * J * dt * dt;
    g += J.transpose() * r * dt;
    g_eps += J.transpose() * d_b0 * dt;
    Js.push_back(J);
    rs.push_back(r);
    depth += f.depth;
    sigma_eps += f.depth_sigma_rel;
  }
  const int n = static_cast<int>(rs.size());
  if (n < 3) return out;
  const Eigen::LDLT<Mat3> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) return out;
  out.v = ldlt.solve(g);
  double ss = 0;
  for (int i = 0; i < n; ++i) ss += (rs[i] - Js[i] * out.v * dt).squaredNorm();
  const double sigma_px2 = std::max(o.flow_sigma_px * o.flow_sigma_px, ss / (2 * n - 3));
  const Mat3 A_inv = ldlt.solve(Mat3::Identity());
  const Vec3 v_eps = A_inv * g_eps;   // −∂v/∂ε (a depth error shared by the features); only v_eps v_epsᵀ is used
  sigma_eps /= n;
  depth /= n;
  // As in RobustMean: the flow floor (errors every feature shares) not divided by n, and the poses' noise.
  const double flow_floor = FlowFloor(depth, dt, K, o);
  const double pose_floor = PoseFloor(cur, depth, dt, o);
  out.covariance = sigma_px2 * A_inv + sigma_eps * sigma_eps * v_eps * v_eps.transpose() +
                   Mat3::Identity() * (flow_floor * flow_floor + pose_floor * pose_floor);
  out.valid = out.v.allFinite() && out.covariance.allFinite();
  return out;
}

CameraVelocity EstimateCameraVelocity(const CameraView& prev, const CameraView& cur, const CameraIntrinsics& K,
                                      double dt, const Vec3& v_depth, const CameraVelocityOptions& o,
                                      double seed_sigma_mps) {
  if (!prev.gray || !cur.gray || prev.gray->empty() || cur.gray->empty()) return Invalid("no_image");
  if (cv::mean(*prev.gray)[0] < 3.0 || cv::mean(*cur.gray)[0] < 3.0) return Invalid("black_image");
  if (dt <= 0) return Invalid("no_previous");
  const Projected pp = Project(prev.object_points_world, prev.T_W_C, K);
  const Projected pc = Project(cur.object_points_world, cur.T_W_C, K);
  if (pp.px.size() < 5 || pc.px.size() < 5) return Invalid("outside_image");
  CameraVelocityOptions tried = o;
  CameraVelocity out = TrackAndMeasure(prev, cur, pp, pc, K, dt, v_depth, tried);
  out.levels = tried.lk_levels;
  if (!out.valid && out.reason == "few_features" && seed_sigma_mps > 0) {   // tracks lost, not no corners
    // Lost: once more with a pyramid that reaches the seed's uncertainty, if that is deeper.
    const int levels = PyramidLevels(seed_sigma_mps * dt * std::max(K.fx, K.fy) / std::max(MeanDepth(pp), 0.5), o);
    if (levels != tried.lk_levels) {
      tried.lk_levels = levels;
      out = TrackAndMeasure(prev, cur, pp, pc, K, dt, v_depth, tried);
      out.levels = levels;
    }
  }
  if (out.valid || (out.reason != "few_features" && out.reason != "few_corners") ||
      !(o.sparse_mask_radius_px > o.mask_radius_px))
    return out;
  // Too few corners or tracks on a sparse object's small mask: once more with a wider one.
  CameraVelocity wider = TrackAndMeasure(prev, cur, pp, pc, K, dt, v_depth, tried, true);
  wider.levels = tried.lk_levels;
  wider.wider_mask = true;
  return wider.valid ? wider : out;
}

std::vector<CameraVelocity> EstimateCameraVelocities(const std::vector<CameraRequest>& requests, const CameraIntrinsics& K,
                                                     const CameraVelocityOptions& o) {
  std::vector<CameraVelocity> out(requests.size());
  tbb::parallel_for(size_t{0}, requests.size(), [&](size_t i) {
    const CameraRequest& q = requests[i];
    CameraVelocityOptions oi = o;
    if (!q.second_try_wider) oi.sparse_mask_radius_px = 0;
    out[i] = EstimateCameraVelocity(q.prev, q.cur, K, q.dt_s, q.v_depth, oi, q.seed_sigma_mps);
  });
  return out;
}

}  // namespace lidvel::fusion
