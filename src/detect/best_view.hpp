#pragma once
// A track's size from its best views, and each partial view placed by its visible faces (issue 18).
// A box fitted to an object's returns spans only the part the sensor sees: a car met head-on is a
// box as deep as its bonnet, one seen from the side as wide as its flank. Its centre wanders as
// the view changes, and the tracker reads that as velocity. A car does not change size: the track
// keeps the size of its fullest views, and each view's box is grown to it away from the sensor —
// the faces the sensor sees stay where the returns put them (a face that is an occluder's shadow,
// or seen only at its top, is not one of them: detect/occlusion.hpp).
#include <deque>

#include "geometry/box.hpp"
#include "geometry/detection.hpp"

namespace lidvel::detect {

struct BestViewOptions {
  bool enabled = true;
  int views = 10;          // the size is the second largest extent of the last this many views ...
  int min_views = 2;       // ... (the largest below three), once the track has this many
  double min_speed_mps = 1.0;   // the track's direction of motion is its heading from this speed on
  // A vehicle seen end-on shows one face, as wide and tall as the vehicle and a few decimetres
  // deep. A moving view at least vehicle_min_width_m wide (across its motion) and
  // vehicle_min_height_m tall is taken as a vehicle and given at least vehicle_min_length_m along
  // its motion, away from the sensor. The defaults are a small passenger car's (KITTI's mean car is
  // 3.9 × 1.6 × 1.5 m, nuScenes' 4.6 × 2.0 × 1.7 m): bicycles and people are narrower. 0: off.
  double vehicle_min_length_m = 3.8;
  double vehicle_min_width_m = 1.4;
  double vehicle_min_height_m = 1.0;
  // A box fitted to a partial view wanders along its length as the view changes
  // (cluster.center_sigma_along_m); placed by its visible faces and grown to the track's extents,
  // it does not: its centre is then as certain along as across (cluster.center_sigma_m).
  bool trust_placed_centre = true;
};


// A track's last views' extents, aligned to its heading.
struct ViewSizes {
  std::deque<double> length, width;
  void Add(double l, double w, int keep);
  // The robust largest: the second largest extent once three views are kept, else the largest.
  double Length() const;
  double Width() const;
};

// The extents a track's view is grown to: its fullest views', and at least a vehicle's length
// when the view is as wide and as tall as a vehicle (BestViewOptions::vehicle_*).
struct Extents {
  double length = 0, width = 0;
};
Extents GrownExtents(const ViewSizes& views, double height, const BestViewOptions& options);

// `box` turned by a multiple of 90° (its length and width swapped on odd turns) to the heading
// nearest `track_yaw`: a footprint rectangle's heading is ambiguous, the track's is not.
Box3 AlignedToHeading(const Box3& box, double track_yaw);

// `box` (aligned) grown to `length` × `width` where it is smaller. Along each axis the face
// towards `sensor` stays and the centre moves away from the sensor by half the growth — unless
// `hidden` says that face is hidden (an occluder's shadow, or seen only at its top) and the far one
// is not: then the far face stays.
// With both hidden the view says nothing of which end is missing: it grows both ways alike (its
// centre stays), and `anchored` is false — the centre along that axis is no better than the view's.
struct Placement {
  Box3 box;
  bool anchored = true;
  Vec3 kept_face_length = Vec3::Zero();   // see Detection::kept_face_length
  Vec3 kept_face_width = Vec3::Zero();
};
Placement PlaceByVisibleFaces(const Box3& box, double length, double width, const Vec3& sensor,
                              const HiddenFaces& hidden = {});

// A detection's (aligned) box placed by its visible faces (its hidden_faces) at the extents `e`;
// with options.trust_placed_centre and an anchored placement its centre is then as certain along
// its length as across it; not anchored (both faces along an axis it grew on hidden: a car seen
// over the roof of the car in front, between its shadow line and its cabin's end), it keeps the
// detector's uncertainty along (measured: widening it further did not help, docs/experiments.md).
void PlaceDetection(Detection& d, const Extents& e, const Vec3& sensor, const BestViewOptions& options);

}  // namespace lidvel::detect
