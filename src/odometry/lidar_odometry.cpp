#include "odometry/lidar_odometry.hpp"

#include <algorithm>
#include <cmath>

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

LidarOdometry::Points LidarOdometry::InRange(const PointCloud& cloud) const {
  Points p;
  p.xyz.reserve(cloud.size());
  p.dt.reserve(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const double range = cloud.xyz[i].norm();
    if (range < o_.min_range_m || range > o_.max_range_m) continue;
    p.xyz.push_back(T_B_L_ * cloud.xyz[i]);
    p.dt.push_back(cloud.t[i]);
  }
  return p;
}

std::optional<std::vector<Mat3>> LidarOdometry::Gyro(const std::vector<ImuSample>* imu, double t0, double t1) const {
  if (!o_.use_imu || !imu || !ImuCovers(*imu, t0, t1)) return std::nullopt;
  return GyroIncrements(*imu, t0, t1, std::max(1, o_.samples_per_frame), gyro_bias_);
}

Iso3 LidarOdometry::Bootstrap(const Points& p0, double t0, double t1, const std::vector<Mat3>* G0, const LookAhead& next,
                              const std::vector<ImuSample>* imu, int* iterations) const {
  // No map and no motion history: the first frame's motion Δ is found with the second frame,
  // both deskewed under one constant velocity (Δ a frame), the second registered on the first,
  // and Δ taken as the registered two-frame motion's rate; iterated, each pass deskewing again.
  const Points p1 = InRange(*next.cloud_lidar);
  const auto G1 = Gyro(imu, next.t0, next.t1);
  const double span0 = t1 - t0, span1 = next.t1 - next.t0;
  Iso3 delta = Iso3::Identity();
  if (G0) delta.linear() = G0->back();
  for (int it = 0; it < std::max(1, o_.bootstrap_iterations); ++it) {
    const FrameMotion m0 = MakeMotion(t0, t1, Iso3::Identity(), delta, G0);
    VoxelHashMap first(o_.map_voxel_m, o_.max_points_per_voxel, o_.planarity, o_.min_plane_points);
    first.Add(VoxelDownsample(Transform(delta, Deskew(p0.xyz, p0.dt, m0)), o_.frame_voxel_m));
    const Iso3 start1 = delta * ScaleMotion(delta, (next.t0 - t1) / span0);
    const Iso3 end1 = start1 * ScaleMotion(delta, span1 / span0);
    const FrameMotion m1 = MakeMotion(next.t0, next.t1, start1, end1, G1 ? &*G1 : nullptr);
    const std::vector<Vec3> keypoints = VoxelDownsample(VoxelDownsample(Deskew(p1.xyz, p1.dt, m1), o_.frame_voxel_m), o_.registration_voxel_m);
    // The threshold shrinks as the guess improves: from the initial one (at highway speed the
    // first guess, standing still, is ~2 frames' travel off) down to the floor.
    const double tau = std::max(o_.min_threshold_m, o_.bootstrap_threshold_m / (1 << it));
    PosePrior prior;   // over both frames, from the first's start
    AddLateral(Iso3::Identity(), end1, next.t1 - t0, prior);
    const RegistrationSummary reg = Register(keypoints, first, end1, tau, tau * o_.kernel_fraction, o_, &prior);
    *iterations += reg.iterations;
    delta = ScaleMotion(reg.T, span0 / (next.t1 - t0));
  }
  return delta;
}

// The start pose: the previous frame's end, or, after a gap, that carried on at its rate.
Iso3 LidarOdometry::StartPose(double t0) const {
  if (poses_.empty()) return Iso3::Identity();
  Iso3 T0 = poses_.back().T;
  const double gap = t0 - poses_.back().t;
  if (gap > kSameTime_s && last_delta_) T0 = T0 * ScaleMotion(*last_delta_, gap / last_span_s_);
  return T0;
}

