#pragma once
// A track's size from its best views, and each partial view placed by its visible faces (issue 18).
// A box fitted to an object's returns spans only the part the sensor sees: a car met head-on is a
// box as deep as its bonnet, one seen from the side as wide as its flank. Its centre wanders as
// the view changes, and the tracker reads that as velocity. A car does not change size: the track
// keeps the size of its fullest views, and each view's box is grown to it away from the sensor —
// the faces the sensor sees stay where the returns put them.
#include <deque>

#include "geometry/box.hpp"

namespace lidvel::detect {

struct BestViewOptions {
  bool enabled = true;
  int views = 10;          // the size is the second largest extent of the last this many views ...
  int min_views = 2;       // ... (the largest below three), once the track has this many
  double min_speed_mps = 1.0;   // the track's direction of motion is its heading from this speed on
};

// A track's last views' extents, aligned to its heading.
struct ViewSizes {
  std::deque<double> length, width;
  void Add(double l, double w, int keep);
  // The robust largest: the second largest extent once three views are kept, else the largest.
  double Length() const;
  double Width() const;
};

// `box` turned by a multiple of 90° (its length and width swapped on odd turns) to the heading
// nearest `track_yaw`: a footprint rectangle's heading is ambiguous, the track's is not.
Box3 AlignedToHeading(const Box3& box, double track_yaw);

// `box` (aligned) grown to `length` × `width` where it is smaller: along each axis the face
// towards `sensor` stays, the centre moves away from the sensor by half the growth.
Box3 PlaceByVisibleFaces(const Box3& box, double length, double width, const Vec3& sensor);

}  // namespace lidvel::detect
