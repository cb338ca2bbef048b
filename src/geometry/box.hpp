#pragma once
// Oriented 3D boxes standing on their bottom face (yaw about world z), as the detectors, the
// tracker and the ground truth use them. xyz is the centre of the bottom face (SPEC §6).
#include <array>
#include <cmath>

#include "geometry/so3.hpp"

namespace lidvel {

struct Box3 {
  Vec3 bottom_center = Vec3::Zero();
  double yaw = 0;            // heading of the box's length axis
  double l = 0, w = 0, h = 0;

  Vec3 center() const { return bottom_center + Vec3(0, 0, 0.5 * h); }
  // Point in the box's own frame (x along the length, origin at the bottom-face centre).
  Vec3 ToLocal(const Vec3& p_world) const;
  bool Contains(const Vec3& p_world, double margin = 0.0) const;
  std::array<Vec3, 8> Corners() const;  // 0-3 bottom face, 4-7 top face, corner i joins i+4
  double Volume() const { return l * w * h; }
  // Horizontal unit axes: along the length (the heading) and across it (90° to the left).
  Vec3 LengthAxis() const { return Vec3(std::cos(yaw), std::sin(yaw), 0); }
  Vec3 WidthAxis() const { return Vec3(-std::sin(yaw), std::cos(yaw), 0); }
};

// `b` carried by the rigid transform T (its heading turned by T's yaw; boxes stay upright).
Box3 Transformed(const Iso3& T, const Box3& b);

// Intersection over union of two yaw-rotated boxes: polygon overlap of the footprints
// (Boost.Geometry) times the overlap of the height intervals.
double Iou3d(const Box3& a, const Box3& b);
double IouBev(const Box3& a, const Box3& b);

}  // namespace lidvel
