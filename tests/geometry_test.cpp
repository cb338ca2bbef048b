#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "common/error.hpp"
#include "geometry/box.hpp"
#include "geometry/pose_stream.hpp"
#include "geometry/so3.hpp"

using namespace lidvel;

namespace {
Mat3 Rz(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }
}  // namespace

TEST(So3, ExpLogRoundTripAndRodrigues) {
  const Vec3 w(0.3, -0.2, 0.9);
  const Mat3 R = ExpSO3(w);
  EXPECT_TRUE(R.isApprox(Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix(), 1e-12));
  EXPECT_TRUE(LogSO3(R).isApprox(w, 1e-12));
  // Near pi and near zero.
  const Vec3 w_pi = (std::numbers::pi - 1e-9) * Vec3(1, 2, 2).normalized();
  EXPECT_LT((LogSO3(ExpSO3(w_pi)) - w_pi).norm(), 1e-6);
  EXPECT_LT((LogSO3(ExpSO3(Vec3(1e-10, 0, 0))) - Vec3(1e-10, 0, 0)).norm(), 1e-18);
}

TEST(So3, SlerpFollowsAnalyticRotation) {
  // Rz(10°) to Rz(50°): a quarter of the way is Rz(20°), exactly.
  const Mat3 R = Slerp(Rz(10 * kDegToRad), Rz(50 * kDegToRad), 0.25);
  EXPECT_TRUE(R.isApprox(Rz(20 * kDegToRad), 1e-12));
  // A rotation about a tilted axis: constant angular rate along that axis.
  const Vec3 axis = Vec3(1, 1, 0).normalized();
  const Mat3 Ra = Eigen::AngleAxisd(0.2, axis).toRotationMatrix();
  const Mat3 Rb = Eigen::AngleAxisd(1.0, axis).toRotationMatrix();
  EXPECT_TRUE(Slerp(Ra, Rb, 0.5).isApprox(Eigen::AngleAxisd(0.6, axis).toRotationMatrix(), 1e-12));
}

TEST(So3, RpyConventionAndCameraMount) {
  // R = Rz(yaw) Ry(pitch) Rx(roll).
  const Mat3 R = RotationFromRpyDeg(10, 20, 30);
  const Mat3 expected = Rz(30 * kDegToRad) * Eigen::AngleAxisd(20 * kDegToRad, Vec3::UnitY()).toRotationMatrix() *
                        Eigen::AngleAxisd(10 * kDegToRad, Vec3::UnitX()).toRotationMatrix();
  EXPECT_TRUE(R.isApprox(expected, 1e-12));
  // The mount [-90, 0, -90] makes the optical z look along vehicle x, optical x to the right (-y),
  // optical y down (-z).
  const Mat3 Rc = RotationFromRpyDeg(-90, 0, -90);
  EXPECT_TRUE((Rc * Vec3::UnitZ()).isApprox(Vec3::UnitX(), 1e-12));
  EXPECT_TRUE((Rc * Vec3::UnitX()).isApprox(-Vec3::UnitY(), 1e-12));
  EXPECT_TRUE((Rc * Vec3::UnitY()).isApprox(-Vec3::UnitZ(), 1e-12));
}

TEST(PoseStream, InterpolatesAndRefusesToExtrapolate) {
  std::vector<StampedPose> s;
  for (int i = 0; i <= 4; ++i)
    s.push_back({0.1 * i, MakePose(Vec3(2.0 * i, 0, 0), Rz(0.4 * i))});  // 20 m/s, 4 rad/s
  const PoseStream stream(s);
  const Iso3 T = stream.At(0.125);
  EXPECT_NEAR(T.translation().x(), 2.5, 1e-12);
  EXPECT_NEAR(YawOf(T.linear()), 0.5, 1e-12);
  EXPECT_THROW(stream.At(-0.01), RangeError);
  EXPECT_THROW(stream.At(0.41), RangeError);
  EXPECT_NO_THROW(stream.At(0.4));
  std::vector<StampedPose> unordered = {{0.2, Iso3::Identity()}, {0.1, Iso3::Identity()}};
  EXPECT_THROW(PoseStream{unordered}, RangeError);
}

