#include "odometry/lidar_odometry.hpp"

#include <algorithm>

#include "odometry/registration.hpp"

namespace lidvel::odometry {

namespace {

// Times within this of each other are the same instant (the files print 9 decimals).
constexpr double kSameTime_s = 1e-9;

// A relative motion over one span carried to f times that span at the same rate.
Iso3 ScaleMotion(const Iso3& delta, double f) {
  return MakePose(f * delta.translation(), ExpSO3(f * LogSO3(delta.linear())));
}

std::vector<Vec3> Transform(const Iso3& T, const std::vector<Vec3>& p) {
  std::vector<Vec3> out(p.size());
  for (size_t i = 0; i < p.size(); ++i) out[i] = T * p[i];
  return out;
}

}  // namespace

LidarOdometry::LidarOdometry(OdometryOptions options, const Iso3& T_B_L)
    : o_(std::move(options)), T_B_L_(T_B_L),
      map_(o_.map_voxel_m, o_.max_points_per_voxel, o_.planarity, o_.min_plane_points), threshold_(o_) {}

FrameMotion LidarOdometry::MakeMotion(double t0, double t1, const Iso3& T0, const Iso3& T1, const std::vector<Mat3>* gyro) const {
  return gyro ? FrameMotion(t0, t1, T0, T1, *gyro) : FrameMotion(t0, t1, T0, T1);
}

Iso3 LidarOdometry::Bootstrap(const std::vector<Vec3>& points, const std::vector<double>& dt, double t0, double t1,
                              const std::vector<Mat3>* gyro, int* iterations) const {
  // With the motion guess wrong by a twist ε over the frame, a point taken at s = (t − t0)/T is
  // placed off by about exp(s ε): the frame's early half (mean s_e) and its late half (mean s_l)
  // disagree by δ = exp((s_l − s_e) ε), which registering the late half on the early half
  // measures; the guess is corrected by exp(ε) and the frame deskewed again.
  const double span = t1 - t0, mid = 0.5 * span;
  double se = 0, sl = 0;
  int ne = 0, nl = 0;
  for (double d : dt) (d < mid ? (se += d, ++ne) : (sl += d, ++nl));
  Iso3 delta = Iso3::Identity();
  if (gyro) delta.linear() = gyro->back();
  if (ne == 0 || nl == 0) return delta;
  const double ds = (sl / nl - se / ne) / span;
  for (int it = 0; it < o_.bootstrap_iterations; ++it) {
    const FrameMotion motion = MakeMotion(t0, t1, Iso3::Identity(), delta, gyro);
    const std::vector<Vec3> world = Transform(delta, Deskew(points, dt, motion));
    std::vector<Vec3> early, late;
    for (size_t i = 0; i < world.size(); ++i) (dt[i] < mid ? early : late).push_back(world[i]);
    VoxelHashMap half(o_.map_voxel_m, o_.max_points_per_voxel, o_.planarity, o_.min_plane_points);
    half.Add(VoxelDownsample(early, o_.frame_voxel_m));
    // The threshold shrinks as the guess improves: from the initial one (a frame at highway
    // speed moves the halves apart by ~1 m) down to the floor.
    const double tau = std::max(o_.min_threshold_m, o_.initial_threshold_m / (1 << it));
    const RegistrationSummary reg =
        Register(VoxelDownsample(late, o_.registration_voxel_m), half, Iso3::Identity(), tau, tau * o_.kernel_fraction, o_);
    *iterations += reg.iterations;
    const Vec3 eps_r = LogSO3(reg.T.linear()) / ds;
    const Vec3 eps_t = reg.T.translation() / ds;
    const Mat3 E = ExpSO3(eps_r);
    delta = MakePose(E * delta.translation() + eps_t, E * delta.linear());
  }
  return delta;
}

FrameOdometry LidarOdometry::RegisterFrame(const PointCloud& cloud, double t0, double t1, const std::vector<ImuSample>* imu,
                                           const std::vector<MovingBox>& moving) {
  FrameOdometry r;
  const double span = t1 - t0;
  std::vector<Vec3> pts;
  std::vector<double> dt;
  pts.reserve(cloud.size());
  dt.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const double range = cloud.xyz[i].norm();
    if (range < o_.min_range_m || range > o_.max_range_m) continue;
    pts.push_back(T_B_L_ * cloud.xyz[i]);
    dt.push_back(cloud.t[i]);
  }
  r.points = static_cast<int>(pts.size());

  std::optional<std::vector<Mat3>> gyro;
  if (o_.use_imu && imu && ImuCovers(*imu, t0, t1)) {
    gyro = GyroIncrements(*imu, t0, t1, std::max(1, o_.samples_per_frame), gyro_bias_);
    r.used_imu = true;
  }
  const std::vector<Mat3>* G = gyro ? &*gyro : nullptr;

