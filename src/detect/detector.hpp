#pragma once
// Object detection (SPEC §3.2, §5): every detector turns one ego-undistorted frame into boxes.
#include <memory>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "detect/detection2d.hpp"
#include "geometry/box.hpp"
#include "geometry/point_cloud.hpp"

namespace lidvel::detect {

struct Detection {
  Box3 box;                 // world frame, at time `t`
  double t = 0;             // the instant the box describes (a detector on a smeared frame: mid-frame)
  std::string cls = "car";
  double score = 1.0;
  double center_sigma_m = -1;  // this box's centre noise when the detector knows it (> 0)
  double center_sigma_along_m = -1;  // ... and along its length, when larger
  bool fitted_to_points = false;     // the box is already the extent of this frame's returns (no centre refinement)
  std::optional<Box2D> roi;  // the object's 2D detection in this frame's image, when associated
};

struct FrameContext {
  int frame = 0;
  double t0 = 0, t1 = 0;
  const PointCloud* points_world = nullptr;   // ego-undistorted, t relative to t0
  Vec3 sensor_world = Vec3::Zero();           // lidar position at t0
  const cv::Mat* image = nullptr;             // may be null or empty
  const CameraIntrinsics* camera = nullptr;   // null without a camera
  Iso3 T_W_C = Iso3::Identity();              // camera pose at the image time (t0)
};

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::vector<Detection> Detect(const FrameContext& frame) = 0;
  virtual std::string name() const = 0;
};

}  // namespace lidvel::detect
