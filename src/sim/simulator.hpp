#pragma once
// The sensor simulator: builds the world of a scenario, then renders each frame — lidar returns
// ray-cast with every body at the shot's own time (this is what smears moving objects), the
// camera image at t0, noisy INS poses — and the ground truth the evaluation scores against.
#include <map>
#include <opencv2/core.hpp>
#include <vector>

#include "geometry/object_state.hpp"
#include "geometry/point_cloud.hpp"
#include "geometry/pose_stream.hpp"
#include "odometry/imu.hpp"
#include "sim/scan_pattern.hpp"
#include "sim/world.hpp"

namespace lidvel::sim {

struct SimFrame {
  int index = 0;
  double t0 = 0, t1 = 0;
  PointCloud cloud;              // lidar frame, t relative to t0
  std::vector<int32_t> labels;   // object id per point, 0 = static/ground
  cv::Mat image;                 // BGR 8-bit at t0; empty without a camera
};

class Simulator {
 public:
  explicit Simulator(Scenario scenario);

  const Scenario& scenario() const { return scenario_; }
  const World& world() const { return world_; }
  int frame_count() const { return scenario_.frame_count(); }
  double frame_t0(int k) const { return k / scenario_.frame_rate_hz; }
  Iso3 T_B_L() const { return scenario_.lidar.mount.T(); }
  Iso3 T_B_C() const { return scenario_.camera ? scenario_.camera->mount.T() : Iso3::Identity(); }

  SimFrame RenderFrame(int k) const;
  // Object id per pixel of frame k's image (0: static, ground or sky), the renderer's own rays.
  cv::Mat RenderLabelImage(int k) const;
  Iso3 TrueEgoPose(double t) const { return Evaluate(scenario_.ego, t).T(); }
  std::vector<StampedPose> TrueEgoPoses() const;   // at the INS rate, noise-free
  std::vector<StampedPose> InsPoses() const;       // at the INS rate, with the INS noise
  // The lidar's IMU at the INS rate over the same span: the true body rate and specific force
  // plus each axis's constant bias and white noise (scenario ins: block).
  std::vector<odometry::ImuSample> ImuSamples() const;
  Vec3 ImuGyroBias() const;                        // rad/s, the bias ImuSamples() adds
  std::vector<ObjectState> GroundTruthObjects(double rate_hz = 100.0) const;
  // Each moving object's returns of frame f, in the world, carried by the object's true rigid
  // motion from their own times to t0 (the image time): object id → points.
  std::map<int, std::vector<Vec3>> ObjectPointsAtT0(const SimFrame& f) const;
  // The moving object id -> state at time t (truth).
  ObjectState ObjectAt(int body_index, double t) const;

 private:
  void BuildWorld();
  cv::Mat RenderImage(int k, double t0, cv::Mat* labels) const;

  Scenario scenario_;
  World world_;
  std::unique_ptr<ScanPattern> pattern_;
};

}  // namespace lidvel::sim