TEST(Box, IouOfHandSolvedCases) {
  Box3 a;
  a.l = 4;
  a.w = 2;
  a.h = 1.5;
  EXPECT_NEAR(Iou3d(a, a), 1.0, 1e-12);
  Box3 b = a;
  b.bottom_center.x() = 2;  // half overlap along x: 4 / (8 + 8 - 4) = 1/3
  EXPECT_NEAR(IouBev(a, b), 1.0 / 3.0, 1e-9);
  EXPECT_NEAR(Iou3d(a, b), 1.0 / 3.0, 1e-9);
  b.bottom_center.z() = 0.75;  // and half in height: 4 m² * 0.75 m / (12 + 12 - 3) m³
  EXPECT_NEAR(Iou3d(a, b), 3.0 / 21.0, 1e-9);
  Box3 sq;
  sq.l = sq.w = 2;
  sq.h = 1;
  Box3 sq45 = sq;
  sq45.yaw = std::numbers::pi / 4;  // square vs rotated square: overlap is a regular octagon
  const double octagon = 8 * (std::sqrt(2.0) - 1);
  EXPECT_NEAR(IouBev(sq, sq45), octagon / (8 - octagon), 1e-6);
  b.bottom_center.x() = 10;
  EXPECT_EQ(Iou3d(a, b), 0.0);
}

TEST(Box, ContainsUsesTheBoxFrame) {
  Box3 b;
  b.bottom_center = Vec3(10, 5, 0);
  b.yaw = std::numbers::pi / 2;
  b.l = 4;
  b.w = 2;
  b.h = 1.5;
  EXPECT_TRUE(b.Contains(Vec3(10, 6.9, 1)));   // along the length (world y)
  EXPECT_FALSE(b.Contains(Vec3(11.5, 5, 1)));  // across the width
  EXPECT_TRUE(b.Contains(Vec3(11.5, 5, 1), 0.6));
  const auto c = b.Corners();
  EXPECT_TRUE(c[0].isApprox(Vec3(9, 7, 0), 1e-12));
  EXPECT_TRUE((c[4] - c[0]).isApprox(Vec3(0, 0, 1.5), 1e-12));
}

TEST(So3, PoseFromRowMajorRefusesAMirror) {
  // A z-flip: the nearest orthonormal matrix has determinant −1; negating it (as before) gave
  // diag(−1, −1, 1), a 180° yaw nobody wrote.
  const double flip[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, -1, 1.8, 0, 0, 0, 1};
  EXPECT_THROW(PoseFromRowMajor(flip), std::invalid_argument);
  // Printed decimals of a true rotation are still accepted, re-orthonormalised.
  const double c = std::cos(0.3), s = std::sin(0.3);
  const double yaw[16] = {c + 1e-9, -s, 0, 1, s, c, 0, 2, 0, 0, 1, 3, 0, 0, 0, 1};
  const Iso3 T = PoseFromRowMajor(yaw);
  EXPECT_NEAR((T.linear().transpose() * T.linear() - Mat3::Identity()).norm(), 0, 1e-12);
  EXPECT_NEAR(T.linear()(1, 0), s, 1e-8);
}

TEST(Box, TransformedCarriesTheCentreAndTurnsTheHeading) {
  // A quarter turn about z, then (1, 2, 0.5): (1, 0, 0) → (0, 1, 0) + (1, 2, 0.5) = (1, 3, 0.5).
  Iso3 T = Iso3::Identity();
  T.linear() = Eigen::AngleAxisd(0.5 * M_PI, Vec3::UnitZ()).toRotationMatrix();
  T.translation() = Vec3(1, 2, 0.5);
  Box3 b;
  b.bottom_center = Vec3(1, 0, 0);
  b.yaw = 3.0, b.l = 4.5, b.w = 1.8, b.h = 1.5;
  const Box3 t = Transformed(T, b);
  EXPECT_NEAR((t.bottom_center - Vec3(1, 3, 0.5)).norm(), 0, 1e-12);
  EXPECT_NEAR(t.yaw, 3.0 + 0.5 * M_PI - 2 * M_PI, 1e-12);   // wrapped to (−π, π]
  EXPECT_DOUBLE_EQ(t.l, 4.5);
  EXPECT_DOUBLE_EQ(t.w, 1.8);
  EXPECT_DOUBLE_EQ(t.h, 1.5);
}
