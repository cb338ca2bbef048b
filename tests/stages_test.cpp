// Ego undistortion, object extraction, object undistortion and crispness against hand-solved cases.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "common/error.hpp"
#include "detect/box_fit.hpp"
#include "detect/box_refine.hpp"
#include "detect/cluster.hpp"
#include "detect/ground.hpp"
#include "detect/extract.hpp"
#include "ego/ego_motion.hpp"
#include "eval/crispness.hpp"
#include "undistort/static_map.hpp"
#include "undistort/undistort.hpp"

using namespace lidvel;

TEST(Ego, PerPointPosesFollowAnAnalyticTurn) {
  // The vehicle turns at 1 rad/s about its origin while moving 10 m/s along x (INS at 100 Hz).
  std::vector<StampedPose> s;
  for (int i = -5; i <= 20; ++i) {
    const double t = 0.01 * i;
    s.push_back({t, MakePose(Vec3(10 * t, 0, 0), Eigen::AngleAxisd(t, Vec3::UnitZ()).toRotationMatrix())});
  }
  const PoseStream poses(s);
  PointCloud c;
  c.push_back(Vec3(5, 0, 0), 0, 0.0, 0);
  c.push_back(Vec3(5, 0, 0), 0, 0.075, 0);
  const Iso3 T_B_L = MakePose(Vec3(0, 0, 1.8), Mat3::Identity());
  const PointCloud w = ego::ToWorld(c, 0.0, 0.1, poses, T_B_L);
  EXPECT_TRUE(w.xyz[0].isApprox(Vec3(5, 0, 1.8), 1e-12));
  // At t = 0.075: origin at 0.75 m, heading 0.075 rad.
  const Vec3 expected = Vec3(0.75, 0, 0) + Eigen::AngleAxisd(0.075, Vec3::UnitZ()) * Vec3(5, 0, 1.8);
  EXPECT_LT((w.xyz[1] - expected).norm(), 1e-9);
  // The paper's frame model interpolates between the t0 and t1 poses only: here exact too.
  ego::EgoOptions frame_model;
  frame_model.model = ego::EgoOptions::Model::kFrameConstantVelocity;
  EXPECT_LT((ego::ToWorld(c, 0.0, 0.1, poses, T_B_L, frame_model).xyz[1] - expected).norm(), 1e-9);
  // Poses that do not cover the frame: an error, not a clamp.
  EXPECT_THROW(ego::ToWorld(c, 0.15, 0.25, poses, T_B_L), RangeError);
}

TEST(Undistort, MovesARigidObjectBackToItsReferencePose) {
  PointCloud c;
  const Vec3 v(10, -3, 0);
  for (int i = 0; i < 10; ++i) c.push_back(Vec3(20 + 0.1 * i, 1, 1) + (0.01 * i) * v, 0, 0.01 * i, 0);
  PointCloud at_t0 = c;
  std::vector<int> idx(10);
  for (int i = 0; i < 10; ++i) idx[i] = i;
  undistort::UndistortPoints(at_t0, idx, 5.0, 5.0, v);
  for (int i = 0; i < 10; ++i) EXPECT_LT((at_t0.xyz[i] - Vec3(20 + 0.1 * i, 1, 1)).norm(), 1e-12);
  PointCloud at_t1 = c;
  undistort::UndistortPoints(at_t1, idx, 5.0, 5.1, v);
  EXPECT_LT((at_t1.xyz[0] - (Vec3(20, 1, 1) + 0.1 * v)).norm(), 1e-12);
  undistort::UndistortOptions o;
  o.reference = undistort::UndistortOptions::Reference::kFrameEnd;
  EXPECT_DOUBLE_EQ(undistort::ReferenceTime(o, 5.0, 5.1), 5.1);
}

