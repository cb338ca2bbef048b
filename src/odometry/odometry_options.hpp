#pragma once
// Every parameter of the lidar odometry, with its default, in one place (STYLE: one options
// struct a stage, as KISS-ICP's KISSConfig). Distances in metres, times in seconds.
namespace lidvel::odometry {

struct OdometryOptions {
  // Points nearer than this are the vehicle itself or the mount; beyond max_range the returns are
  // too sparse to register and the local map ends there.
  double min_range_m = 1.5;
  double max_range_m = 100.0;
  // Local map: a voxel hash map of this size holding at most max_points_per_voxel points each
  // (KISS-ICP's 1 m for a 100 m range, 20 points); each frame enters it downsampled to
  // frame_voxel_m (a quarter voxel: a plane crossing a voxel brings ~16 points, enough to fit
  // it from one frame), and registers with keypoints downsampled to registration_voxel_m.
  // A voxel's plane is fitted to its points, so KISS-ICP's 20 (one or two scans) leave each
  // plane with one scan's noise for good; 40 fitted on the calibration drives (ego velocity error
  // a frame 0.124 / 0.161 / 0.102 m/s on cal_kerbs / cal_mixed / cal_turning with 20, 0.103 /
  // 0.156 / 0.096 with 40, 0.092 / 0.152 / 0.094 with 80; fused v the best at 40:
  // docs/odometry.md).
  double map_voxel_m = 1.0;
  int max_points_per_voxel = 40;
  double frame_voxel_m = 0.25;
  // Keypoints at 0.3 m and the kernel at 0.2 of the threshold were fitted without the IMU on the
  // calibration drives (RPE % cal_mixed / cal_turning: 0.5 m and 1/3 0.400 / 0.236, 0.3 m and 0.2
  // 0.199 / 0.139; 0.25 m and 0.2 0.174 / 0.135 at 47 % more time: docs/odometry.md).
  double registration_voxel_m = 0.3;
  // A voxel whose points' smallest covariance eigenvalue is below planarity × the middle one is a
  // plane: its correspondences are point-to-plane, the others point-to-point.
  double planarity = 0.1;
  int min_plane_points = 5;
  // Gauss–Newton: at most this many iterations, stopping when the update is below the tolerance
  // (norm of the 6-vector, m and rad).
  int max_iterations = 50;
  double convergence = 1e-5;
  // Deskew passes: the frame deskewed with the predicted motion and registered; a second pass
  // deskews again with the registered motion and registers again. Measured on a simulated drive
  // (docs/odometry.md): one pass 1.7 cm / 0.028° step error, two 2.9 cm / 0.053°, at twice the
  // time: the re-deskew feeds the registration's own noise back into the frame's shape.
  int deskew_passes = 1;
  // Adaptive correspondence threshold (KISS-ICP §III-C): 3σ of the prediction's deviation from
  // the registered pose, σ over the frames whose motion exceeds min_motion_m; until then
  // initial_threshold_m. Never below min_threshold_m: the map points lie up to half a voxel
  // apart, so a perfectly aligned point's nearest neighbour is that far. KISS-ICP starts at 2 m;
  // on the calibration drives (scenarios/calibration, not the library) 0.5 m did better (`lidar`, RPE
  // 0.231 / 0.193 % against 0.275 / 0.215 % on cal_mixed / cal_turning): with 2 m the first
  // frames' moving vehicles pair with whatever lies near (docs/odometry.md).
  double initial_threshold_m = 0.5;
  // The first frame's bootstrap starts from standing still: at highway speed that guess is ~2 m
  // off, so it starts from KISS-ICP's 2 m and halves each pass down to min_threshold_m.
  double bootstrap_threshold_m = 2.0;
  double min_threshold_m = 0.3;
  double min_motion_m = 0.1;
  // The robust kernel's scale (Geman–McClure) is this fraction of the threshold (KISS-ICP: 1/3;
  // fitted as above).
  double kernel_fraction = 0.2;
  // Moving objects: the points inside a moving track's box, predicted to mid-frame and grown by
  // exclusion_margin_m plus half the distance the object covers in a frame, are neither
  // registered nor mapped. A track moving slower than exclusion_min_speed_mps is static scene.
  double exclusion_margin_m = 0.5;
  double exclusion_min_speed_mps = 0.5;
  // A registered point farther than the threshold from every map point, in a voxel the map
  // already holds at least contradiction_min_points in, contradicts the map: something moved
  // there; it is not mapped.
  int contradiction_min_points = 5;
  // The lidar's IMU: the gyro-integrated rotation as the prediction, in the deskew, and as a
  // prior on the registered rotation with σ imu_rotation_sigma_deg over a frame (a BMI088's
  // 0.14 °/s white noise integrates to 0.003° over 0.1 s; a bias known to 0.05 °/s adds 0.005°),
  // weighed against point residuals of σ point_sigma_m (2 cm range noise, 0.05° angle noise at
  // 30 m, the plane fit).
  bool use_imu = true;
  double imu_rotation_sigma_deg = 0.01;
  double point_sigma_m = 0.03;
  // The vehicle's inertia: a prior on the registered translation at the constant-velocity
  // prediction, σ = accel_sigma_mps2 · span · (span + gap) (the acceleration the prediction leaves
  // out, over a frame and the gap before it), so a direction the scene hardly constrains does not
  // follow the points' noise; 0: none.
  double accel_sigma_mps2 = 0;
  // A wheeled vehicle: a prior of σ lateral_sigma_mps on the body's sideways and vertical velocity
  // over a frame (in the body frame at mid-frame), less what the body origin B moves sideways in a
  // turn for not being on the rear axle, whose x in B is rear_axle_x_m (the simulator's B is on
  // it; a B 1.5 m ahead of it, rear_axle_x_m −1.5, moves sideways at 0.5 m/s at 20 °/s). Where
  // the rear axle is, is known to rear_axle_sigma_m: in a turn at rate ω the σ grows to
  // hypot(lateral_sigma_mps, ω · rear_axle_sigma_m), so a B off the axle bends a turn's sideways
  // motion by at most that. Tyre slip and suspension are a few cm/s. The prior holds in the first
  // frame's bootstrap too. On the calibration drives (with the IMU) σ 0.02 brings the ego's
  // velocity error a frame from 0.10–0.16 m/s to 0.05–0.09, the INS's level, and the fused
  // velocity to the INS run's (pooled 0.193 against 0.193 m/s); without it, a car crossing ahead
  // at the start of dense_traffic drags the ego sideways for 2 s (docs/odometry.md). B must be
  // the vehicle's frame (x forward, z up); 0: none — a handheld or a drone's lidar must set 0.
  double lateral_sigma_mps = 0.02;
  double rear_axle_x_m = 0;
  double rear_axle_sigma_m = 1.0;
  // The first frame has no map and no motion history: its motion is found by registering the
  // second frame on it under one constant velocity, iterated this many times.
  int bootstrap_iterations = 5;
  // Pose samples a frame contributes to the pose stream (the gyro-shaped rotation inside it).
  int samples_per_frame = 10;
};

}  // namespace lidvel::odometry