// The prediction: the previous frame's motion in the body frame (constant velocity), its rotation
// replaced by the gyro's when there is one; the first frame's from the second (Bootstrap).
Iso3 LidarOdometry::PredictEnd(const Points& in, double t0, double t1, const Iso3& T0, const std::vector<Mat3>* G, const LookAhead* next,
                               const std::vector<ImuSample>* imu, int* iterations, bool* bootstrap) const {
  const bool first = poses_.empty();
  if (first && next && next->cloud_lidar) {
    *bootstrap = true;
    return Bootstrap(in, t0, t1, G, *next, imu, iterations);
  }
  if (first) return G ? MakePose(Vec3::Zero(), G->back()) : Iso3::Identity();   // no second frame: standing still
  Iso3 delta = last_delta_ ? ScaleMotion(*last_delta_, (t1 - t0) / last_span_s_) : Iso3::Identity();
  if (G) delta.linear() = G->back();
  return T0 * delta;
}

// Moving objects out: tested on the points placed in the world by the predicted motion.
int LidarOdometry::RemoveMoving(Points& in, double t0, double t1, const Iso3& T0, const Iso3& T1_pred, const std::vector<Mat3>* G,
                                const std::vector<MovingBox>& moving) const {
  if (moving.empty()) return 0;
  std::vector<Vec3>& pts = in.xyz;
  std::vector<double>& dt = in.dt;
  const FrameMotion pred = MakeMotion(t0, t1, T0, T1_pred, G);
  const std::vector<Vec3> approx = Transform(T1_pred, Deskew(pts, dt, pred));
  const std::vector<char> inside = InsideMovingBoxes(approx, dt, t0, moving, o_);
  size_t k = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (inside[i]) continue;
    pts[k] = pts[i];
    dt[k++] = dt[i];
  }
  const int excluded = static_cast<int>(pts.size() - k);
  pts.resize(k);
  dt.resize(k);
  return excluded;
}

// The registration's priors: the gyro's rotation over the frame, the constant-velocity
// prediction's translation, and no sideways or vertical velocity (AddLateral). The velocity behind
// the prediction is the previous frame's mean, at its middle; the frame's mean velocity is
// a·(span + gap) away under an acceleration a, so the predicted end is off by a·span·(span + gap):
// σ accel_sigma_mps2 times that (none in the first frame, which has no motion to predict from and
// no map to register on).
PosePrior LidarOdometry::Prior(double t0, double t1, const Iso3& T0, const Iso3& T1_pred, const std::vector<Mat3>* G) const {
  PosePrior prior;
  const double s2 = o_.point_sigma_m * o_.point_sigma_m;
  if (G) {
    prior.R = T0.linear() * G->back();
    const double sr = o_.imu_rotation_sigma_deg * kDegToRad;
    prior.rotation_weight = s2 / (sr * sr);
  }
  if (o_.accel_sigma_mps2 > 0 && last_delta_) {   // a previous frame: poses_ holds its end
    const double span = t1 - t0, gap = std::max(0.0, t0 - poses_.back().t);
    const double st = o_.accel_sigma_mps2 * span * (span + gap);
    prior.t = T1_pred.translation();
    prior.translation_weight = st > 0 ? s2 / (st * st) : 0;
  }
  AddLateral(T0, T1_pred, t1 - t0, prior);
  return prior;
}

// No sideways or vertical velocity from T0 over `span`, σ lateral_sigma_mps grown in a turn by the
// rear axle's uncertainty; the turn rate is the prediction's (the gyro's when there is one).
void LidarOdometry::AddLateral(const Iso3& T0, const Iso3& T1_pred, double span, PosePrior& prior) const {
  if (o_.lateral_sigma_mps <= 0 || span <= 0) return;
  prior.T0 = T0;
  prior.span_s = span;
  prior.lever_m = Vec3(-o_.rear_axle_x_m, 0, 0);
  const double omega = LogSO3(T0.linear().transpose() * T1_pred.linear()).norm() / span;
  const double sl = std::hypot(o_.lateral_sigma_mps, omega * o_.rear_axle_sigma_m);
  prior.lateral_weight = o_.point_sigma_m * o_.point_sigma_m / (sl * sl);
}

