// Physics of the simulator, with tolerances from its noise model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "io/dataset.hpp"
#include "io/scenario_yaml.hpp"
#include "io/generate.hpp"
#include "sim/motion.hpp"
#include "sim/overlaps.hpp"
#include "sim/simulator.hpp"
#include "test_util.hpp"

using namespace lidvel;
using namespace lidvel::sim;

namespace {

Scenario Base(const std::string& name) {
  Scenario s;
  s.name = name;
  s.seed = 5;
  s.duration_s = 0.3;
  s.camera = CameraSpec{};
  s.ego.speed_mps = 6;
  s.ego.yaw_rate_dps = 4;
  s.statics.random_boxes = 12;
  ObjectSpec car;
  car.id = 1;
  car.motion.start_xyz = Vec3(20, -2, 0);
  car.motion.start_yaw_deg = 80;
  car.motion.speed_mps = 10;
  car.motion.yaw_rate_dps = 6;
  s.objects.push_back(car);
  return s;
}

// Which body a label belongs to (moving bodies carry their id).
int BodyOf(const World& w, int label) {
  for (size_t b = 0; b < w.bodies.size(); ++b)
    if (w.bodies[b].label == label && w.bodies[b].motion) return static_cast<int>(b);
  return -1;
}

}  // namespace

TEST(Motion, ClosedFormMatchesNumericalIntegration) {
  Motion m;
  m.start_xyz = Vec3(1, 2, 0);
  m.start_yaw_deg = 30;
  m.speed_mps = 8;
  m.accel_mps2 = 1.5;
  m.yaw_rate_dps = 25;
  Vec3 p = m.start_xyz;
  const int steps = 200000;
  const double T = 4.0, h = T / steps;
  for (int i = 0; i < steps; ++i) {
    const PlanarState s = Evaluate(m, (i + 0.5) * h);  // midpoint rule on the velocity
    p += h * s.velocity;
  }
  EXPECT_LT((Evaluate(m, T).xyz - p).norm(), 1e-6);
  // Braking stops the object and holds it.
  m.accel_mps2 = -4;
  EXPECT_EQ(Evaluate(m, 3.0).velocity.norm(), 0.0);
  EXPECT_LT((Evaluate(m, 3.0).xyz - Evaluate(m, 2.0).xyz).norm(), 1e-12);
}

TEST(Simulator, EveryPointLiesOnTheSurfaceItHitAtItsOwnTime) {
  const Scenario sc = Base("surface");
  const Simulator sim(sc);
  const double sr = sc.lidar.range_noise_m, sa = sc.lidar.angle_noise_deg * kDegToRad;
  size_t checked = 0, outside_3sigma = 0, object_points = 0;
  for (int k = 0; k < sim.frame_count(); ++k) {
    const SimFrame f = sim.RenderFrame(k);
    ASSERT_EQ(f.labels.size(), f.cloud.size());
    for (size_t i = 0; i < f.cloud.size(); i += 3) {
      const double t = f.t0 + f.cloud.t[i];
      const Vec3 p_world = sim.TrueEgoPose(t) * sim.T_B_L() * f.cloud.xyz[i];
      const Snapshot snap = sim.world().At(t);
      // Nearest surface among the ground and every body (static points may be ground or a box).
      double d;
      if (f.labels[i] > 0) {
        d = sim.world().SurfaceDistance(snap, BodyOf(sim.world(), f.labels[i]), p_world);
        ++object_points;
      } else {
        d = sim.world().SurfaceDistance(snap, -1, p_world);
        for (size_t b = 0; b < sim.world().bodies.size(); ++b)
          if (!sim.world().bodies[b].motion) d = std::min(d, sim.world().SurfaceDistance(snap, int(b), p_world));
      }
      const double r = f.cloud.xyz[i].norm();
      const double sigma = std::hypot(sr, r * sa);
      ++checked;
      if (d > 3 * sigma) ++outside_3sigma;
      ASSERT_LT(d, 6 * sigma) << "frame " << k << " point " << i << " label " << f.labels[i] << " range " << r;
    }
  }
  EXPECT_GT(object_points, 100u);
  // A 3σ bound holds for 99.7 % of Gaussian draws; allow 1 %.
  EXPECT_LT(static_cast<double>(outside_3sigma) / checked, 0.01) << outside_3sigma << " of " << checked;
}

TEST(Simulator, HorizonSeesACarAheadInManyPassesAcrossTheFrame) {
  Scenario sc = Base("passes");
  sc.ego = Motion{};
  sc.objects[0].motion = Motion{};
  sc.objects[0].motion.start_xyz = Vec3(20, 0, 0);
  sc.objects[0].motion.speed_mps = 5;
  sc.camera.reset();
  const Simulator sim(sc);
  const SimFrame f = sim.RenderFrame(1);
  std::vector<double> times;
  for (size_t i = 0; i < f.cloud.size(); ++i)
    if (f.labels[i] == 1) times.push_back(f.cloud.t[i]);
  ASSERT_GT(times.size(), 200u);
  std::sort(times.begin(), times.end());
  EXPECT_GE(times.back() - times.front(), 0.070);
  // A pass is a run of returns without a gap longer than 2 ms (a sweep crosses the car in < 1 ms).
  int passes = 1;
  for (size_t i = 1; i < times.size(); ++i)
    if (times[i] - times[i - 1] > 0.002) ++passes;
  EXPECT_GE(passes, 3);
}

