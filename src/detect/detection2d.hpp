#pragma once
// 2D detections (SPEC §3.2, §5): image boxes from a file or a network, associated with the 3D
// boxes by the IoU of the 3D box projected into the image (Hungarian assignment). A matched 2D box
// becomes the object's camera ROI; an unmatched one can seed a 3D box from its frustum.
#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "geometry/box.hpp"
#include "geometry/detection.hpp"
#include "geometry/point_cloud.hpp"

namespace lidvel::detect {

struct FrameContext;

using lidvel::Box2D;

double Iou2D(const Box2D& a, const Box2D& b);

// The image rectangle enclosing a world box seen by a camera at T_W_C, clipped to the image;
// nothing when a corner is behind the camera (closer than `min_depth_m`) or the box misses the image.
std::optional<Box2D> ProjectBox(const Box3& box_world, const Iso3& T_W_C, const CameraIntrinsics& K,
                                double min_depth_m = 0.5);

// result[i] = the 2D box matched to projected box i, or -1; pairs below `min_iou` never match.
std::vector<int> AssociateByIou(const std::vector<std::optional<Box2D>>& projected, const std::vector<Box2D>& boxes,
                                double min_iou);

// The common class names of 2D detectors mapped to the pipeline's: person → pedestrian,
// bicycle / motorcycle / rider → cyclist, bus / truck / trailer → truck; others unchanged.
std::string CanonicalClass(const std::string& name);

class Detector2D {
 public:
  virtual ~Detector2D() = default;
  virtual std::vector<Box2D> Detect(const FrameContext& frame) = 0;
  virtual std::string name() const = 0;
};

}  // namespace lidvel::detect