TEST(Undistort, AGhostCopyLiesInsideTheBoxWhereItWasAtItsTime) {
  // A car (4 × 2 × 1.5 m) at 10 m/s along x, its box at the origin at t_ref = t0 = 5 s but fitted
  // 0.3 rad off its motion. Hand-placed returns (x, y, z, time since t0): (5, 0, 0.5) at 0.5 s is
  // where the box was then (inside); at 0 s it is 5 m ahead of it (outside); (1.9, −0.9, 0.5) at 0 s
  // is inside the box turned onto the motion (|x| ≤ 2, |y| ≤ 1), outside the one fitted off it (its
  // local y −1.42: beyond 1 + 0.2); the same at z 0.1 is the road under the car (below ground_clear
  // 0.25); (0, 1.15, 0.5) is within the 0.2 m margin, (0, 1.3, 0.5) beyond it.
  PointCloud c;
  c.push_back(Vec3(5, 0, 0.5), 0, 0.5, 0);
  c.push_back(Vec3(5, 0, 0.5), 0, 0.0, 0);
  c.push_back(Vec3(1.9, -0.9, 0.5), 0, 0.0, 0);
  c.push_back(Vec3(1.9, -0.9, 0.1), 0, 0.0, 0);
  c.push_back(Vec3(0, 1.15, 0.5), 0, 0.0, 0);
  c.push_back(Vec3(0, 1.3, 0.5), 0, 0.0, 0);
  Box3 box;
  box.bottom_center = Vec3(0, 0, 0);
  box.yaw = 0.3;
  box.l = 2;   // length and width swapped as well: the longer side is taken along the motion
  box.w = 4;
  box.h = 1.5;
  const std::vector<int> all{0, 1, 2, 3, 4, 5};
  EXPECT_EQ(undistort::InsideSweptBox(c, all, 5.0, 5.0, box, Vec3(10, 0, 0), 0.2, 0.25), (std::vector<int>{0, 2, 4}));
  Box3 fitted = box;
  std::swap(fitted.l, fitted.w);
  EXPECT_FALSE(fitted.Contains(c.xyz[2], 0.2));   // the box as fitted misses the corner return
  // Standing still (v = 0) the box is taken as fitted: only what it holds now.
  EXPECT_EQ(undistort::InsideSweptBox(c, all, 5.0, 5.0, fitted, Vec3::Zero(), 0.2, 0.25), (std::vector<int>{4}));
}

TEST(Undistort, RefitSlidesTheBoxOntoTheVisibleFace) {
  Box3 prior;
  prior.l = 4;
  prior.w = 2;
  prior.h = 1.5;
  // The visible rear face lies at x = -2.5: 0.5 m behind the prior's rear at -2.
  std::vector<Vec3> pts = {Vec3(-2.5, -0.8, 0.5), Vec3(-2.5, 0.8, 1.0), Vec3(-2.5, 0.0, 1.4)};
  const Box3 b = undistort::RefitBox(prior, pts);
  EXPECT_NEAR(b.bottom_center.x(), -0.5, 1e-12);
  EXPECT_NEAR(b.bottom_center.y(), 0.0, 1e-12);
  EXPECT_DOUBLE_EQ(b.l, 4.0);
}

TEST(StaticMap, AVoxelIsStaticOnceOccupiedOverTheSpanWithoutAGap) {
  undistort::StaticMapOptions o;   // 0.5 m voxels, forgotten after 0.5 s unseen
  o.min_span_s = 1.0;              // static after 1 s
  o.min_points = 2;
  undistort::StaticMap map(o);
  const std::vector<Vec3> pole = {Vec3(10.1, 2.1, 1.1), Vec3(10.2, 2.3, 1.4)};   // one voxel
  EXPECT_EQ(map.StaticShare({pole[0]}, 0.0), -1);                                // too few returns
  for (double t : {0.0, 0.4, 0.8}) map.Add(pole, t);
  EXPECT_EQ(map.StaticShare(pole, 0.9), 0.0);   // occupied over 0.8 s only
  map.Add(pole, 1.2);
  EXPECT_EQ(map.StaticShare(pole, 1.3), 1.0);   // over 1.2 s, last seen 0.1 s ago
  EXPECT_EQ(map.StaticShare(pole, 1.8), 0.0);   // unseen for 0.6 s: forgotten
  // Half the query in the static voxel, half in an empty one.
  EXPECT_EQ(map.StaticShare({pole[0], Vec3(10.1, 2.6, 1.1)}, 1.3), 0.5);
  // After a gap longer than forget_s the span starts afresh.
  map.Add(pole, 1.8);   // 0.6 s after 1.2: afresh
  map.Add(pole, 2.2);
  map.Add(pole, 2.6);
  EXPECT_EQ(map.StaticShare(pole, 2.7), 0.0);   // occupied since 1.8 s: 0.8 s
  map.Add(pole, 2.9);
  EXPECT_EQ(map.StaticShare(pole, 3.0), 1.0);
  // Pruning drops what is forgotten and what is out of range.
  map.Add({Vec3(200, 0, 1)}, 2.9);
  EXPECT_EQ(map.voxel_count(), 2u);
  map.Prune(Vec3::Zero(), 3.0);
  EXPECT_EQ(map.voxel_count(), 1u);   // the one 200 m off: beyond keep_range_m
  map.Prune(Vec3::Zero(), 3.5);
  EXPECT_EQ(map.voxel_count(), 0u);
}

