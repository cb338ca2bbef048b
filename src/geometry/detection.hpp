#pragma once
// What a detector reports of one object in one frame: the value types shared by the detectors
// (detect/), which make them, and the tracker (track/), which consumes them, so that neither
// stage depends on the other.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

#include "geometry/box.hpp"

namespace lidvel {

// An image box.
struct Box2D {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;   // pixels, x the image column; x1 < x2, y1 < y2
  std::string cls = "car";
  double score = 1.0;
  double area() const { return std::max(0.0, x2 - x1) * std::max(0.0, y2 - y1); }
};

// Which of a footprint box's four upright faces something nearer hides (detect/occlusion.hpp):
// there the object's outline is the occluder's shadow, not the object's end.
struct HiddenFaces {
  double yaw = 0;     // the box's heading when its faces were tested
  unsigned mask = 0;  // bit k: the face whose outward normal points at bearing yaw + k × 90°
  // The face whose outward normal is nearest `bearing` (rad).
  bool Hidden(double bearing) const {
    const double quarter = 1.5707963267948966;   // π / 2 (this header is also built as C++17)
    const long k = std::lround((bearing - yaw) / quarter);
    return (mask >> static_cast<unsigned>(((k % 4) + 4) % 4)) & 1u;
  }
};

// A 3D detection.
struct Detection {
  Box3 box;                 // world frame, at time `t`
  double t = 0;             // the instant the box describes (a detector on a smeared frame: mid-frame)
  std::string cls = "car";
  double score = 1.0;
  double center_sigma_m = -1;  // this box's centre noise when the detector knows it (> 0)
  double center_sigma_along_m = -1;  // ... and along its length, when larger
  bool fitted_to_points = false;     // the box is already the extent of this frame's returns (no centre refinement)
  bool occluded = false;             // something nearer hides part of it: its outline is partly a shadow's
  HiddenFaces hidden_faces;          // ... and which of its box's faces (none when not tested)
  // A box grown to its track's size (best_view.hpp) kept one face of each grown axis where it was:
  // the unit horizontal vector from the box's centre towards that face, along its length and its
  // width; zero for an axis not grown, or grown both ways alike.
  Vec3 kept_face_length = Vec3::Zero();
  Vec3 kept_face_width = Vec3::Zero();
  std::optional<Box2D> roi;  // the object's 2D detection in this frame's image, when associated
};

}  // namespace lidvel