// Deskew under the current motion and register on the map, `deskew_passes` times; the frame as
// last deskewed to *frame.
Iso3 LidarOdometry::RegisterDeskewed(const Points& in, double t0, double t1, const Iso3& T0, const Iso3& T1_pred, const std::vector<Mat3>* G,
                                     double tau, FrameOdometry& r, std::vector<Vec3>* frame) const {
  Iso3 T1 = T1_pred;
  const PosePrior prior = Prior(t0, t1, T0, T1_pred, G);
  for (int pass = 0; pass < std::max(1, o_.deskew_passes); ++pass) {
    *frame = VoxelDownsample(Deskew(in.xyz, in.dt, MakeMotion(t0, t1, T0, T1, G)), o_.frame_voxel_m);
    if (map_.empty()) break;
    const std::vector<Vec3> keypoints = VoxelDownsample(*frame, o_.registration_voxel_m);
    const RegistrationSummary reg = Register(keypoints, map_, T1, tau, tau * o_.kernel_fraction, o_, &prior);
    T1 = reg.T;
    r.keypoints = static_cast<int>(keypoints.size());
    r.correspondences = reg.correspondences;
    r.iterations += reg.iterations;
  }
  return T1;
}

// What the registration turned beyond the gyro over the frame is the bias still in it:
// G ≈ exp((ω + b − b̂) T), so the residual log(Gᵀ R0ᵀ R1) ≈ −(b − b̂) T. A running mean over the
// frames (capped, so a slow drift is followed) removes it from the next prediction.
void LidarOdometry::UpdateGyroBias(const std::vector<Mat3>& G, const Iso3& T0, const Iso3& T1, double span) {
  const Vec3 residual = LogSO3(G.back().transpose() * T0.linear().transpose() * T1.linear());
  constexpr int kBiasWindow = 50;
  bias_frames_ = std::min(bias_frames_ + 1, kBiasWindow);
  gyro_bias_ -= residual / span / bias_frames_;
}

// The map: the registered frame, less what the map contradicts. Returns the points left out.
int LidarOdometry::AddToMap(std::vector<Vec3> world, double tau) {
  int contradicted = 0;
  if (!map_.empty()) {
    CorrespondenceSearch search(map_);
    size_t k = 0;
    for (const Vec3& p : world) {
      if (!search.Find(p, tau) && map_.PointsInVoxel(p) >= o_.contradiction_min_points) {
        ++contradicted;
        continue;
      }
      world[k++] = p;
    }
    world.resize(k);
  }
  map_.Add(world);
  return contradicted;
}

FrameOdometry LidarOdometry::RegisterFrame(const PointCloud& cloud, double t0, double t1, const std::vector<ImuSample>* imu,
                                           const std::vector<MovingBox>& moving, const LookAhead* next) {
  FrameOdometry r;
  const double span = t1 - t0;
  Points in = InRange(cloud);
  r.points = static_cast<int>(in.xyz.size());
  const auto gyro = Gyro(imu, t0, t1);
  const std::vector<Mat3>* G = gyro ? &*gyro : nullptr;
  r.used_imu = G != nullptr;
  const bool first = poses_.empty();
  const Iso3 T0 = StartPose(t0);
  int iterations = 0;
  const Iso3 T1_pred = PredictEnd(in, t0, t1, T0, G, next, imu, &iterations, &r.bootstrap);
  r.excluded = RemoveMoving(in, t0, t1, T0, T1_pred, G, moving);
  const double tau = threshold_.Value();
  r.threshold_m = tau;
  std::vector<Vec3> frame;
  r.iterations = iterations;
  const Iso3 T1 = RegisterDeskewed(in, t0, t1, T0, T1_pred, G, tau, r, &frame);
  if (!first && (T0.inverse() * T1).translation().norm() > o_.min_motion_m) threshold_.Update(T1_pred.inverse() * T1);
  if (G && !first) UpdateGyroBias(*G, T0, T1, span);
  r.contradicted = AddToMap(Transform(T1, frame), tau);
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