TEST(StaticMap, AMovingObjectKeepsTheShareItsOwnLengthCovers) {
  // An object L long at speed v, its returns every 5 cm along it every 0.1 s: after more than
  // min_span, the share of its returns in voxels it has occupied that long is (L − v·min_span)/L,
  // to within a voxel of its length at each end.
  undistort::StaticMapOptions o;
  for (double L : {4.5, 10.0})
    for (double v : {0.3, 1.5, 3.0}) {
      undistort::StaticMap map(o);
      const auto returns = [&](double t) {
        std::vector<Vec3> p;
        for (double x = 0; x <= L; x += 0.05) p.emplace_back(20 + v * t + x, 0.25, 1.25);
        return p;
      };
      double share = 0;
      for (int k = 0; k <= 20; ++k) {
        const double t = 0.1 * k;
        share = map.StaticShare(returns(t), t);
        map.Add(returns(t), t);
      }
      const double expected = std::max(0.0, (L - v * o.min_span_s) / L);
      EXPECT_NEAR(share, expected, 2 * o.voxel_m / L) << L << " m at " << v << " m/s";
    }
}

TEST(StaticMap, AMovingObjectsVoxelsAreStaticOnlyToItself) {
  undistort::StaticMapOptions o;
  o.min_span_s = 1.0;
  o.min_points = 1;
  undistort::StaticMap map(o);
  const std::vector<Vec3> p = {Vec3(5.1, 5.1, 1.1)};
  for (double t : {0.0, 0.5, 1.0}) map.Add(p, t, 7, true);   // track 7, reported moving
  EXPECT_EQ(map.StaticShare(p, 1.1, 7), 1.0);   // a falsely claimed static object still stands where it stood
  EXPECT_EQ(map.StaticShare(p, 1.1, 8), 0.0);   // the next car in its trail does not
  map.Add(p, 1.1, 8, false);                   // another occupant starts the span afresh
  EXPECT_EQ(map.StaticShare(p, 1.2, 7), 0.0);
  // Occupants not reported moving share a span.
  undistort::StaticMap still(o);
  still.Add(p, 0.0, 1, false);
  still.Add(p, 0.4, 2, false);
  still.Add(p, 0.8, 1, false);
  still.Add(p, 1.0, 2, false);
  EXPECT_EQ(still.StaticShare(p, 1.1, 3), 1.0);
}

TEST(StaticMap, VoxelsAcrossZeroSpansOfWholeFramesAndOthersPresent) {
  undistort::StaticMapOptions o;   // 0.5 m voxels, 0.7 s
  o.min_points = 1;
  // Voxels either side of 0 are different, two points in [−0.5, 0) the same.
  undistort::StaticMap map(o);
  for (int k = 0; k <= 7; ++k) map.Add({Vec3(-0.1, -0.1, 1.1)}, 0.1 * k);
  EXPECT_EQ(map.StaticShare({Vec3(-0.4, -0.4, 1.4)}, 0.8), 1.0);
  EXPECT_EQ(map.StaticShare({Vec3(0.1, -0.1, 1.1)}, 0.8), 0.0);
  EXPECT_EQ(map.StaticShare({Vec3(-0.1, 0.1, 1.1)}, 0.8), 0.0);
  // Seven frames at 10 Hz are 0.7 s whatever the clock's rounding: times summed frame by frame.
  for (double t0 : {0.0, 0.1, 0.3, 1.7, 1234.5}) {
    undistort::StaticMap m(o);
    double t = t0;
    for (int k = 0; k <= 7; ++k, t += 0.1) m.Add({Vec3(5.1, 5.1, 1.1)}, t);
    EXPECT_EQ(m.StaticShare({Vec3(5.1, 5.1, 1.1)}, t), 1.0) << t0;
  }
  // A voxel last occupied by an object still present is not static to another (a pedestrian
  // passing a parked car); once that object is gone, it is.
  undistort::StaticMap street(o);
  for (int k = 0; k <= 7; ++k) street.Add({Vec3(8.1, 2.1, 1.1)}, 0.1 * k, 5, false);
  EXPECT_EQ(street.StaticShare({Vec3(8.2, 2.2, 1.2)}, 0.8, 9, {5, 9}), 0.0);
  EXPECT_EQ(street.StaticShare({Vec3(8.2, 2.2, 1.2)}, 0.8, 9, {9}), 1.0);
  EXPECT_EQ(street.StaticShare({Vec3(8.2, 2.2, 1.2)}, 0.8, 5, {5, 9}), 1.0);
}

