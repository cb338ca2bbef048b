#pragma once
// Object detection (SPEC §3.2, §5): every detector turns one ego-undistorted frame into boxes.
#include <limits>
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
  Iso3 T_W_C = Iso3::Identity();              // camera pose at the image time
  double t_image = std::numeric_limits<double>::quiet_NaN();   // the image's time (absolute, as t0); NaN: unknown
  // The tracks' motion predicted to mid-frame: a box centre and its velocity. A detector
  // that joins the image to 3D boxes moves each box to the image's time with the velocity of the
  // track it lies on (a box describes mid-frame, the image its own instant).
  struct PredictedMotion {
    Vec3 centre;
    Vec3 velocity;
    double radius_m;   // how far from the centre a detection still belongs to it
  };
  std::vector<PredictedMotion> predicted;
};

// The predicted track nearest to `centre` within its radius (an index into frame.predicted), or −1.
int NearestPredicted(const FrameContext& frame, const Vec3& centre);
// The velocity of the predicted track nearest to `centre` within its radius; zero without one.
Vec3 PredictedVelocityAt(const FrameContext& frame, const Vec3& centre);
// `box`, describing time `t`, moved to the image's time with that velocity (unmoved when the
// image's time is unknown).
Box3 AtImageTime(const FrameContext& frame, const Box3& box, double t);

class Detector {
 public:
  virtual ~Detector() = default;
  virtual std::vector<Detection> Detect(const FrameContext& frame) = 0;
  virtual std::string name() const = 0;
};

}  // namespace lidvel::detect
