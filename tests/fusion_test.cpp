#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "fusion/camera_ego.hpp"
#include "fusion/camera_stage.hpp"
#include "fusion/camera_velocity.hpp"
#include "geometry/pose_stream.hpp"
#include "fusion/fusion.hpp"
#include "sim/motion.hpp"
#include "sim/simulator.hpp"

using namespace lidvel;
using namespace lidvel::fusion;

TEST(Fusion, EqualsThePapersGainWhenCrossCovariancesVanish) {
  const Vec3 r = Vec3(3, 4, 0).normalized();
  const auto B = TangentBasis(r);
  EXPECT_NEAR((B * B.transpose() - Eigen::Matrix2d::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR((B * r).norm(), 0, 1e-12);
  // Lidar: tight radially, loose tangentially, no radial–tangential cross terms.
  Eigen::Matrix3d M;
  M.row(0) = r.transpose();
  M.block<2, 3>(1, 0) = B;
  Eigen::Matrix3d S_rt = Eigen::Matrix3d::Zero();
  S_rt(0, 0) = 0.01;
  S_rt.block<2, 2>(1, 1) << 1.0, 0.2, 0.2, 2.0;
  const Gaussian3 lidar{Vec3(5, -2, 0.1), M.transpose() * S_rt * M};
  Eigen::Matrix3d C = Eigen::Matrix3d::Identity() * 0.05;
  C(2, 2) = 0.08;
  const Gaussian3 camera{Vec3(6, -1, 0), C};
  const Gaussian3 a = FuseInformation(lidar, camera, r), b = FusePaper(lidar, camera, r);
  EXPECT_LT((a.mean - b.mean).norm(), 1e-9);
  EXPECT_LT((a.covariance - b.covariance).norm(), 1e-9);
  // Radial: the lidar's, untouched by the camera.
  EXPECT_NEAR(r.dot(a.mean), r.dot(lidar.mean), 1e-9);
  // The fused covariance is never larger than either input in the directions each constrains.
  for (const Vec3& dir : {r, Vec3(B.row(0).transpose()), Vec3(B.row(1).transpose())}) {
    EXPECT_LE(dir.dot(a.covariance * dir), dir.dot(lidar.covariance * dir) + 1e-12);
  }
  for (int k = 0; k < 2; ++k) {
    const Vec3 t = B.row(k).transpose();
    EXPECT_LE(t.dot(a.covariance * t), t.dot(camera.covariance * t) + 1e-12);
  }
}

TEST(Fusion, HandSolvedScalarCase) {
  // r = x; tangential y has lidar variance 4, camera variance 1: K = 4/5, v = 0 + 0.8 (10 − 0) = 8.
  const Gaussian3 lidar{Vec3(3, 0, 0), Eigen::Vector3d(0.01, 4, 4).asDiagonal()};
  const Gaussian3 camera{Vec3(100, 10, 0), Eigen::Vector3d(1, 1, 1).asDiagonal()};
  const Gaussian3 f = FuseInformation(lidar, camera, Vec3::UnitX());
  EXPECT_NEAR(f.mean.x(), 3, 1e-12);
  EXPECT_NEAR(f.mean.y(), 8, 1e-12);
  EXPECT_NEAR(f.covariance(1, 1), (1 - 0.8) * 4, 1e-12);  // (I − K) Σ_l⊥, the sign the published code gets wrong
}

TEST(Fusion, TheCameraAloneMeasuresOnlyAcrossTheLineOfSight) {
  // Line of sight along x: the camera's y–z block is kept as measured, x gets σ 100 m/s, and the
  // cross terms between x and the plane vanish.
  Gaussian3 camera;
  camera.mean = Vec3(5, 1, 0.2);
  camera.covariance << 9, 0.3, 0.1, 0.3, 0.04, 0.01, 0.1, 0.01, 0.02;
  const Gaussian3 f = AcrossTheLineOfSight(camera, Vec3(30, 0, 0));
  EXPECT_EQ(f.mean, camera.mean);
  EXPECT_NEAR(f.covariance(0, 0), 1e4, 1e-9);
  EXPECT_NEAR(f.covariance(1, 1), 0.04, 1e-12);
  EXPECT_NEAR(f.covariance(2, 2), 0.02, 1e-12);
  EXPECT_NEAR(f.covariance(1, 2), 0.01, 1e-12);
  EXPECT_NEAR(f.covariance(0, 1), 0.0, 1e-12);
  EXPECT_NEAR(f.covariance(0, 2), 0.0, 1e-12);
  // An oblique line of sight: fused with a lidar that knows nothing (σ 10⁴ m/s), the information
  // form gives the same across the line of sight.
  const Vec3 r(20, -12, 1.5);
  const Gaussian3 g = AcrossTheLineOfSight(camera, r);
  const Gaussian3 h = FuseInformation({Vec3(-3, 2, 0), Mat3::Identity() * 1e8}, camera, r);
  const auto B = TangentBasis(r);
  EXPECT_LT((B * (g.mean - h.mean)).norm(), 1e-6);
  EXPECT_LT((B * (g.covariance - h.covariance) * B.transpose()).norm(), 1e-6);
  EXPECT_NEAR(r.normalized().dot(g.covariance * r.normalized()), 1e4, 1e-6);
}

TEST(Fusion, WithoutALeverArmTheYawRateFusionIsTheVelocityFusion) {
  Gaussian3 l{Vec3(5, 1, 0.1), Mat3::Identity() * 0.3}, c{Vec3(5.4, 0.6, -0.2), Mat3::Identity() * 0.05};
  l.covariance(0, 1) = l.covariance(1, 0) = 0.1;
  const Vec3 radial(10, 3, 1);
  Gaussian4 l4;
  l4.mean << l.mean, 0.2;
  l4.covariance.setZero();
  l4.covariance.topLeftCorner<3, 3>() = l.covariance;
  l4.covariance(3, 3) = 0.04;
  const Gaussian4 f4 = FuseWithYawRate(l4, c, radial, Vec3::Zero());
  const Gaussian3 f3 = FuseInformation(l, c, radial);
  EXPECT_LT((f4.mean.head<3>() - f3.mean).norm(), 1e-12);
  EXPECT_LT((f4.covariance.topLeftCorner<3, 3>() - f3.covariance).norm(), 1e-12);
  EXPECT_NEAR(f4.mean(3), 0.2, 1e-12);
  EXPECT_NEAR(f4.covariance(3, 3), 0.04, 1e-12);
}

TEST(Fusion, TheCamerasSurfaceVelocityMeasuresTheYawRateAgainstTheLidarsCentre) {
  // Hand-solved: the lidar knows the centre's velocity (5, 0, 0) almost exactly and ω only from a
  // prior σ 1 rad/s; the camera looks along x at a surface 1 m nearer than the centre, r = (−1, 0, 0),
  // which moves at v + ω ẑ×r = (5, −ω, 0): seen at vy = −0.5 with σ² 0.01, the scalar posterior
  // is ω = (0.5/0.01)/(1 + 1/0.01) = 50/101, variance 1/101.
  Gaussian4 l4;
  l4.mean << 5, 0, 0, 0;
  l4.covariance = Eigen::Matrix4d::Identity() * 1e-10;
  l4.covariance(3, 3) = 1;
  const Gaussian3 c{Vec3(5, -0.5, 0), Mat3::Identity() * 0.01};
  const Gaussian4 f = FuseWithYawRate(l4, c, Vec3(1, 0, 0), Vec3(-1, 0, 0));
  EXPECT_NEAR(f.mean(3), 50.0 / 101, 1e-6);
  EXPECT_NEAR(f.covariance(3, 3), 1.0 / 101, 1e-6);
  EXPECT_NEAR(f.mean(1), 0, 1e-6);
}

TEST(CameraVelocity, RemovesATurningEgosRotation) {
  // A car crossing 20 m ahead while the ego turns at 20°/s: the image flow is dominated by the
  // rotation, which back-projection with each image's camera pose must remove exactly.
  sim::Scenario sc;
  sc.name = "turning_camera";
  sc.seed = 9;
  sc.duration_s = 0.5;
  sc.camera = sim::CameraSpec{};
  sc.ego.speed_mps = 5;
  sc.ego.yaw_rate_dps = 20;
  sc.ins.position_noise_m = 0;
  sc.ins.rotation_noise_deg = 0;
  sim::ObjectSpec car;
  car.id = 1;
  car.motion.start_xyz = Vec3(20, -4, 0);
  car.motion.start_yaw_deg = 90;
  car.motion.speed_mps = 8;
  sc.objects.push_back(car);
  const sim::Simulator sim(sc);
  std::vector<cv::Mat> gray(3);
  std::vector<std::vector<Vec3>> pts(3);
  std::vector<Iso3> T_W_C(3);
  for (int k = 1; k <= 2; ++k) {
    const sim::SimFrame f = sim.RenderFrame(k);
    cv::cvtColor(f.image, gray[k], cv::COLOR_BGR2GRAY);
    T_W_C[k] = sim.TrueEgoPose(f.t0) * sim.T_B_C();
    pts[k] = sim.ObjectPointsAtT0(f)[1];
  }
  const Vec3 v_true = sim::Evaluate(car.motion, 0.2).velocity;
  CameraVelocityOptions o;
  const CameraVelocity cv = EstimateCameraVelocity({&gray[1], T_W_C[1], pts[1], {}}, {&gray[2], T_W_C[2], pts[2], {}},
                                                   sc.camera->intrinsics, 0.1, v_true, o);
  ASSERT_TRUE(cv.valid) << cv.reason;
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : pts[2]) c += p;
  c /= static_cast<double>(pts[2].size());
  const auto B = TangentBasis(c - T_W_C[2].translation());
  const Eigen::Vector2d e = B * (cv.v - v_true);
  std::printf("camera-only tangential error with the ego turning at 20 deg/s: %.3f m/s (%d features)\n", e.norm(), cv.features);
  EXPECT_LT(e.norm(), 0.2) << "camera v " << cv.v.transpose() << " truth " << v_true.transpose();
  EXPECT_GE(cv.features, o.min_features);
}

namespace {

// A 640 × 480 image of 4-pixel random blocks, blurred: texture every corner detector finds.
cv::Mat BlockTexture(int seed) {
  cv::Mat small(120, 160, CV_8U), g;
  cv::RNG rng(seed);
  rng.fill(small, cv::RNG::UNIFORM, 20, 235);
  cv::resize(small, g, cv::Size(640, 480), 0, 0, cv::INTER_NEAREST);
  cv::GaussianBlur(g, g, cv::Size(5, 5), 1.0);
  return g;
}

// `g` moved right by dx pixels (the left edge replicated).
cv::Mat ShiftedRight(const cv::Mat& g, double dx) {
  cv::Mat out;
  const cv::Mat shift = (cv::Mat_<double>(2, 3) << 1, 0, dx, 0, 1, 0);
  cv::warpAffine(g, out, shift, g.size(), cv::INTER_NEAREST, cv::BORDER_REPLICATE);
  return out;
}

}  // namespace

TEST(CameraVelocity, OnlyTheLineOfSightPartOfTheDepthVelocityEnters) {
  // A fronto-parallel textured patch at depth 20 m, 150 px right of the principal point (the
  // line of sight 16.7° off the optical axis), shifted by exactly 4 px between the images.
  // Hand-solved: the ray turns by 4·f/(f² + 150²) = 7.34 mrad per 4 px, at range 20/cos 16.7° =
  // 20.88 m: 0.153 m in 0.1 s, 1.53 m/s across the line of sight. Along it, the camera sees
  // nothing: the estimate must carry v_depth's line-of-sight part and only that, whatever
  // v_depth does across it (a lidar's tangential velocity is its poor part).
  const CameraIntrinsics K{640, 480, 500, 500, 320, 240};
  const cv::Mat g0 = BlockTexture(3);
  const cv::Mat g1 = ShiftedRight(g0, 4);
  const Iso3 T = Iso3::Identity();   // camera = world
  std::vector<Vec3> pts;
  for (double u = 420; u <= 520; u += 2.5)
    for (double v = 190; v <= 290; v += 2.5) pts.emplace_back(20 * (u - K.cx) / K.fx, 20 * (v - K.cy) / K.fy, 20);
  const Vec3 sight = Vec3(20 * 150 / K.fx, 0, 20).normalized();
  const Vec3 across = Vec3(sight.z(), 0, -sight.x());   // horizontal, across the line of sight
  CameraVelocityOptions o;
  for (const Vec3& v_depth : std::vector<Vec3>{Vec3(0, 0, 0), Vec3(0, 0, 5), Vec3(0, 0, 5) + 3 * across}) {
    const CameraVelocity c = EstimateCameraVelocity({&g0, T, pts, {}}, {&g1, T, pts, {}}, K, 0.1, v_depth, o);
    ASSERT_TRUE(c.valid) << c.reason;
    // Each feature keeps its own line of sight's part; they fan out ±0.1 rad about the patch's,
    // so the mean can differ by |v_depth|·0.1²: 0.05 m/s here. (Carried along the optical axis
    // instead, as a depth, v_depth = (0, 0, 5) would read 5.7 m/s along the line of sight.)
    EXPECT_NEAR(sight.dot(c.v), sight.dot(v_depth), 0.06) << "v_depth " << v_depth.transpose();
    // Across: 1.53 m/s at the patch centre, ±4 % over its width, scaled by the range change.
    const double range_scale = (20.88 + 0.1 * sight.dot(v_depth)) / 20.88;
    EXPECT_NEAR(across.dot(c.v), 1.533 * range_scale, 0.05) << "v_depth " << v_depth.transpose();
    EXPECT_NEAR(c.v.y(), 0, 0.06);
  }
}

TEST(CameraVelocity, AnUncertainSeedDeepensThePyramidToReachIt) {
  // A patch at 20 m on the optical axis moving 1.8 m across it between images 0.1 s apart: 45 px
  // at f = 500, 18 m/s. Seeded at rest (a new track's lidar velocity, blind across the line of
  // sight), the pyramid of top level 2 reaches ≈ 11/2 · (1 + 2 + 4) = 38.5 px and loses the motion;
  // given the seed's σ (18 m/s: 45 px, 3σ = 135 px) it deepens to level 4 (170.5 px; level 3
  // reaches 82.5) and finds 18 m/s.
  const CameraIntrinsics K{640, 480, 500, 500, 320, 240};
  const cv::Mat g0 = BlockTexture(11);
  const cv::Mat g1 = ShiftedRight(g0, 45);
  const Iso3 T = Iso3::Identity();
  std::vector<Vec3> pts0, pts1;
  for (double u = 270; u <= 370; u += 2.5)
    for (double v = 190; v <= 290; v += 2.5) {
      pts0.emplace_back(20 * (u - K.cx) / K.fx, 20 * (v - K.cy) / K.fy, 20);
      pts1.push_back(pts0.back() + Vec3(1.8, 0, 0));
    }
  const CameraVelocityOptions o;
  EXPECT_EQ(PyramidLevels(0, o), o.lk_levels);
  EXPECT_EQ(PyramidLevels(12.0, o), 2);   // 3 · 12 = 36 px ≤ 38.5
  EXPECT_EQ(PyramidLevels(13.0, o), 3);   // 39 px > 38.5, ≤ 82.5
  EXPECT_EQ(PyramidLevels(60.0, o), 4);   // 180 px > 170.5: the cap
  CameraVelocityOptions capped = o;
  capped.lk_max_levels = 1;   // below lk_levels: never deeper, never shallower
  EXPECT_EQ(PyramidLevels(60.0, capped), o.lk_levels);
  const CameraVelocity fixed = EstimateCameraVelocity({&g0, T, pts0, {}}, {&g1, T, pts1, {}}, K, 0.1, Vec3::Zero(), o);
  EXPECT_FALSE(fixed.valid && std::abs(fixed.v.x() - 18) < 1) << "fixed pyramid " << fixed.v.transpose();
  const CameraVelocity deep = EstimateCameraVelocity({&g0, T, pts0, {}}, {&g1, T, pts1, {}}, K, 0.1, Vec3::Zero(), o, 18.0);
  ASSERT_TRUE(deep.valid) << deep.reason;
  EXPECT_EQ(deep.levels, 4);
  // Each feature's motion along its own line of sight (18 sin θ, θ within ±0.1 rad of the axis)
  // is taken from v_depth, 0: it cancels over the centred patch in z, and x reads 18 cos²θ, on
  // average 18 (1 − 0.1²/3) = 17.94 m/s.
  EXPECT_NEAR(deep.v.x(), 17.94, 0.2);
  EXPECT_NEAR(deep.v.y(), 0, 0.1);
  EXPECT_NEAR(deep.v.z(), 0, 0.25);
}

TEST(CameraVelocity, ASparseObjectsSmallMaskIsTriedOnceMoreWider) {
  // Nine returns of a far or occluded object, 30 px apart around the principal point at 20 m, on a
  // texture moved 4 px right: hand-solved, 4/500 rad · 20 m / 0.1 s = 1.6 m/s along x. Nine discs
  // of radius 3 px (≈ 28 px² each, corners 4 px apart) hold fewer corners than the 15 features
  // asked for; the second try's discs of 10 px, cut to the returns' outline (a 60 px square), hold
  // enough.
  const CameraIntrinsics K{640, 480, 500, 500, 320, 240};
  const cv::Mat g0 = BlockTexture(5);
  const cv::Mat g1 = ShiftedRight(g0, 4);
  const Iso3 T = Iso3::Identity();
  std::vector<Vec3> pts;
  for (double u = 290; u <= 350; u += 30)
    for (double v = 210; v <= 270; v += 30) pts.emplace_back(20 * (u - K.cx) / K.fx, 20 * (v - K.cy) / K.fy, 20);
  CameraVelocityOptions o;
  o.min_features = 15;
  o.sparse_mask_radius_px = 0;   // no second try
  const CameraVelocity once = EstimateCameraVelocity({&g0, T, pts, {}}, {&g1, T, pts, {}}, K, 0.1, Vec3::Zero(), o);
  ASSERT_FALSE(once.valid);
  EXPECT_TRUE(once.reason == "few_corners" || once.reason == "few_features") << once.reason;
  o.sparse_mask_radius_px = 10;
  const CameraVelocity wider = EstimateCameraVelocity({&g0, T, pts, {}}, {&g1, T, pts, {}}, K, 0.1, Vec3::Zero(), o);
  ASSERT_TRUE(wider.valid) << wider.reason;
  EXPECT_TRUE(wider.wider_mask);
  EXPECT_GE(wider.features, 15);
  // The features lie within 0.09 rad of the axis: x reads 1.6 cos²θ ≥ 1.58, and y, z nothing.
  EXPECT_NEAR(wider.v.x(), 1.6, 0.05);
  EXPECT_NEAR(wider.v.y(), 0, 0.05);
  EXPECT_NEAR(wider.v.z(), 0, 0.1);
  // A dense object's first mask suffices: no second try.
  o.min_features = CameraVelocityOptions{}.min_features;
  std::vector<Vec3> dense;
  for (double u = 270; u <= 370; u += 2.5)
    for (double v = 190; v <= 290; v += 2.5) dense.emplace_back(20 * (u - K.cx) / K.fx, 20 * (v - K.cy) / K.fy, 20);
  const CameraVelocity first = EstimateCameraVelocity({&g0, T, dense, {}}, {&g1, T, dense, {}}, K, 0.1, Vec3::Zero(), o);
  ASSERT_TRUE(first.valid) << first.reason;
  EXPECT_FALSE(first.wider_mask);
}

TEST(CameraVelocity, TheNearestReturnOnAPixelIsKeptWithItsObject) {
  // Hand-solved projections (f 500, centre (320, 240)): (0, 0, 10) and (0, 0, 20) fall on pixel
  // (320, 240), the nearer kept with its label; (2, 0, 10) on (420, 240); one behind the camera
  // and one beyond the image's edge are not drawn.
  const CameraIntrinsics K{640, 480, 500, 500, 320, 240};
  const NearestReturns n = ProjectNearestReturns({Vec3(0, 0, 20), Vec3(0, 0, 10), Vec3(2, 0, 10), Vec3(0, 0, -5), Vec3(20, 0, 10)},
                                                 {7, 8, 9, 10, 11}, Iso3::Identity(), K);
  EXPECT_FLOAT_EQ(n.depth.at<float>(240, 320), 10.0f);
  EXPECT_EQ(n.label.at<int>(240, 320), 8);
  EXPECT_FLOAT_EQ(n.depth.at<float>(240, 420), 10.0f);
  EXPECT_EQ(n.label.at<int>(240, 420), 9);
  EXPECT_EQ(cv::countNonZero(n.label >= 0), 2);
  EXPECT_TRUE(std::isinf(n.depth.at<float>(0, 0)));
}

TEST(CameraVelocity, AnOccludersFeaturesAreNotTheObjects) {
  // A textureless object at 20 m (its image a flat grey: nothing of its own to track) behind a
  // textured occluder at 10 m, a band 30 px wide across it (u 330–359), which moves 4 px right
  // between the images. The object's returns lie in columns 5 px left and right of the band, every
  // 10 px down it: the first mask's discs (3 px) stay on the grey and find no corners; the second
  // try's (6 px) reach 2 px into the band. Without the occlusion test, the occluder's corners there
  // are taken for the object's, which is given the occluder's motion (4 px at 20 m: 1.6 m/s); with
  // it, the band's footprint is cut from the mask and nothing is left to track.
  const CameraIntrinsics K{640, 480, 500, 500, 320, 240};
  const cv::Mat texture = BlockTexture(9);
  cv::Mat g0(480, 640, CV_8U, cv::Scalar(128)), g1 = g0.clone();
  texture(cv::Rect(330, 190, 30, 101)).copyTo(g0(cv::Rect(330, 190, 30, 101)));
  texture(cv::Rect(330, 190, 30, 101)).copyTo(g1(cv::Rect(334, 190, 30, 101)));
  const Iso3 T = Iso3::Identity();
  std::vector<Vec3> object, all;
  std::vector<int> label;
  const auto add = [&](double u, double v, double z, int l) {
    all.emplace_back(z * (u - K.cx) / K.fx, z * (v - K.cy) / K.fy, z);
    label.push_back(l);
    if (l == 0) object.push_back(all.back());
  };
  for (double v = 190; v <= 290; v += 10) {
    add(325, v, 20, 0);
    add(364, v, 20, 0);
    for (double u = 330; u < 360; u += 2.5) add(u, v, 10, 1);
  }
  const NearestReturns n = ProjectNearestReturns(all, label, T, K);
  CameraVelocityOptions o;
  o.sparse_mask_radius_px = 6;
  o.occluder_margin_m = 0;   // no test
  CameraView prev{&g0, T, object, {}, &n, 0}, cur{&g1, T, object, {}};
  const CameraVelocity fooled = EstimateCameraVelocity(prev, cur, K, 0.1, Vec3::Zero(), o);
  ASSERT_TRUE(fooled.valid) << fooled.reason;
  EXPECT_TRUE(fooled.wider_mask);
  EXPECT_NEAR(fooled.v.x(), 1.6, 0.2);   // the occluder's motion, at the object's depth
  o.occluder_margin_m = 1.0;
  const CameraVelocity tested = EstimateCameraVelocity(prev, cur, K, 0.1, Vec3::Zero(), o);
  EXPECT_FALSE(tested.valid);
  EXPECT_EQ(tested.reason, "few_corners");
}

TEST(CameraStage, ANewTracksSeedTakesThePredictionWhereTheLidarIsBlind) {
  // The lidar sees a flank (x constrained, σ 0.1; y nearly free, σ 10) and reads +5 m/s along it;
  // the prediction says −7 ± 1. Hand-solved per axis (diagonal): y = (5/100 − 7/1) / (1/100 + 1)
  // = −6.881, σ² = 1/1.01; x = (0/0.01 + 0.2/1) / (100 + 1) = 0.00198, σ² = 1/101.
  const Gaussian3 lidar{Vec3(0, 5, 0), Vec3(0.01, 100, 0.09).asDiagonal()};
  const Gaussian3 predicted{Vec3(0.2, -7, 0), Mat3::Identity()};
  const Gaussian3 s = CombinedSeed(lidar, predicted);
  EXPECT_NEAR(s.mean.y(), -6.95 / 1.01, 1e-9);
  EXPECT_NEAR(s.mean.x(), 0.2 / 101, 1e-9);
  EXPECT_NEAR(s.covariance(1, 1), 1 / 1.01, 1e-9);
  EXPECT_NEAR(s.covariance(0, 0), 1.0 / 101, 1e-9);
  EXPECT_NEAR(TangentialSigma(s.covariance, Vec3(1, 0, 0)), std::sqrt(1 / 1.01), 1e-9);
}

TEST(CameraStage, TheSeedsTangentialSigmaIsTheLargestAcrossTheLineOfSight) {
  const Mat3 C = Vec3(4.0, 9.0, 0.01).asDiagonal();
  EXPECT_NEAR(TangentialSigma(C, Vec3(10, 0, 0)), 3.0, 1e-9);   // across x: y (σ 3) and z
  EXPECT_NEAR(TangentialSigma(C, Vec3(0, -5, 0)), 2.0, 1e-9);   // across y: x (σ 2) and z
  // 45° between x and y: across it, (−1, 1)/√2 carries (4 + 9)/2 = 6.5.
  EXPECT_NEAR(TangentialSigma(C, Vec3(1, 1, 0)), std::sqrt(6.5), 1e-9);
}

namespace {

// A fronto-parallel textured patch at depth 20 m, 150 px right of the principal point, seen by a
// camera moving forward by `forward_m` between its images (camera = world, optical z forward);
// `object_moves` makes the patch move with the camera (an object pacing the ego), else it is
// static and its image grows by 20 / (20 − forward_m) about the principal point.
struct PatchPair {
  CameraIntrinsics K{640, 480, 500, 500, 320, 240};
  cv::Mat g0, g1;
  Iso3 T0 = Iso3::Identity(), T1 = Iso3::Identity();
  std::vector<Vec3> pts0, pts1;
};

PatchPair MovingCameraPatch(double forward_m, bool object_moves) {
  PatchPair p;
  p.g0 = BlockTexture(5);
  p.T1.translation() = Vec3(0, 0, forward_m);
  const double s = object_moves ? 1.0 : 20.0 / (20.0 - forward_m);
  const cv::Mat zoom = (cv::Mat_<double>(2, 3) << s, 0, p.K.cx * (1 - s), 0, s, p.K.cy * (1 - s));
  cv::warpAffine(p.g0, p.g1, zoom, p.g0.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  for (double u = 420; u <= 520; u += 2.5)
    for (double v = 190; v <= 290; v += 2.5) p.pts0.emplace_back(20 * (u - p.K.cx) / p.K.fx, 20 * (v - p.K.cy) / p.K.fy, 20);
  p.pts1 = p.pts0;
  if (object_moves)
    for (Vec3& x : p.pts1) x.z() += forward_m;
  return p;
}

}  // namespace

TEST(CameraVelocity, TheDepthJacobianIsTheEstimatesOwnDerivative) {
  // A finite difference of the estimator itself: every depth of image k−1 scaled by (1 + ε) —
  // the object's returns scaled about the camera centre keep their pixels — moves the estimate
  // by ε ∂v/∂ε, linearly (each feature's velocity is linear in its depth).
  for (const bool pacing : {false, true}) {
    const PatchPair p = MovingCameraPatch(0.8, pacing);
    const Vec3 v_depth = pacing ? Vec3(0, 0, 8) : Vec3::Zero();
    const CameraVelocityOptions o;
    const CameraVelocity c0 = EstimateCameraVelocity({&p.g0, p.T0, p.pts0, {}}, {&p.g1, p.T1, p.pts1, {}}, p.K, 0.1, v_depth, o);
    ASSERT_TRUE(c0.valid) << c0.reason;
    // ε large enough that the tracks' own convergence (a few 0.001 px, moved by the seed) is
    // small against ε ∂v/∂ε; the estimate is linear in ε, so the difference is exact otherwise.
    const double eps = 0.05;
    std::vector<Vec3> scaled = p.pts0;
    for (Vec3& x : scaled) x *= 1 + eps;
    const CameraVelocity c1 = EstimateCameraVelocity({&p.g0, p.T0, scaled, {}}, {&p.g1, p.T1, p.pts1, {}}, p.K, 0.1, v_depth, o);
    ASSERT_TRUE(c1.valid) << c1.reason;
    ASSERT_EQ(c1.features, c0.features);
    const Vec3 fd = (c1.v - c0.v) / eps;
    EXPECT_LT((fd - c0.depth_jacobian).norm(), 0.05 * std::max(1.0, fd.norm())) << "pacing " << pacing << ": finite difference "
                                                                                 << fd.transpose() << ", Jacobian "
                                                                                 << c0.depth_jacobian.transpose();
  }
}

TEST(CameraVelocity, ADepthErrorMovesAStaticObjectNotOnePacingTheEgo) {
  // Hand-solved, the ego driving forward at 8 m/s (0.8 m between the images). A static patch at
  // 20.88 m range, 16.7° off the axis: its camera-relative displacement is the camera's, −0.8 m
  // along z, whose part across the line of sight, 0.8 sin 16.7° = 0.230 m, a relative depth error
  // ε scales: ∂v/∂ε across = 2.30 m/s (× 20.88 / (20.88 − 0.8 cos 16.7°) = 1.038 for the ray of
  // image k, 2.39). A patch pacing the ego has no camera-relative displacement: 0 across. (The
  // Jacobian J = v would give 0 for the static one, 8 · 0.287 = 2.3 m/s for the pacing one.)
  const Vec3 sight = Vec3(20 * 150 / 500.0, 0, 20).normalized();
  const Vec3 across = Vec3(sight.z(), 0, -sight.x());
  const CameraVelocityOptions o;
  const PatchPair still = MovingCameraPatch(0.8, false);
  const CameraVelocity s = EstimateCameraVelocity({&still.g0, still.T0, still.pts0, {}}, {&still.g1, still.T1, still.pts1, {}},
                                                  still.K, 0.1, Vec3::Zero(), o);
  ASSERT_TRUE(s.valid) << s.reason;
  EXPECT_NEAR(s.v.norm(), 0, 0.1);
  const double range = 20 / sight.z(), factor = range / (range - 0.8 * sight.z());
  // The features fan out ±0.1 rad about the patch's line of sight: ±5 % in sin of the angle.
  EXPECT_NEAR(across.dot(s.depth_jacobian), 8 * sight.x() * factor, 0.05 * 8 * sight.x());
  const PatchPair pace = MovingCameraPatch(0.8, true);
  const CameraVelocity q = EstimateCameraVelocity({&pace.g0, pace.T0, pace.pts0, {}}, {&pace.g1, pace.T1, pace.pts1, {}},
                                                  pace.K, 0.1, Vec3(0, 0, 8), o);
  ASSERT_TRUE(q.valid) << q.reason;
  EXPECT_NEAR(q.v.z(), 8, 0.1);
  EXPECT_NEAR(across.dot(q.depth_jacobian), 0, 0.05);
  // The covariance carries the depth term through the Jacobian: the static patch's across-sight
  // variance holds (σ_rel · 2.39)², the pacing one's does not.
  const double floor_rel = o.depth_sigma_rel;
  EXPECT_GT(across.dot(s.covariance * across), std::pow(floor_rel * 8 * sight.x() * factor, 2));
}

TEST(CameraVelocity, DegradedInputsAreRefusedWithAReason) {
  CameraIntrinsics K{320, 240, 200, 200, 160, 120};
  const cv::Mat black = cv::Mat::zeros(240, 320, CV_8U);
  const std::vector<Vec3> pts = {Vec3(10, 0, 0)};
  CameraVelocityOptions o;
  const Iso3 T = MakePose(Vec3::Zero(), RotationFromRpyDeg(-90, 0, -90));
  EXPECT_EQ(EstimateCameraVelocity({&black, T, pts, {}}, {&black, T, pts, {}}, K, 0.1, Vec3::Zero(), o).reason, "black_image");
  EXPECT_EQ(EstimateCameraVelocity({nullptr, T, pts, {}}, {&black, T, pts, {}}, K, 0.1, Vec3::Zero(), o).reason, "no_image");
  cv::Mat grey(240, 320, CV_8U, cv::Scalar(128));
  const std::vector<Vec3> behind = {Vec3(-10, 0, 0), Vec3(-11, 0, 0)};
  EXPECT_EQ(EstimateCameraVelocity({&grey, T, behind, {}}, {&grey, T, behind, {}}, K, 0.1, Vec3::Zero(), o).reason, "outside_image");
}

TEST(CameraEgo, TheStaticSceneMeasuresTheCameraMotionBetterThanTheIns) {
  // A drive past static clutter with the INS noise of the library's scenarios (1 cm, 0.02° per
  // pose): between two images the INS relative pose is off by √2 × that; the PnP on the static
  // returns must do better where it matters — the displacement it induces on points 15–45 m ahead.
  sim::Scenario sc;
  sc.name = "camera_ego";
  sc.seed = 21;
  sc.duration_s = 1.0;
  sc.camera = sim::CameraSpec{};
  sc.ego.speed_mps = 6;
  sc.ego.yaw_rate_dps = 10;
  sc.statics.random_boxes = 20;
  sc.statics.area[1] = 70;
  const sim::Simulator sim(sc);
  const PoseStream ins(sim.InsPoses());
  const auto& K = sc.camera->intrinsics;
  cv::Mat prev_gray;
  std::vector<Vec3> prev_static;
  Iso3 prev_ins, prev_true;
  double se_ins = 0, se_cam = 0, z2_rot = 0, z2_trans = 0, sigma_rot = 0, sigma_trans = 0;
  int n = 0, measured = 0;
  for (int k = 0; k < sim.frame_count(); ++k) {
    const sim::SimFrame f = sim.RenderFrame(k);
    cv::Mat gray;
    cv::cvtColor(f.image, gray, cv::COLOR_BGR2GRAY);
    const Iso3 T_ins = ins.At(f.t0) * sim.T_B_C(), T_true = sim.TrueEgoPose(f.t0) * sim.T_B_C();
    if (k > 0) {
      const CameraEgoMotion e = EstimateCameraEgoMotion(prev_gray, gray, prev_static, prev_ins, T_ins, K, CameraEgoOptions{});
      measured += e.valid;
      const Iso3 rel_true = prev_true.inverse() * T_true;
      if (e.valid) {
        // The PnP's own σ against its actual error (camera k's pose relative to k−1).
        const Iso3 err = (prev_ins.inverse() * e.T_W_Ccur).inverse() * rel_true;
        z2_rot += std::pow(Eigen::AngleAxisd(err.linear()).angle() / e.rotation_sigma_rad, 2);
        z2_trans += (err.translation() / e.translation_sigma_m).squaredNorm();
        sigma_rot += e.rotation_sigma_rad;
        sigma_trans += e.translation_sigma_m;
      }
      for (const Vec3& X : {Vec3(0, 0, 15), Vec3(3, 0, 30), Vec3(-6, 0, 45)}) {
        const Vec3 d_ins = (prev_ins.inverse() * T_ins) * X - rel_true * X;
        const Vec3 d_cam = (prev_ins.inverse() * e.T_W_Ccur) * X - rel_true * X;
        se_ins += d_ins.head<2>().squaredNorm();
        se_cam += d_cam.head<2>().squaredNorm();
        ++n;
      }
    }
    prev_static.clear();
    for (size_t i = 0; i < f.cloud.size(); ++i)
      if (f.labels[i] == 0) prev_static.push_back(ins.At(f.t0 + f.cloud.t[i]) * sim.T_B_L() * f.cloud.xyz[i]);
    prev_gray = gray;
    prev_ins = T_ins;
    prev_true = T_true;
  }
  const double rms_ins = std::sqrt(se_ins / n), rms_cam = std::sqrt(se_cam / n);
  std::printf("camera relative pose, induced displacement 15-45 m ahead: INS %.2f cm, static-scene PnP %.2f cm (%d of %d pairs)\n",
              100 * rms_ins, 100 * rms_cam, measured, sim.frame_count() - 1);
  std::printf("PnP sigma: rotation %.4f deg, translation %.2f cm (means); error/sigma mean square: rotation %.2f, translation %.2f\n",
              sigma_rot / measured / kDegToRad, 100 * sigma_trans / measured, z2_rot / measured, z2_trans / measured);
  EXPECT_EQ(measured, sim.frame_count() - 1);
  // Consistent, the error over the σ of its largest axis has a mean square of at most 3 (three
  // axes); the reprojection σ leaves out the static returns' own depth noise, so allow the σ to be
  // up to 2× small (12), which a σ an order of magnitude off would far exceed.
  EXPECT_LT(z2_rot / measured, 12);
  EXPECT_LT(z2_trans / measured, 12);
  EXPECT_LT(rms_cam, 0.5 * rms_ins);
  EXPECT_LT(rms_cam, 0.01);
}

// Points on an object 15–25 m ahead of the camera, the camera advancing 0.7 m and sliding 0.1 m
// by image k: the corners are where the moved points are seen. Twice: with the camera frame the
// world's, and in the rig's orientation (camera roll −90°, yaw −90° on a body heading 30°), so a
// rotation taken the wrong way round fails. The velocity against the static scene comes back:
// exactly (to 1 mm/s) for a static object, and for one moving to within the linearisation's error
// (across the line of sight the second-order term below; along it, where only the features'
// spread sees it, 5 %).
TEST(CameraVelocity, TheFeaturesMotionAgainstTheStaticSceneComesBack) {
  CameraIntrinsics K{1520, 568, 968.3, 965.0, 760, 284};
  const double dt = 0.1;
  const auto pixel = [&](const Iso3& T_W_C, const Vec3& X) {
    const Vec3 c = T_W_C.inverse() * X;
    return cv::Point2f(static_cast<float>(K.fx * c.x() / c.z() + K.cx), static_cast<float>(K.fy * c.y() / c.z() + K.cy));
  };
  const fusion::CameraVelocityOptions o;
  const Mat3 R_rig = (Eigen::AngleAxisd(30 * kDegToRad, Vec3::UnitZ()) * Eigen::AngleAxisd(-90 * kDegToRad, Vec3::UnitZ()) *
                      Eigen::AngleAxisd(-90 * kDegToRad, Vec3::UnitX())).toRotationMatrix();
  for (const Mat3& R : {Mat3(Mat3::Identity()), R_rig}) {
    fusion::CameraView prev, cur;
    prev.T_W_C = MakePose(Vec3(3, -2, 1.7), R);
    cur.T_W_C = prev.T_W_C * MakePose(Vec3(0.1, 0, 0.7), Mat3::Identity());
    for (const Vec3& v_cam : {Vec3(0, 0, 0), Vec3(1.0, 0.5, -3.0), Vec3(-2.0, 0.0, 2.0)}) {
      const Vec3 v = R * v_cam;   // world frame
      std::vector<fusion::SceneFeature> f;
      for (int i = 0; i < 5; ++i)
        for (int j = 0; j < 4; ++j) {
          const Vec3 X = prev.T_W_C * Vec3(-2.0 + i, -0.5 + 0.4 * j, 15 + 2.5 * i);   // a car's flank seen obliquely
          f.push_back({pixel(prev.T_W_C, X), pixel(cur.T_W_C, X + v * dt), 15 + 2.5 * i, 0.005});
        }
      const fusion::SceneVelocity s = fusion::SceneRelativeVelocity(f, prev, cur, K, dt, o);
      ASSERT_TRUE(s.valid);
      const Vec3 got = R.transpose() * s.v;   // back in the camera frame: z along the line of sight
      // Second order: a displacement δz along the line of sight changes the scale of the one
      // across it by δz / z, z at least 15 − 0.7 − 0.3 = 14 m in image k.
      const double tol_across = v_cam.head<2>().norm() * std::abs(v_cam.z()) * dt / 14 + 1e-3;
      const double tol_along = 0.05 * std::abs(v_cam.z()) + 1e-3;
      EXPECT_NEAR(got.x(), v_cam.x(), tol_across) << v_cam.transpose();
      EXPECT_NEAR(got.y(), v_cam.y(), tol_across) << v_cam.transpose();
      EXPECT_NEAR(got.z(), v_cam.z(), tol_along) << v_cam.transpose();
      // Along the line of sight the camera is the weaker: its σ there is the larger.
      const Mat3 C = R.transpose() * s.covariance * R;
      EXPECT_GT(C(2, 2), C(0, 0));
    }
    EXPECT_FALSE(fusion::SceneRelativeVelocity({{cv::Point2f(1, 1), cv::Point2f(1, 1), 10, 0.01}}, prev, cur, K, dt, o).valid);
  }
}

TEST(CameraVelocity, ACameraThatSeesNoMotionAndRejectsTheTracksVetoesIt) {
  const fusion::Gaussian3 still{Vec3(0.1, 0, 0), Mat3::Identity() * 0.01};   // χ² 1 against standing
  const fusion::VelocityEstimate fast{Vec3(3, 0, 0), Mat3::Identity() * 0.01};   // (2.9)² / 0.02 = 420
  const fusion::VelocityEstimate slow{Vec3(0.3, 0, 0), Mat3::Identity() * 0.01};  // (0.2)² / 0.02 = 2
  EXPECT_EQ(fusion::JudgeMotion(still, fast, 11.34, 16.27), fusion::CameraVerdict::kStill);
  EXPECT_EQ(fusion::JudgeMotion(still, slow, 11.34, 16.27), fusion::CameraVerdict::kNone);
  // A track the camera does not reject: 0.5 m/s, but its own σ 1 m/s ((0.4)² / 1.01 = 0.16).
  const fusion::VelocityEstimate loose{Vec3(0.5, 0, 0), Mat3::Identity()};
  EXPECT_EQ(fusion::JudgeMotion(still, loose, 11.34, 16.27), fusion::CameraVerdict::kNone);
  const fusion::Gaussian3 moving{Vec3(1, 0, 0), Mat3::Identity() * 0.01};   // χ² 100: the features move
  EXPECT_EQ(fusion::JudgeMotion(moving, fast, 11.34, 16.27), fusion::CameraVerdict::kNone);
  // A far car's looming, σ 3.4 m/s along the line of sight, one measurement 4.8 σ off: the
  // camera rejects the track's 9.2 m/s (χ² 23) but could not have told it from standing (7.2).
  Mat3 far = Mat3::Identity() * 0.04;
  far(0, 0) = 3.44 * 3.44;
  const fusion::Gaussian3 looming{Vec3(-7.3, -0.2, 0.4), far};
  const fusion::VelocityEstimate ahead{Vec3(9.22, 0.03, 0), Mat3::Identity() * 0.25};
  EXPECT_EQ(fusion::JudgeMotion(looming, ahead, 11.34, 16.27), fusion::CameraVerdict::kNone);
}