TEST(MovingClaim, ASpeedIsFastEnoughWhenItsLowerBoundIsAndItIsSignificant) {
  undistort::UndistortOptions o;   // 0.5 m/s, 1 σ below, χ²₂ 9.21
  ASSERT_EQ(o.moving_speed_mps, 0.5);
  ASSERT_EQ(o.moving_speed_margin_sigma, 1.0);
  // Along x with σ_x 0.1: 0.61 − 0.1 ≥ 0.5, 0.59 − 0.1 < 0.5; significance 0.6² / 0.01 = 36.
  const Eigen::Matrix2d P = Eigen::Vector2d(0.01, 0.04).asDiagonal();
  EXPECT_TRUE(undistort::FastEnough({0.61, 0}, P, o));
  EXPECT_FALSE(undistort::FastEnough({0.59, 0}, P, o));
  // Along y the speed's σ is 0.2: 0.71 passes, 0.69 does not (σ across the motion does not count).
  EXPECT_TRUE(undistort::FastEnough({0, 0.71}, P, o));
  EXPECT_FALSE(undistort::FastEnough({0, 0.69}, P, o));
  // At 45° σ² = (0.01 + 0.04) / 2: |v| = 0.7 needs 0.5 + 0.158.
  const double d = std::sqrt(0.5);
  EXPECT_TRUE(undistort::FastEnough({0.66 * d, 0.66 * d}, P, o));
  EXPECT_FALSE(undistort::FastEnough({0.65 * d, 0.65 * d}, P, o));
  // Fast but not significant: 3 m/s at σ 1, 9 < 9.21.
  EXPECT_FALSE(undistort::FastEnough({3, 0}, Eigen::Matrix2d::Identity(), o));
  EXPECT_TRUE(undistort::FastEnough({3.04, 0}, Eigen::Matrix2d::Identity(), o));
  // Without the margin the point estimate alone is compared.
  o.moving_speed_margin_sigma = 0;
  EXPECT_TRUE(undistort::FastEnough({0.51, 0}, P, o));
  EXPECT_FALSE(undistort::FastEnough({0, 0}, P, o));
}

TEST(StaticMap, AClaimIsStaticBeyondTheShareItsOwnMotionLeaves) {
  undistort::StaticMapOptions o;   // margin 0.2, at most 0.95
  o.min_span_s = 1.0;
  EXPECT_DOUBLE_EQ(undistort::StaticShareIfMoving(4.5, 2.25, o), 0.5);   // moves half its length in 1 s
  EXPECT_DOUBLE_EQ(undistort::StaticShareIfMoving(4.5, 9, o), 0.0);
  EXPECT_FALSE(undistort::StandsStill(0.69, 4.5, 2.25, o));
  EXPECT_TRUE(undistort::StandsStill(0.71, 4.5, 2.25, o));
  EXPECT_TRUE(undistort::StandsStill(0.21, 4.5, 9, o));            // a fast claim: 0.2 suffices
  EXPECT_FALSE(undistort::StandsStill(0.94, 4.5, 0.5, o));         // a slow one: 0.889 + 0.2, at most 0.95
  EXPECT_TRUE(undistort::StandsStill(0.95, 4.5, 0.5, o));
  EXPECT_FALSE(undistort::StandsStill(-1, 4.5, 9, o));             // no evidence
}

