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

using lidvel::Detection;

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
