# Fit drive for the static map (issue 18): the ego turning through a car park's edge, pose noise raised.
name: cal_park_turn
seed: 302
duration_s: 5.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.02, rotation_noise_deg: 0.08}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 5, accel_mps2: 0, yaw_rate_dps: 12}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [28, 12, 0], yaw_deg: -90}, speed_mps: 6, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [10, 30, 0], yaw_deg: 0}, speed_mps: 3, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [14, 6, 0], yaw_deg: 180}, speed_mps: 1.4, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: car, size: [4.4, 1.8, 1.5], start: {xyz: [18, -6, 0], yaw_deg: 90}, speed_mps: 0}
  - {id: 5, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [21, -6, 0], yaw_deg: 90}, speed_mps: 0}
  - {id: 6, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [24, -6.2, 0], yaw_deg: 92}, speed_mps: 0}
  - {id: 7, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [30, 20, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 8, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, 20, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 9, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [8, 16, 0], yaw_deg: 90}, speed_mps: 0}
  - {id: 10, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [35, 5, 0], yaw_deg: 85}, speed_mps: 0}
static: {random_boxes: 30, area: [-20, 60, -30, 50]}