TEST(Crispness, KernelAndHandCases) {
  // G(0) = (4π σ²)^(-3/2) / 300 with σ = 0.05: (0.0314159)^(-1.5) / 300 = 0.59873.
  EXPECT_NEAR(eval::CrispnessKernel(0.0), std::pow(4 * std::numbers::pi * 0.0025, -1.5) / 300, 1e-12);
  EXPECT_NEAR(eval::CrispnessKernel(0.0), 0.5987, 1e-3);
  EXPECT_NEAR(eval::CrispnessKernel(0.1) / eval::CrispnessKernel(0.0), std::exp(-1.0), 1e-12);
  std::vector<Vec3> a;
  for (int i = 0; i < 20; ++i) a.push_back(Vec3(0.3 * i, 0, 0));
  std::vector<Vec3> b = a;
  for (Vec3& p : b) p.y() += 0.1;  // every nearest neighbour 0.1 m away
  // Two identical clouds: every term is G(0).
  EXPECT_NEAR(eval::Crispness({a, a}), eval::CrispnessKernel(0.0), 1e-12);
  // Shifted: the two self-pairs give G(0), the two cross pairs G(0.1).
  EXPECT_NEAR(eval::Crispness({a, b}), 0.5 * (eval::CrispnessKernel(0) + eval::CrispnessKernel(0.1)), 1e-12);
  EXPECT_NEAR(eval::Chamfer(a, b), 0.1, 1e-12);
}

TEST(Extract, TheLocalGroundDecidesWhatIsTooLowNotTheBoxBottom) {
  // A 4×2 m box whose bottom the detector put 0.10 m too high (z = 0.10); the road is at z = 0.
  // Ground returns ring the box; the object's returns start 6 cm above the road (a sill).
  PointCloud c;
  for (int i = 0; i < 40; ++i) {
    const double a = 2 * std::numbers::pi * i / 40;
    c.push_back(Vec3(10 + 3.5 * std::cos(a), 2.2 * std::sin(a), 0.0), 0, 0.0, 0);   // the ring of road
  }
  const int first_object = static_cast<int>(c.size());
  for (double z : {0.06, 0.08, 0.3, 1.0}) c.push_back(Vec3(10.5, 0.2, z), 0, 0.05, 0);
  c.push_back(Vec3(10.2, -0.3, 0.01), 0, 0.05, 0);   // road seen under the margin: ground
  detect::ObjectQuery q;
  q.box.bottom_center = Vec3(10, 0, 0.10);
  q.box.l = 4;
  q.box.w = 2;
  q.box.h = 1.5;
  q.velocity = Vec3::Zero();
  detect::ExtractOptions o;   // clearance 0.05 m above the local ground
  const auto idx = detect::ExtractObjectPoints(c, 0.0, Vec3::Zero(), {q}, o);
  ASSERT_EQ(idx.size(), 1u);
  // Against the box bottom (0.10 + 0.05) the sill returns at 0.06 and 0.08 would have been lost.
  EXPECT_EQ(idx[0], (std::vector<int>{first_object, first_object + 1, first_object + 2, first_object + 3}));
  // Without enough ground around, the box bottom stands in for the ground.
  PointCloud lone;
  for (int k = first_object; k < static_cast<int>(c.size()); ++k) lone.push_back(c.xyz[k], 0, 0.05, 0);
  const auto idx2 = detect::ExtractObjectPoints(lone, 0.0, Vec3::Zero(), {q}, o);
  EXPECT_EQ(idx2[0], (std::vector<int>{2, 3}));
}

