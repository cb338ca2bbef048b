#pragma once
// The `file` detector: 3D boxes read from disk, one YAML per frame in the published dataset's
// detection_3d layout (SPEC §8): `ob_num`, then `obK: {class, confidence, points: [24 numbers]}`,
// the 8 corners in the lidar frame — edges 0-1-2-3 and 4-5-6-7 the two faces, corner i joined to
// i+4. The parsing is in io/; this is the conversion to the pipeline's boxes.
#include <array>
#include <map>
#include <vector>

#include "detect/detector.hpp"
#include "geometry/pose_stream.hpp"

namespace lidvel::detect {

struct CornerBox {
  std::string cls;
  double score = 1.0;
  std::array<Vec3, 8> corners;   // lidar frame
};

// The yaw-rotated box (world frame) of 8 corners: the face pairs give the vertical axis, the
// longer of the two horizontal edges the heading.
Box3 BoxFromCorners(const std::array<Vec3, 8>& corners_world);

class FileDetector final : public Detector {
 public:
  // frame index → that frame's boxes; T_W_L(t) from the poses and the extrinsic.
  FileDetector(std::map<int, std::vector<CornerBox>> boxes, const PoseStream* poses, Iso3 T_B_L)
      : boxes_(std::move(boxes)), poses_(poses), T_B_L_(T_B_L) {}
  std::vector<Detection> Detect(const FrameContext& frame) override;
  std::string name() const override { return "file"; }

 private:
  std::map<int, std::vector<CornerBox>> boxes_;
  const PoseStream* poses_;
  Iso3 T_B_L_;
};

}  // namespace lidvel::detect
