# KITTI-like city drive: a Velodyne HDL-64 at 10 Hz, the ego following a lead car, oncoming
# traffic in the far lane, a car overtaking on the left, a cyclist and a pedestrian crossing.
name: city_traffic
seed: 22
duration_s: 4.0
frame_rate_hz: 10
lidar: {model: velodyne_hdl64, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 120, mount: {xyz: [0, 0, 1.73], rpy_deg: [0, 0, 0]}}
camera: {width: 1242, height: 375, fx: 721.5, fy: 721.5, cx: 609.6, cy: 172.9, noise_std: 2.0,
         mount: {xyz: [0.27, 0, 1.65], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 100, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [15, 0, 0], yaw_deg: 0},
     speed_mps: 7.5, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [45, 7.0, 0], yaw_deg: 180},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [-10, 3.5, 0], yaw_deg: 0},
     speed_mps: 11, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: cyclist, size: [1.8, 0.6, 1.7], start: {xyz: [25, -13.25, 0], yaw_deg: 90},
     speed_mps: 6.5, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: pedestrian, size: [0.6, 0.6, 1.75], start: {xyz: [18, 9.1, 0], yaw_deg: -90},
     speed_mps: 1.4, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 25, area: [-20, 80, -30, 30]}