TEST(Extract, TheTrackBoxRescuesAFaceTheDetectionMissedAndLowReturnsUnderTheObjectAreClaimed) {
  // A 4 m × 2 m car, length along y, its near side at x = 9 (sensor at the origin), seen as a
  // 5 × 5 grid of returns on that side (z 0.3 … 1.1) and a row of 5 tyre/sill returns at z = 0.02.
  // The road is at z = 0 all around. The detection is 0.40 m too far (centre x = 10.4): its box
  // grown by the 0.25 m margin starts at x = 9.15 and misses the whole side; the track's
  // predicted box (centre x = 10.0) holds it.
  PointCloud c;
  for (int i = 0; i < 48; ++i) {
    const double a = 2 * std::numbers::pi * i / 48;
    c.push_back(Vec3(10 + 3.6 * std::cos(a), 3.2 * std::sin(a), 0.0), 0, 0.0, 0);   // road ring
  }
  const int side = static_cast<int>(c.size());
  for (int iy = 0; iy < 5; ++iy)
    for (int iz = 0; iz < 5; ++iz) c.push_back(Vec3(9.0, -1.6 + 0.8 * iy, 0.3 + 0.2 * iz), 0, 0.05, 0);
  const int low = static_cast<int>(c.size());
  for (int iy = 0; iy < 5; ++iy) c.push_back(Vec3(9.01, -1.6 + 0.8 * iy, 0.02), 0, 0.05, 0);
  const int road_in_front = static_cast<int>(c.size());
  c.push_back(Vec3(8.8, 0.0, 0.01), 0, 0.05, 0);   // road 0.2 m in front of the side: not the car
  // A tyre 0.3 m behind the near side, seen from the sensor: beyond the visible face the body
  // shadows the road up to the far side, so a return down there is the car's.
  const int tyre = static_cast<int>(c.size());
  c.push_back(Vec3(9.3, 0.4, 0.02), 0, 0.05, 0);
  detect::ObjectQuery q;
  q.box.bottom_center = Vec3(10.4, 0, 0);
  q.box.yaw = std::numbers::pi / 2;
  q.box.l = 4;
  q.box.w = 2;
  q.box.h = 1.5;
  q.velocity = Vec3::Zero();
  detect::ExtractOptions o;
  o.claim_low_points = false;
  EXPECT_TRUE(detect::ExtractObjectPoints(c, 0.0, Vec3::Zero(), {q}, o)[0].empty());
  // A guess from two boxes only (a track's second sighting) keeps the wide margin of a new
  // object (1.0 m): the side 1.4 m from the centre is then inside 10.4 − 1 − 1.0.
  q.velocity_rough = true;
  EXPECT_EQ(detect::ExtractObjectPoints(c, 0.0, Vec3::Zero(), {q}, o)[0].size(), 25u);
  q.velocity_rough = false;
  Box3 predicted = q.box;
  predicted.bottom_center.x() = 10.0;
  q.track_box = predicted;
  std::vector<int> want_side;
  for (int i = side; i < low; ++i) want_side.push_back(i);
  EXPECT_EQ(detect::ExtractObjectPoints(c, 0.0, Vec3::Zero(), {q}, o)[0], want_side);
  // The low returns lie within the span of the side's own returns (grown by 5 cm, and reaching
  // the far side behind the face): claimed, apart from the shape points when asked; the road in
  // front is outside the span: not.
  o.claim_low_points = true;
  std::vector<std::vector<int>> low_points;
  EXPECT_EQ(detect::ExtractObjectPoints(c, 0.0, Vec3::Zero(), {q}, o, &low_points)[0], want_side);
  ASSERT_EQ(low_points.size(), 1u);
  EXPECT_EQ(low_points[0], (std::vector<int>{low, low + 1, low + 2, low + 3, low + 4, tyre}));
  const auto merged = detect::ExtractObjectPoints(c, 0.0, Vec3::Zero(), {q}, o)[0];
  EXPECT_EQ(merged.size(), want_side.size() + 6);
  EXPECT_EQ(std::count(merged.begin(), merged.end(), road_in_front), 0);
}

TEST(Ego, PoseSmoothingKeepsSmoothMotionAndRemovesSampleNoise) {
  // 200 Hz along x(t) = 5t + t² with yaw(t) = 0.3t: a quadratic the local fit reproduces exactly.
  // Alternating ±1 cm / ±0.02° on every other sample is what it must remove: a quadratic fit over
  // n samples with an alternating ±e passes less than e·3/n of it (n = 41 in 0.2 s here).
  std::vector<StampedPose> clean, noisy;
  for (int i = 0; i <= 200; ++i) {
    const double t = 0.005 * i, sgn = i % 2 ? 1.0 : -1.0;
    const Iso3 T = MakePose(Vec3(5 * t + t * t, 0, 0), Eigen::AngleAxisd(0.3 * t, Vec3::UnitZ()).toRotationMatrix());
    clean.push_back({t, T});
    noisy.push_back({t, MakePose(T.translation() + Vec3(0, 0.01 * sgn, 0),
                                 T.linear() * Eigen::AngleAxisd(sgn * 0.02 * kDegToRad, Vec3::UnitX()).toRotationMatrix())});
  }
  const PoseStream exact = ego::SmoothPoses(PoseStream(clean), 0.2);
  const PoseStream smoothed = ego::SmoothPoses(PoseStream(noisy), 0.2);
  for (int i = 20; i <= 180; i += 7) {
    const double t = 0.005 * i;
    EXPECT_LT((exact.At(t).translation() - clean[i].T.translation()).norm(), 1e-9);
    EXPECT_LT((smoothed.At(t).translation() - clean[i].T.translation()).norm(), 0.01 * 3 / 41.0);
    const double angle = Eigen::AngleAxisd(smoothed.At(t).linear().transpose() * clean[i].T.linear()).angle();
    EXPECT_LT(angle, 0.02 * kDegToRad * 3 / 41.0);
  }
  // A pose per frame (10 Hz) has too few samples in 0.2 s: left as it is.
  std::vector<StampedPose> sparse;
  for (int i = 0; i < 10; ++i) sparse.push_back(noisy[static_cast<size_t>(20 * i)]);
  const PoseStream kept = ego::SmoothPoses(PoseStream(sparse), 0.2);
  for (size_t i = 0; i < sparse.size(); ++i) EXPECT_EQ(kept.samples()[i].T.matrix(), sparse[i].T.matrix());
}