TEST(Simulator, ObjectPointsProjectOntoTheObjectsPixels) {
  Scenario sc = Base("project");
  sc.statics.random_boxes = 0;
  const Simulator sim(sc);
  const int k = 1;
  const SimFrame f = sim.RenderFrame(k);
  const cv::Mat labels = sim.RenderLabelImage(k);
  const CameraIntrinsics& K = sc.camera->intrinsics;
  const Iso3 T_C_W = (sim.TrueEgoPose(f.t0) * sim.T_B_C()).inverse();
  int inside = 0, total = 0;
  // Each point carried with the object from its own time t_i back to the image time t0. The map is
  // held here: a range-for over a temporary's element would read freed memory (ASan found it).
  const auto object_points = sim.ObjectPointsAtT0(f);
  for (const Vec3& p_t0 : object_points.at(1)) {
    const Vec3 pc = T_C_W * p_t0;
    const int u = static_cast<int>(std::floor(K.fx * pc.x() / pc.z() + K.cx));
    const int v = static_cast<int>(std::floor(K.fy * pc.y() / pc.z() + K.cy));
    if (u < 0 || v < 0 || u >= K.width || v >= K.height) continue;
    ++total;
    // A pixel of the object itself or its 1-pixel rim (range and angle noise at 20 m ≈ 1 px).
    bool hit = false;
    for (int dv = -1; dv <= 1; ++dv)
      for (int du = -1; du <= 1; ++du) {
        const int uu = std::clamp(u + du, 0, K.width - 1), vv = std::clamp(v + dv, 0, K.height - 1);
        hit |= labels.at<int32_t>(vv, uu) == 1;
      }
    inside += hit;
  }
  ASSERT_GT(total, 100);
  EXPECT_GT(static_cast<double>(inside) / total, 0.99) << inside << " of " << total;
}

TEST(Simulator, APixelIntegratesTheLightOverItsArea) {
  // The reference: the same scene rendered at three times the resolution (a ray through the
  // centre of every third of a pixel) and averaged 3 × 3. Integrating only where an edge crosses
  // a pixel must give the same image, up to the rounding to grey levels and the odd edge thinner
  // than a pixel between two centres; one ray per pixel (point sampling) is off at every edge.
  Scenario sc = Base("pixel_area");
  sc.camera->noise_std = 0;
  auto render = [&](int samples, int scale) {
    Scenario s = sc;
    s.camera->samples_per_axis = samples;
    CameraIntrinsics& K = s.camera->intrinsics;
    K.width *= scale, K.height *= scale, K.fx *= scale, K.fy *= scale, K.cx *= scale, K.cy *= scale;
    cv::Mat img = Simulator(s).RenderFrame(1).image, out;
    if (scale == 1) return img;
    cv::resize(img, out, cv::Size(img.cols / scale, img.rows / scale), 0, 0, cv::INTER_AREA);
    return out;
  };
  const cv::Mat reference = render(1, 3);
  auto off = [&](const cv::Mat& img) {
    cv::Mat diff;
    cv::absdiff(img, reference, diff);
    return static_cast<double>(cv::countNonZero(diff.reshape(1) > 1)) / static_cast<double>(diff.total() * 3);
  };
  const double point = off(render(1, 1)), area = off(render(3, 1));
  std::printf("pixels off the 3x3 reference by > 1 grey level: %.2f %% point-sampled, %.3f %% integrated\n", 100 * point, 100 * area);
  EXPECT_GT(point, 0.02);
  EXPECT_LT(area, 0.05 * point);
}

TEST(Simulator, StaticClutterStaysClearOfEveryPath) {
  Scenario sc = Base("clutter");
  sc.statics.random_boxes = 40;
  sc.duration_s = 5;
  const Simulator sim(sc);
  for (const Body& b : sim.world().bodies) {
    if (b.motion) continue;
    for (double t = 0; t <= sc.duration_s; t += 0.1) {
      const double r_static = 0.5 * Vec3(b.shape.size.x(), b.shape.size.y(), 0).norm();
      EXPECT_GT((b.pose.translation() - Evaluate(sc.ego, t).xyz).head<2>().norm(), r_static + 2.5);
      EXPECT_GT((b.pose.translation() - Evaluate(sc.objects[0].motion, t).xyz).head<2>().norm(), r_static + 2.4);
    }
  }
}

