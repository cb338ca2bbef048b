#pragma once
// A simulated drive (SPEC §6 scenario YAML): sensors, ego motion, moving objects, static clutter.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "geometry/point_cloud.hpp"
#include "geometry/so3.hpp"

namespace lidvel::sim {

struct Mount {
  Vec3 xyz = Vec3::Zero();
  Vec3 rpy_deg = Vec3::Zero();
  Iso3 T() const { return MakePose(xyz, RotationFromRpyDeg(rpy_deg.x(), rpy_deg.y(), rpy_deg.z())); }
};

struct LidarSpec {
  std::string model = "livox_horizon";   // livox_horizon | livox_avia | velodyne_hdl64
  double range_noise_m = 0.02;
  double angle_noise_deg = 0.05;
  double dropout = 0.0;
  double max_range_m = 130.0;
  Mount mount{Vec3(0, 0, 1.8), Vec3::Zero()};
};

struct CameraSpec {
  CameraIntrinsics intrinsics{1520, 568, 968.3, 965.0, 813.1, 287.3};
  double noise_std = 2.0;                 // grey levels, per channel
  int samples_per_axis = 3;               // light integrated over a pixel: n × n samples where an edge crosses it
  Mount mount{Vec3(0.1, 0, 1.7), Vec3(-90, 0, -90)};
};

struct InsSpec {
  double rate_hz = 200;
  double position_noise_m = 0.01;
  double rotation_noise_deg = 0.02;
  // The lidar's IMU (imu.csv), sampled at rate_hz. White noise is per sample; each axis's
  // constant bias is drawn once from N(0, bias²). The defaults are a Bosch BMI088 as in a Livox
  // Horizon/Avia: gyro 0.014 °/s/√Hz over a 100 Hz bandwidth ≈ 0.14 °/s, an uncalibrated
  // turn-on offset of a few tenths of °/s; accelerometer 175 µg/√Hz ≈ 0.02 m/s², bias ≈ 0.05 m/s².
  double gyro_noise_dps = 0.14;
  double gyro_bias_dps = 0.2;
  double accel_noise_mps2 = 0.02;
  double accel_bias_mps2 = 0.05;
};

// Planar motion with constant acceleration and yaw rate; the speed never goes below zero.
struct Motion {
  Vec3 start_xyz = Vec3::Zero();
  double start_yaw_deg = 0;
  double speed_mps = 0;
  double accel_mps2 = 0;
  double yaw_rate_dps = 0;
};

struct ObjectSpec {
  int id = 0;
  std::string cls = "car";                // car | truck | cyclist | pedestrian
  Vec3 size = Vec3(4.5, 1.8, 1.5);        // l w h of the whole shape
  Motion motion;
};

struct StaticSpec {
  int random_boxes = 0;
  double area[4] = {-10, 80, -40, 40};    // xmin xmax ymin ymax, world frame
};

// The ground: the plane z = 0 unless the scenario gives it kerbs and slopes — a road along the
// world's x between two kerbs (kerb_y_m[0] < y < kerb_y_m[1]), raised pavements beyond them, and
// beyond slope_y_m embankments rising by slope_grade a metre. A profile across y only.
struct Terrain {
  static constexpr double kNone = 1e9;
  double kerb_y_m[2] = {-kNone, kNone};
  double kerb_height_m = 0;
  double slope_y_m[2] = {-kNone, kNone};
  double slope_grade = 0;

  bool flat() const { return kerb_height_m == 0 && slope_grade == 0; }
  double HeightAt(double y) const;
};

struct Scenario {
  std::string name;
  uint64_t seed = 0;
  double duration_s = 5.0;
  double frame_rate_hz = 10.0;
  LidarSpec lidar;
  std::optional<CameraSpec> camera;
  InsSpec ins;
  Motion ego;
  std::vector<ObjectSpec> objects;
  StaticSpec statics;
  Terrain ground;                         // `ground:`; absent: the plane z = 0

  int frame_count() const;
};

}  // namespace lidvel::sim