TEST(Extract, BoxCentreIsRefinedAcrossWhenBothSideEdgesAreSeen) {
  // A car (l 4.5, w 1.8, yaw 0) seen from behind: its rear face spans y ∈ [0.3 − 0.9, 0.3 + 0.9]
  // (every 5 cm), but the detector put the box centre at y = 0. Across the length the returns
  // reach both edges: the centre moves to y = 0.3. Along the length they span only the face: kept.
  Box3 box;
  box.bottom_center = Vec3(20, 0, 0);
  box.yaw = 0;
  box.l = 4.5;
  box.w = 1.8;
  box.h = 1.5;
  std::vector<Vec3> pts;
  for (int i = 0; i <= 36; ++i)
    for (double z : {0.4, 0.7, 1.0}) pts.emplace_back(17.75, 0.3 - 0.9 + 0.05 * i, z);
  const detect::BoxRefineOptions o;
  const detect::CentreRefinement r = detect::RefineBoxCentre(box, pts, o);
  EXPECT_NEAR(r.shift.y(), 0.3, 1e-9);  // symmetric quantiles of a symmetric face
  EXPECT_NEAR(r.shift.x(), 0.0, 1e-12);
  EXPECT_EQ(r.sigma_across_m, o.centre_sigma_m);
  EXPECT_LT(r.sigma_along_m, 0);
  // Half the face hidden: the spread (0.9 m) is not the width, nothing is refined.
  std::vector<Vec3> half;
  for (const Vec3& p : pts)
    if (p.y() > 0.3) half.push_back(p);
  const detect::CentreRefinement h = detect::RefineBoxCentre(box, half, o);
  EXPECT_EQ(h.shift, Vec3::Zero());
  EXPECT_LT(h.sigma_across_m, 0);
}

TEST(BoxFit, TheLShapeFitBoxesACarSeenFromItsCornerByItsTwoFaces) {
  // A car's two visible faces from its corner (0, 0): 4.5 m along the heading 20°, 1.8 m across,
  // a return every 5 cm, ±1 cm of noise across each face. The closeness criterion puts the edges
  // on the faces: heading 20° (to the 1° search step), 4.5 × 1.8 m, centre at the corner plus
  // half of each (to the noise). The minimum-area rectangle of the same L ties the faces with
  // the hypotenuse (both areas are 4.5 · 1.8) and need not.
  const double yaw = 20.0 * std::numbers::pi / 180.0;
  const Eigen::Vector2d e1(std::cos(yaw), std::sin(yaw)), e2(-std::sin(yaw), std::cos(yaw));
  std::vector<Eigen::Vector2d> xy;
  int k = 0;
  for (double s = 0; s <= 4.5 + 1e-9; s += 0.05, ++k) xy.push_back(s * e1 + 0.01 * ((k % 3) - 1) * e2);
  for (double s = 0.05; s <= 1.8 + 1e-9; s += 0.05, ++k) xy.push_back(s * e2 + 0.01 * ((k % 3) - 1) * e1);
  const detect::Rectangle r = detect::LShapeRectangle(xy);
  const double dyaw = std::remainder(r.yaw - yaw, std::numbers::pi);
  EXPECT_LT(std::abs(dyaw), 0.5 * std::numbers::pi / 180.0 + 1e-9);
  EXPECT_NEAR(r.length, 4.5, 0.05);
  EXPECT_NEAR(r.width, 1.8, 0.05);
  EXPECT_LT((r.centre - (2.25 * e1 + 0.9 * e2)).norm(), 0.05);
}