TEST(Overlaps, ACarDrivingThroughAParkedOneIsFoundFromContactToRelease) {
  Scenario sc;
  sc.duration_s = 4;
  ObjectSpec a, b, c;
  a.id = 1, a.size = Vec3(4, 1.8, 1.5), a.motion.speed_mps = 10;             // front at 2 + 10 t
  b.id = 2, b.size = Vec3(4, 1.8, 1.5), b.motion.start_xyz = Vec3(20, 0, 0);  // parked, x in [18, 22]
  c.id = 3, c.size = Vec3(4, 1.8, 1.5), c.motion.start_xyz = Vec3(20, 2.1, 0);  // parked 0.3 m beside b
  sc.objects = {a, b, c};
  const std::vector<Overlap> found = Overlaps(sc, 0.01);
  // a meets b when its front reaches 18 m (t = 1.6 s) and leaves when its rear passes 22 m
  // (t = 2.4 s); the samples are 10 ms apart. c, 0.3 m to the side of a's path, is never touched.
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].id_a, 1);
  EXPECT_EQ(found[0].id_b, 2);
  EXPECT_GE(found[0].t_first, 1.6 - 1e-9);
  EXPECT_LE(found[0].t_first, 1.61 + 1e-9);
  EXPECT_GE(found[0].t_last, 2.39 - 1e-9);
  EXPECT_LE(found[0].t_last, 2.4 + 1e-9);
  // Lifted above b (a bridge), a passes over it.
  sc.objects[0].motion.start_xyz.z() = 1.6;
  EXPECT_TRUE(Overlaps(sc, 0.01).empty());
}

TEST(Overlaps, NoScenarioTheRepositoryShipsHasObjectsPassingThroughEachOther) {
  size_t n = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(test::SourceDir() + "/scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    const Scenario sc = io::LoadScenario(e.path().string());
    for (const Overlap& o : Overlaps(sc)) ADD_FAILURE() << e.path() << ": " << Describe(o);
    ++n;
  }
  EXPECT_GE(n, 10u);
}

TEST(Simulator, InsNoiseHasTheConfiguredSpread) {
  const Scenario sc = Base("ins");
  const Simulator sim(sc);
  const auto noisy = sim.InsPoses();
  const auto truth = sim.TrueEgoPoses();
  ASSERT_EQ(noisy.size(), truth.size());
  double sq = 0;
  for (size_t i = 0; i < noisy.size(); ++i) sq += (noisy[i].T.translation() - truth[i].T.translation()).squaredNorm();
  const double per_axis = std::sqrt(sq / (3.0 * noisy.size()));
  // n ≈ 300 samples × 3 axes: the sample σ is within ±15 % of the true 1 cm with overwhelming odds.
  EXPECT_NEAR(per_axis, sc.ins.position_noise_m, 0.15 * sc.ins.position_noise_m);
  EXPECT_LE(truth.front().t, -0.1);
  EXPECT_GE(truth.back().t, sc.duration_s + 0.1);
}

TEST(Simulate, SameScenarioGivesByteIdenticalDatasets) {
  test::TempDir tmp("determinism");
  Scenario sc = Base("determinism");
  sc.duration_s = 0.2;
  sc.camera->intrinsics = CameraIntrinsics{320, 120, 200, 200, 160, 60};
  io::GenerateDataset(sc, tmp / "a", {false, false});
  io::GenerateDataset(sc, tmp / "b", {false, false});
  size_t files = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(tmp / "a")) {
    if (!e.is_regular_file()) continue;
    const auto rel = std::filesystem::relative(e.path(), tmp / "a");
    EXPECT_EQ(test::ReadText(e.path()), test::ReadText(tmp / "b" / rel)) << rel;
    ++files;
  }
  EXPECT_GE(files, 10u);
  // And the dataset reads back with labels aligned to points.
  const io::Dataset d = io::Dataset::Open(tmp / "a");
  EXPECT_EQ(d.LoadLabels(1).size(), d.LoadCloud(1).size());
  EXPECT_FALSE(d.gt_objects().empty());
}

TEST(Simulate, EveryLibraryScenarioParsesAndSimulatesAFrame) {
  size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(test::SourceDir() + "/scenarios")) {
    if (e.path().extension() != ".yaml") continue;
    Scenario sc = io::LoadScenario(e.path().string());
    const Simulator sim(sc);
    const SimFrame f = sim.RenderFrame(0);
    EXPECT_GT(f.cloud.size(), 5000u) << e.path();
    int moving = 0;
    for (int32_t l : f.labels) moving += l > 0;
    EXPECT_GT(moving, 50) << e.path();
    ++n;
  }
  EXPECT_GE(n, 5u);
}

TEST(Simulator, VelodyneAndAviaPatternsCoverTheirFields) {
  for (const std::string model : {"velodyne_hdl64", "livox_avia"}) {
    Scenario sc = Base(model);
    sc.lidar.model = model;
    sc.camera.reset();
    const Simulator sim(sc);
    const SimFrame f = sim.RenderFrame(0);
    double min_az = 10, max_az = -10;
    for (const Vec3& p : f.cloud.xyz) {
      min_az = std::min(min_az, std::atan2(p.y(), p.x()));
      max_az = std::max(max_az, std::atan2(p.y(), p.x()));
    }
    if (model == "velodyne_hdl64") {
      EXPECT_GT(f.cloud.size(), 60000u);
      EXPECT_GT(max_az - min_az, 6.0);  // all around
    } else {
      EXPECT_NEAR(max_az - min_az, 70.4 * kDegToRad, 5 * kDegToRad);
    }
  }
}
