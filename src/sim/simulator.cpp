#include "sim/simulator.hpp"

#include <cmath>
#include <tbb/parallel_for.h>

#include "common/rng.hpp"
#include "sim/motion.hpp"

namespace lidvel::sim {

namespace {

// Random-stream identifiers: each kind of draw has its own stream of the scenario seed.
enum Stream : uint64_t { kStatic = 1, kLidar = 2, kCamera = 3, kIns = 4, kPaint = 5, kImu = 6 };

// Standard gravity (m/s²): the accelerometer reads the specific force a − g, g = (0, 0, −9.80665).
constexpr double kGravity_mps2 = 9.80665;

// INS samples start this long before the first frame and end this long after the last, so that
// every point of every frame has a bracketing pair of poses.
constexpr double kInsMargin_s = 0.2;
// Static clutter keeps this clearance (m) from the swept paths of the ego and of every object.
constexpr double kClearance_m = 1.5;
// The camera renders up to this distance; beyond is sky.
constexpr double kCameraMaxRange_m = 400.0;

// Screen-space bounds of a body, so that a pixel tests only the bodies that can cover it.
struct ScreenRect {
  int u0, u1, v0, v1;
};

// The bounds of every body in front of the camera and on screen; *ids the bodies' indices.
std::vector<ScreenRect> ScreenRects(const World& world, const Snapshot& snap, const Iso3& T_C_W, const CameraIntrinsics& K,
                                    std::vector<int>* ids) {
  std::vector<ScreenRect> rects;
  for (size_t b = 0; b < world.bodies.size(); ++b) {
    const Vec3 sz = world.bodies[b].shape.size;
    Box3 box;
    box.l = sz.x(); box.w = sz.y(); box.h = sz.z();
    ScreenRect r{K.width, -1, K.height, -1};
    bool behind_all = true, straddles = false;
    for (const Vec3& c : box.Corners()) {
      const Vec3 pc = T_C_W * (snap.T_world_body[b] * c);
      if (pc.z() > 0.05) {
        behind_all = false;
        const double u = K.fx * pc.x() / pc.z() + K.cx, v = K.fy * pc.y() / pc.z() + K.cy;
        r.u0 = std::min(r.u0, static_cast<int>(std::floor(u)) - 2);
        r.u1 = std::max(r.u1, static_cast<int>(std::ceil(u)) + 2);
        r.v0 = std::min(r.v0, static_cast<int>(std::floor(v)) - 2);
        r.v1 = std::max(r.v1, static_cast<int>(std::ceil(v)) + 2);
      } else {
        straddles = true;
      }
    }
    if (behind_all) continue;
    if (straddles) r = ScreenRect{0, K.width - 1, 0, K.height - 1};
    if (r.u1 < 0 || r.v1 < 0 || r.u0 >= K.width || r.v0 >= K.height) continue;
    rects.push_back(r);
    ids->push_back(static_cast<int>(b));
  }
  return rects;
}

// Whether an edge crosses pixel (u, v): a 4-neighbour's centre sample differs by more than half a
// grey level (the sky's gradient is far below). An edge between two pixel centres crosses one of
// the two pixels: both are integrated.
bool OnEdge(const cv::Mat& centre, int u, int v) {
  constexpr double kEdge = 0.5 / 255.0;
  constexpr int kNeighbour[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
  const cv::Vec3d c0 = centre.at<cv::Vec3d>(v, u);
  for (const auto& nb : kNeighbour) {
    const int uu = u + nb[0], vv = v + nb[1];
    if (uu < 0 || vv < 0 || uu >= centre.cols || vv >= centre.rows) continue;
    if (cv::norm(centre.at<cv::Vec3d>(vv, uu) - c0, cv::NORM_INF) > kEdge) return true;
  }
  return false;
}

}  // namespace

int Scenario::frame_count() const { return static_cast<int>(std::llround(duration_s * frame_rate_hz)); }

Simulator::Simulator(Scenario scenario)
    : scenario_(std::move(scenario)), pattern_(MakeScanPattern(scenario_.lidar.model, scenario_.frame_rate_hz)) {
  BuildWorld();
}

void Simulator::BuildWorld() {
  world_.terrain = scenario_.ground;
  const Scenario& sc = scenario_;
  for (const ObjectSpec& o : sc.objects) {
    Body b;
    b.label = o.id;
    b.cls = o.cls;
    b.shape = MakeShape(o.cls, o.size, SplitMix64(sc.seed ^ (kPaint << 32) ^ static_cast<uint64_t>(o.id)));
    b.motion = o.motion;
    b.texture_seed = SplitMix64(sc.seed + 1000 + static_cast<uint64_t>(o.id));
    world_.bodies.push_back(std::move(b));
  }
  // Swept paths: sampled positions with the radius that must stay clear around them.
  std::vector<std::pair<Vec3, double>> swept;
  const int steps = std::max(2, static_cast<int>(sc.duration_s * 10.0) + 1);
  for (int i = 0; i <= steps; ++i) {
    const double t = sc.duration_s * i / steps;
    swept.emplace_back(Evaluate(sc.ego, t).xyz, 2.5 + kClearance_m);
    for (const ObjectSpec& o : sc.objects)
      swept.emplace_back(Evaluate(o.motion, t).xyz, 0.5 * Vec3(o.size.x(), o.size.y(), 0).norm() + kClearance_m);
  }
  const CounterRng rng(sc.seed, kStatic);
  uint64_t draw = 0;
  const int max_attempts = 200;
  for (int k = 0; k < sc.statics.random_boxes; ++k) {
    for (int attempt = 0; attempt < max_attempts; ++attempt, ++draw) {
      const double kind = rng.Uniform(draw, 0);
      std::string cls;
      Vec3 size;
      if (kind < 0.45) {
        cls = "building";
        size = Vec3(rng.Uniform(draw, 1, 4, 15), rng.Uniform(draw, 2, 4, 12), rng.Uniform(draw, 3, 3, 10));
      } else if (kind < 0.7) {
        cls = "pole";
        size = Vec3(0.3, 0.3, rng.Uniform(draw, 3, 4, 7));
      } else {
        cls = "car";
        size = Vec3(rng.Uniform(draw, 1, 3.9, 4.9), rng.Uniform(draw, 2, 1.7, 1.95), rng.Uniform(draw, 3, 1.4, 1.7));
      }
      Vec3 xyz(rng.Uniform(draw, 4, sc.statics.area[0], sc.statics.area[1]),
                     rng.Uniform(draw, 5, sc.statics.area[2], sc.statics.area[3]), 0);
      xyz.z() = sc.ground.HeightAt(xyz.y());   // standing on the pavement or the slope
      const double yaw = rng.Uniform(draw, 6, -3.14159, 3.14159);
      const double radius = 0.5 * Vec3(size.x(), size.y(), 0).norm();
      bool clear = true;
      for (const auto& [p, r] : swept)
        if ((p - xyz).head<2>().norm() < r + radius) { clear = false; break; }
      if (!clear) continue;
      Body b;
      b.label = 0;
      b.cls = cls;
      if (cls == "building") {
        b.shape.size = size;
        Part wall;
        wall.center = Vec3(0, 0, 0.5 * size.z());
        wall.half = 0.5 * size;
        wall.color = Vec3(rng.Uniform(draw, 7, 0.4, 0.8), rng.Uniform(draw, 8, 0.35, 0.7), rng.Uniform(draw, 9, 0.3, 0.6));
        wall.reflectivity = 0.5;
        wall.texture_cell_m = 0.6;
        b.shape.parts.push_back(wall);
      } else if (cls == "pole") {
        b.shape.size = size;
        Part pole;
        pole.center = Vec3(0, 0, 0.5 * size.z());
        pole.half = 0.5 * size;
        pole.color = Vec3(0.5, 0.5, 0.5);
        pole.reflectivity = 0.7;
        pole.texture_cell_m = 0.3;
        b.shape.parts.push_back(pole);
      } else {
        b.shape = MakeShape("car", size, rng.Bits(draw, 10));
      }
      b.pose = MakePose(xyz, Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix());
      b.texture_seed = rng.Bits(draw, 11);
      world_.bodies.push_back(std::move(b));
      ++draw;
      break;
    }
  }
}

ObjectState Simulator::ObjectAt(int body_index, double t) const {
  const Body& b = world_.bodies[body_index];
  const PlanarState s = Evaluate(*b.motion, t);
  ObjectState o;
  o.t = t;
  o.id = b.label;
  o.cls = b.cls;
  o.box.bottom_center = s.xyz;
  o.box.yaw = s.yaw;
  o.box.l = b.shape.size.x();
  o.box.w = b.shape.size.y();
  o.box.h = b.shape.size.z();
  o.velocity = s.velocity;
  o.yaw_rate = s.yaw_rate;
  return o;
}

std::vector<ObjectState> Simulator::GroundTruthObjects(double rate_hz) const {
  std::vector<ObjectState> out;
  const int n = static_cast<int>(std::llround(scenario_.duration_s * rate_hz));
  for (int i = 0; i <= n; ++i) {
    const double t = i / rate_hz;
    for (size_t b = 0; b < world_.bodies.size(); ++b)
      if (world_.bodies[b].motion) out.push_back(ObjectAt(static_cast<int>(b), t));
  }
  return out;
}

std::vector<StampedPose> Simulator::TrueEgoPoses() const {
  std::vector<StampedPose> out;
  const double rate = scenario_.ins.rate_hz;
  const int n = static_cast<int>(std::ceil((scenario_.duration_s + 2 * kInsMargin_s) * rate));
  for (int i = 0; i <= n; ++i) {
    const double t = -kInsMargin_s + i / rate;
    out.push_back({t, TrueEgoPose(t)});
  }
  return out;
}

std::vector<StampedPose> Simulator::InsPoses() const {
  std::vector<StampedPose> out = TrueEgoPoses();
  const CounterRng rng(scenario_.seed, kIns);
  const double sp = scenario_.ins.position_noise_m, sr = scenario_.ins.rotation_noise_deg * kDegToRad;
  for (size_t i = 0; i < out.size(); ++i) {
    const Vec3 dp(rng.Normal(i, 0), rng.Normal(i, 1), rng.Normal(i, 2));
    const Vec3 dr(rng.Normal(i, 3), rng.Normal(i, 4), rng.Normal(i, 5));
    out[i].T.translation() += sp * dp;
    out[i].T.linear() = out[i].T.linear() * ExpSO3(sr * dr);
  }
  return out;
}

Vec3 Simulator::ImuGyroBias() const {
  const CounterRng rng(scenario_.seed, kImu);
  // Index 0 of the stream holds the biases; the samples' noise starts at index 1.
  return scenario_.ins.gyro_bias_dps * kDegToRad * Vec3(rng.Normal(0, 0), rng.Normal(0, 1), rng.Normal(0, 2));
}

std::vector<odometry::ImuSample> Simulator::ImuSamples() const {
  const CounterRng rng(scenario_.seed, kImu);
  const InsSpec& ins = scenario_.ins;
  const Vec3 gyro_bias = ImuGyroBias();
  const Vec3 accel_bias = ins.accel_bias_mps2 * Vec3(rng.Normal(0, 3), rng.Normal(0, 4), rng.Normal(0, 5));
  const Motion& m = scenario_.ego;
  std::vector<odometry::ImuSample> out;
  for (const StampedPose& p : TrueEgoPoses()) {
    const PlanarState s = Evaluate(m, p.t);
    const Mat3 R_W_B = p.T.linear();
    // Planar motion: ω = (0, 0, yaw rate) in the world and, the body's z being the world's, in
    // the body; acceleration d/dt[v (cos θ, sin θ)] = a (cos θ, sin θ) + v ω (−sin θ, cos θ).
    const double v = s.velocity.norm();
    const double a = (m.accel_mps2 > 0 || v > 0) ? m.accel_mps2 : 0.0;   // a braked stop holds still
    const Vec3 heading(std::cos(s.yaw), std::sin(s.yaw), 0), left(-std::sin(s.yaw), std::cos(s.yaw), 0);
    const Vec3 accel_world = a * heading + v * s.yaw_rate * left;
    const uint64_t i = out.size() + 1;
    odometry::ImuSample x;
    x.t = p.t;
    x.gyro = R_W_B.transpose() * Vec3(0, 0, s.yaw_rate) + gyro_bias +
             ins.gyro_noise_dps * kDegToRad * Vec3(rng.Normal(i, 0), rng.Normal(i, 1), rng.Normal(i, 2));
    x.accel = R_W_B.transpose() * (accel_world + Vec3(0, 0, kGravity_mps2)) + accel_bias +
              ins.accel_noise_mps2 * Vec3(rng.Normal(i, 3), rng.Normal(i, 4), rng.Normal(i, 5));
    out.push_back(x);
  }
  return out;
}

std::map<int, std::vector<Vec3>> Simulator::ObjectPointsAtT0(const SimFrame& f) const {
  std::map<int, const Body*> by_label;
  for (const Body& b : world_.bodies)
    if (b.motion) by_label[b.label] = &b;
  std::map<int, std::vector<Vec3>> out;
  for (size_t i = 0; i < f.cloud.size(); ++i) {
    const auto it = by_label.find(f.labels[i]);
    if (it == by_label.end()) continue;
    const double t = f.t0 + f.cloud.t[i];
    const Vec3 p = TrueEgoPose(t) * T_B_L() * f.cloud.xyz[i];
    out[f.labels[i]].push_back(it->second->PoseAt(f.t0) * (it->second->PoseAt(t).inverse() * p));
  }
  return out;
}

SimFrame Simulator::RenderFrame(int k) const {
  const Scenario& sc = scenario_;
  SimFrame f;
  f.index = k;
  f.t0 = frame_t0(k);
  f.t1 = frame_t0(k + 1);
  std::vector<Shot> shots;
  pattern_->Shots(f.t0, f.t1, shots);

  std::vector<int> moving;
  for (size_t b = 0; b < world_.bodies.size(); ++b)
    if (world_.bodies[b].motion) moving.push_back(static_cast<int>(b));
  const Snapshot base = world_.At(f.t0);
  const Iso3 T_B_L = sc.lidar.mount.T();
  const CounterRng rng(sc.seed, kLidar);
  const double sigma_a = sc.lidar.angle_noise_deg * kDegToRad;

  struct Return {
    bool valid = false;
    Vec3 p_lidar;
    float intensity = 0;
    int32_t label = 0;
  };
  std::vector<Return> returns(shots.size());
  tbb::parallel_for(tbb::blocked_range<size_t>(0, shots.size(), 512), [&](const tbb::blocked_range<size_t>& r) {
    Snapshot snap = base;
    for (size_t i = r.begin(); i != r.end(); ++i) {
      const Shot& s = shots[i];
      if (sc.lidar.dropout > 0 && rng.Uniform(s.index, 0) < sc.lidar.dropout) continue;
      for (int b : moving) {
        snap.T_world_body[b] = world_.bodies[b].PoseAt(s.t);
        snap.T_body_world[b] = snap.T_world_body[b].inverse();
      }
      const Iso3 T_W_L = TrueEgoPose(s.t) * T_B_L;
      // The beam goes where the mirror really points; the sensor reports the nominal angles.
      const Vec3 dir_true = DirectionFromAngles(s.azimuth + sigma_a * rng.Normal(s.index, 2),
                                                s.elevation + sigma_a * rng.Normal(s.index, 3));
      const Vec3 dir_world = T_W_L.linear() * dir_true;
      const auto hit = world_.Cast(snap, T_W_L.translation(), dir_world, sc.lidar.max_range_m);
      if (!hit) continue;
      const double range = hit->range + sc.lidar.range_noise_m * rng.Normal(s.index, 1);
      if (range <= 0) continue;
      Return& ret = returns[i];
      ret.valid = true;
      ret.p_lidar = range * DirectionFromAngles(s.azimuth, s.elevation);
      const double incidence = std::abs(hit->normal_world.dot(dir_world));
      ret.intensity = static_cast<float>(std::round(255.0 * hit->reflectivity * (0.2 + 0.8 * incidence)));
      ret.label = hit->label;
    }
  });
  f.cloud.reserve(shots.size());
  for (size_t i = 0; i < shots.size(); ++i) {
    if (!returns[i].valid) continue;
    // Stored as float32 seconds since t0: round here so that the in-memory frame equals the file.
    const double dt = static_cast<double>(static_cast<float>(shots[i].t - f.t0));
    f.cloud.push_back(returns[i].p_lidar.cast<float>().cast<double>(), returns[i].intensity, dt, shots[i].line);
    f.labels.push_back(returns[i].label);
  }
  if (sc.camera) f.image = RenderImage(k, f.t0, nullptr);
  return f;
}

cv::Mat Simulator::RenderLabelImage(int k) const {
  cv::Mat labels;
  if (scenario_.camera) RenderImage(k, frame_t0(k), &labels);
  return labels;
}

cv::Mat Simulator::RenderImage(int k, double t0, cv::Mat* labels) const {
  const CameraSpec& cam = *scenario_.camera;
  const CameraIntrinsics& K = cam.intrinsics;
  const Snapshot snap = world_.At(t0);
  const Iso3 T_W_C = TrueEgoPose(t0) * cam.mount.T();
  const Iso3 T_C_W = T_W_C.inverse();
  std::vector<int> ids;
  const std::vector<ScreenRect> rects = ScreenRects(world_, snap, T_C_W, K, &ids);
  const Vec3 light = Vec3(0.3, 0.2, 0.9).normalized();
  const CounterRng rng(scenario_.seed, kCamera);
  // The bodies whose screen bounds hold row v (`row`, indices into rects), and of those pixel (u, v).
  auto row_bodies = [&](int v, std::vector<int>& row) {
    row.clear();
    for (size_t i = 0; i < rects.size(); ++i)
      if (v >= rects[i].v0 && v <= rects[i].v1) row.push_back(static_cast<int>(i));
  };
  auto candidates = [&](int u, const std::vector<int>& row, std::vector<int>& cand) {
    cand.clear();
    for (int i : row)
      if (u >= rects[i].u0 && u <= rects[i].u1) cand.push_back(ids[i]);
  };
  // The radiance seen along the ray through image point (x, y), and what it hit.
  auto sample = [&](double x, double y, const std::vector<int>& cand, int* label) {
    const Vec3 dir_c((x - K.cx) / K.fx, (y - K.cy) / K.fy, 1.0);
    const Vec3 dir_w = (T_W_C.linear() * dir_c).normalized();
    const auto hit = world_.Cast(snap, T_W_C.translation(), dir_w, kCameraMaxRange_m, &cand, true);
    if (label) *label = hit ? hit->label : 0;
    if (hit) return Vec3(hit->albedo * (0.45 + 0.55 * std::max(0.0, hit->normal_world.dot(light))));
    return Vec3(world_.sky_color * (1.0 - 0.25 * std::max(0.0, dir_w.z())));
  };
  // A sensor pixel integrates the light over its area: point-sampled, every edge of a texture
  // cell or a silhouette would jump from pixel to pixel as it moves, a sub-pixel motion no real
  // camera shows and a shared flow error of a few tenths of a pixel for KLT. The pixel centres
  // first; where a neighbour differs (an edge crosses the pixel) the pixel is the mean of an
  // n × n grid of samples, its centre among them (n odd).
  const int n = std::max(1, cam.samples_per_axis | 1);
  cv::Mat centre(K.height, K.width, CV_64FC3);
  cv::Mat centre_label(K.height, K.width, CV_32S);
  tbb::parallel_for(tbb::blocked_range<int>(0, K.height, 8), [&](const tbb::blocked_range<int>& rows) {
    std::vector<int> row, cand;
    for (int v = rows.begin(); v != rows.end(); ++v) {
      row_bodies(v, row);
      for (int u = 0; u < K.width; ++u) {
        candidates(u, row, cand);
        int label = 0;
        const Vec3 c = sample(u + 0.5, v + 0.5, cand, &label);
        centre.at<cv::Vec3d>(v, u) = cv::Vec3d(c.x(), c.y(), c.z());
        centre_label.at<int32_t>(v, u) = label;
      }
    }
  });
  cv::Mat img(K.height, K.width, CV_8UC3);
  if (labels) *labels = centre_label.clone();
  tbb::parallel_for(tbb::blocked_range<int>(0, K.height, 8), [&](const tbb::blocked_range<int>& rows) {
    std::vector<int> row, cand;
    for (int v = rows.begin(); v != rows.end(); ++v) {
      row_bodies(v, row);
      auto* px = img.ptr<cv::Vec3b>(v);
      for (int u = 0; u < K.width; ++u) {
        const cv::Vec3d c0 = centre.at<cv::Vec3d>(v, u);
        const bool edge = n > 1 && OnEdge(centre, u, v);
        Vec3 rgb(c0[0], c0[1], c0[2]);
        if (edge) {
          candidates(u, row, cand);
          rgb = Vec3::Zero();
          for (int sy = 0; sy < n; ++sy)
            for (int sx = 0; sx < n; ++sx) {
              if (2 * sx + 1 == n && 2 * sy + 1 == n) rgb += Vec3(c0[0], c0[1], c0[2]);
              else rgb += sample(u + (sx + 0.5) / n, v + (sy + 0.5) / n, cand, nullptr);
            }
          rgb /= n * n;
        }
        const uint64_t pix = (static_cast<uint64_t>(k) << 32) | static_cast<uint64_t>(v * K.width + u);
        for (int c = 0; c < 3; ++c) {
          const double val = 255.0 * rgb[2 - c] + cam.noise_std * rng.Normal(pix, static_cast<uint64_t>(c));
          px[u][c] = static_cast<uint8_t>(std::clamp(std::lround(val), 0l, 255l));
        }
      }
    }
  });
  return img;
}

}  // namespace lidvel::sim