TEST(BoxFit, ASmallFootprintOnAMovingTrackIsBoxedAtItsDirectionOfMotion) {
  // Two faces of a person's 0.5 m square footprint turned 30° from the direction of motion (+x),
  // corner c = (10, 0): c + s e1 and c + s e2, s in [0, 0.5], e1 = (cos 30°, sin 30°),
  // e2 = (−sin 30°, cos 30°). Along x the returns span [c.x − 0.25, c.x + 0.433], along y
  // [c.y, c.y + 0.433]: at the heading of motion the box is 0.683 × 0.433 m centred at
  // c + (0.0915, 0.2165). The minimum-area rectangle may be the square, at 30° (mod 90°), or
  // the rectangle along the L's hypotenuse, of the same area.
  const double a = 30.0 * std::numbers::pi / 180.0;
  const Vec3 e1(std::cos(a), std::sin(a), 0), e2(-std::sin(a), std::cos(a), 0), c(10, 0, 0);
  std::vector<Vec3> pts;
  for (int i = 0; i <= 10; ++i)
    for (double z : {0.6, 1.7}) {
      pts.push_back(c + 0.05 * i * e1 + Vec3(0, 0, z));
      pts.push_back(c + 0.05 * i * e2 + Vec3(0, 0, z));
    }
  const detect::GroundModel ground(Eigen::Vector4d(0, 0, 1, 0));
  const detect::ClusterOptions o;
  const auto moving = detect::FootprintBox(pts, ground, 0.05, o, Vec3(1.4, 0, 0));
  ASSERT_TRUE(moving);
  EXPECT_NEAR(moving->box.yaw, 0.0, 1e-12);
  EXPECT_NEAR(moving->box.l, 0.5 * (std::cos(a) + std::sin(a)), 1e-9);
  EXPECT_NEAR(moving->box.w, 0.5 * std::cos(a), 1e-9);
  EXPECT_NEAR(moving->box.bottom_center.x(), 10 + 0.5 * (0.5 * std::cos(a) - 0.5 * std::sin(a)), 1e-9);
  EXPECT_NEAR(moving->box.bottom_center.y(), 0.25 * std::cos(a), 1e-9);
  EXPECT_NEAR(moving->box.h, 1.7, 1e-12);
  // Slower than motion_heading_min_speed_mps, or without a track: the minimum-area rectangle
  // (of an L with equal legs, the square or the one along its hypotenuse: both 0.25 m²).
  std::vector<Eigen::Vector2d> xy;
  for (const Vec3& p : pts) xy.emplace_back(p.x(), p.y());
  const detect::Rectangle r = detect::MinAreaRectangle(xy);
  EXPECT_NEAR(r.length * r.width, 0.25, 1e-3);
  for (const auto& d : {detect::FootprintBox(pts, ground, 0.05, o, Vec3(0.5, 0, 0)), detect::FootprintBox(pts, ground, 0.05, o)}) {
    ASSERT_TRUE(d);
    EXPECT_NEAR(d->box.yaw, WrapAngle(r.yaw), 1e-12);
    EXPECT_NEAR(d->box.l, r.length, 1e-12);
  }
  // A car's face met head-on: 1.8 m across its motion (−x), two lines of returns at x = 20 and
  // 20.4. Its rectangle is short enough (1.8 m ≤ 2.6) but wider across the motion than
  // a person or a bicycle (> 1.4 m): it keeps the heading its returns give it.
  std::vector<Vec3> face;
  for (int i = 0; i <= 36; ++i)
    for (double dx : {0.0, 0.4}) face.push_back(Vec3(20 + dx, -0.9 + 0.05 * i, 1.0));
  const auto head_on = detect::FootprintBox(face, ground, 0.05, o, Vec3(-10, 0.5, 0));
  ASSERT_TRUE(head_on);
  EXPECT_NEAR(std::remainder(head_on->box.yaw - 0.5 * std::numbers::pi, std::numbers::pi), 0.0, 1e-3);
  EXPECT_NEAR(head_on->box.l, 1.8, 1e-3);
  EXPECT_NEAR(head_on->box.w, 0.4, 1e-3);
  // A car's footprint (longer than motion_heading_max_length_m) keeps its faces' heading.
  std::vector<Vec3> car;
  for (int i = 0; i <= 90; ++i) car.push_back(c + 0.05 * i * e1 + Vec3(0, 0, 1.2));
  for (int i = 1; i <= 36; ++i) car.push_back(c + 0.05 * i * e2 + Vec3(0, 0, 1.2));
  const auto boxed = detect::FootprintBox(car, ground, 0.05, o, Vec3(8, 0, 0));
  ASSERT_TRUE(boxed);
  EXPECT_NEAR(std::remainder(boxed->box.yaw - a, std::numbers::pi), 0.0, 1e-3);
  EXPECT_NEAR(boxed->box.l, 4.5, 1e-3);
}