  // The start pose: the previous frame's end, or, after a gap, that carried on at its rate.
  const bool first = poses_.empty();
  Iso3 T0 = Iso3::Identity();
  if (!first) {
    T0 = poses_.back().T;
    const double gap = t0 - poses_.back().t;
    if (gap > kSameTime_s && last_delta_) T0 = T0 * ScaleMotion(*last_delta_, gap / last_span_s_);
  }
  // The prediction: the previous frame's motion in the body frame (constant velocity), its
  // rotation replaced by the gyro's when there is one.
  int iterations = 0;
  Iso3 T1_pred;
  if (first) {
    T1_pred = Bootstrap(pts, dt, t0, t1, G, &iterations);
    r.bootstrap = true;
  } else {
    Iso3 delta = last_delta_ ? ScaleMotion(*last_delta_, span / last_span_s_) : Iso3::Identity();
    if (G) delta.linear() = G->back();
    T1_pred = T0 * delta;
  }

  // Moving objects out: tested on the points placed in the world by the predicted motion.
  if (!moving.empty()) {
    const FrameMotion pred = MakeMotion(t0, t1, T0, T1_pred, G);
    const std::vector<Vec3> approx = Transform(T1_pred, Deskew(pts, dt, pred));
    const std::vector<char> inside = InsideMovingBoxes(approx, dt, t0, moving, o_);
    size_t k = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (inside[i]) continue;
      pts[k] = pts[i];
      dt[k++] = dt[i];
    }
    r.excluded = static_cast<int>(pts.size() - k);
    pts.resize(k);
    dt.resize(k);
  }

  Iso3 T1 = T1_pred;
  const double tau = threshold_.Value();
  r.threshold_m = tau;
  std::vector<Vec3> frame;
  for (int pass = 0; pass < std::max(1, o_.deskew_passes); ++pass) {
    frame = VoxelDownsample(Deskew(pts, dt, MakeMotion(t0, t1, T0, T1, G)), o_.frame_voxel_m);
    if (map_.empty()) break;
    const std::vector<Vec3> keypoints = VoxelDownsample(frame, o_.registration_voxel_m);
    const RegistrationSummary reg = Register(keypoints, map_, T1, tau, tau * o_.kernel_fraction, o_);
    T1 = reg.T;
    r.keypoints = static_cast<int>(keypoints.size());
    r.correspondences = reg.correspondences;
    iterations += reg.iterations;
  }
  r.iterations = iterations;
  if (!first && (T0.inverse() * T1).translation().norm() > o_.min_motion_m) threshold_.Update(T1_pred.inverse() * T1);
  if (G) {
    // What the registration turned beyond the gyro over the frame is the bias still in it:
    // G ≈ exp((ω + b − b̂) T), so the residual log(Gᵀ R0ᵀ R1) ≈ −(b − b̂) T. A running mean over
    // the frames (capped, so a slow drift is followed) removes it from the next prediction.
    const Vec3 residual = LogSO3(G->back().transpose() * T0.linear().transpose() * T1.linear());
    constexpr int kBiasWindow = 50;
    if (!first) {
      bias_frames_ = std::min(bias_frames_ + 1, kBiasWindow);
      gyro_bias_ -= residual / span / bias_frames_;
    }
  }

  // The map: the registered frame, less what the map contradicts.
  std::vector<Vec3> world = Transform(T1, frame);
  if (!map_.empty()) {
    size_t k = 0;
    for (const Vec3& p : world) {
      if (!map_.Nearest(p, tau) && map_.PointsInVoxel(p) >= o_.contradiction_min_points) {
        ++r.contradicted;
        continue;
      }
      world[k++] = p;
    }
    world.resize(k);
  }
  map_.Add(world);
  map_.RemoveFarFrom(T1.translation(), o_.max_range_m);

  const FrameMotion motion = MakeMotion(t0, t1, T0, T1, G);
  const int n = std::max(1, o_.samples_per_frame);
  for (int j = first ? 0 : 1; j <= n; ++j) {
    const double t = t0 + span * j / n;
    r.poses.push_back({t, motion.At(t)});
  }
  // A frame after a gap starts later than the stream's end: its start pose joins the stream.
  if (!first && t0 - poses_.back().t > kSameTime_s) r.poses.insert(r.poses.begin(), {t0, T0});
  poses_.insert(poses_.end(), r.poses.begin(), r.poses.end());
  last_delta_ = T0.inverse() * T1;
  last_span_s_ = span;
  return r;
}

}  // namespace lidvel::odometry
