#pragma once
// Lidar odometry in the spirit of KISS-ICP (Vizzo et al., RA-L 2023): each frame deskewed under
// the predicted motion, registered point-to-plane on a voxel-hash local map with an adaptive
// threshold and a robust kernel, then added to the map. Beyond KISS-ICP: moving objects (the
// tracker's moving boxes, and points the map contradicts) are kept out of registration and map;
// the lidar's gyro, when present, predicts the rotation and shapes the deskew; the first frame
// finds its own motion by registering its later half on its earlier half.
//
// The world frame is the body frame at the first frame's start. The class exposes one verb,
// RegisterFrame(); the poses it returns extend a pose stream frame by frame, so that frame k's
// poses over [t0, t1] exist before the pipeline processes frame k.
#include <optional>
#include <vector>

#include "geometry/point_cloud.hpp"
#include "geometry/pose_stream.hpp"
#include "odometry/frame_motion.hpp"
#include "odometry/imu.hpp"
#include "odometry/moving_objects.hpp"
#include "odometry/odometry_options.hpp"
#include "odometry/registration.hpp"
#include "odometry/threshold.hpp"
#include "odometry/voxel_map.hpp"

namespace lidvel::odometry {

struct FrameOdometry {
  std::vector<StampedPose> poses;   // T_W_B over (previous end, t1]; the first frame from t0
  int points = 0;                   // in range
  int excluded = 0;                 // inside moving boxes
  int keypoints = 0;
  int correspondences = 0;
  int iterations = 0;
  int contradicted = 0;             // not mapped: the map holds something else there
  double threshold_m = 0;
  bool used_imu = false;
  bool bootstrap = false;           // the first frame's motion from the second frame
};

// The frame after the first, given with the first frame only: it fixes the first frame's
// motion (a one-frame latency at the start, never after).
struct LookAhead {
  const PointCloud* cloud_lidar = nullptr;
  double t0 = 0, t1 = 0;
};

class LidarOdometry {
 public:
  LidarOdometry(OdometryOptions options, const Iso3& T_B_L);

  // Frame [t0, t1), points in the lidar frame with t relative to t0. `imu` may be null or empty;
  // when it covers the frame and options.use_imu, the gyro is used.
  // The first call should bring the second frame as `next` (ignored after): without it the
  // first frame is taken as standing still.
  FrameOdometry RegisterFrame(const PointCloud& cloud_lidar, double t0, double t1, const std::vector<ImuSample>* imu,
                              const std::vector<MovingBox>& moving, const LookAhead* next = nullptr);

  const std::vector<StampedPose>& poses() const { return poses_; }
  const VoxelHashMap& map() const { return map_; }
  const Vec3& gyro_bias() const { return gyro_bias_; }

 private:
  struct Points {
    std::vector<Vec3> xyz;        // body frame
    std::vector<double> dt;       // since the frame start
  };
  Points InRange(const PointCloud& cloud_lidar) const;
  std::optional<std::vector<Mat3>> Gyro(const std::vector<ImuSample>* imu, double t0, double t1) const;
  FrameMotion MakeMotion(double t0, double t1, const Iso3& T0, const Iso3& T1, const std::vector<Mat3>* gyro) const;
  Iso3 Bootstrap(const Points& first, double t0, double t1, const std::vector<Mat3>* gyro, const LookAhead& next,
                 const std::vector<ImuSample>* imu, int* iterations) const;
  // The steps of RegisterFrame.
  Iso3 StartPose(double t0) const;
  Iso3 PredictEnd(const Points& in, double t0, double t1, const Iso3& T0, const std::vector<Mat3>* gyro, const LookAhead* next,
                  const std::vector<ImuSample>* imu, int* iterations, bool* bootstrap) const;
  int RemoveMoving(Points& in, double t0, double t1, const Iso3& T0, const Iso3& T1_pred, const std::vector<Mat3>* gyro,
                   const std::vector<MovingBox>& moving) const;
  PosePrior Prior(double t0, double t1, const Iso3& T0, const Iso3& T1_pred, const std::vector<Mat3>* gyro) const;
  Iso3 RegisterDeskewed(const Points& in, double t0, double t1, const Iso3& T0, const Iso3& T1_pred, const std::vector<Mat3>* gyro,
                        double tau, FrameOdometry& r, std::vector<Vec3>* frame) const;
  void UpdateGyroBias(const std::vector<Mat3>& gyro, const Iso3& T0, const Iso3& T1, double span);
  void AddLateral(const Iso3& T0, const Iso3& T1_pred, double span, PosePrior& prior) const;
  int AddToMap(std::vector<Vec3> world, double tau);

  OdometryOptions o_;
  Iso3 T_B_L_;
  VoxelHashMap map_;
  AdaptiveThreshold threshold_;
  std::vector<StampedPose> poses_;
  std::optional<Iso3> last_delta_;     // the previous frame's motion in its start frame, T0⁻¹ T1
  double last_span_s_ = 0;
  Vec3 gyro_bias_ = Vec3::Zero();      // running estimate from the registered rotations
  int bias_frames_ = 0;
};

}  // namespace lidvel::odometry
