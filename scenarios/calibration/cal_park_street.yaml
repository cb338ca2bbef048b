# Fit drive for the static map (issue 18): a street lined with parked cars, a slow truck, a car braking to a stop.
name: cal_park_street
seed: 301
duration_s: 5.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.02, rotation_noise_deg: 0.05}
ego: {start: {xyz: [0, -1.8, 0], yaw_deg: 0}, speed_mps: 7, accel_mps2: -1.4, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [18, -1.8, 0], yaw_deg: 0}, speed_mps: 9, accel_mps2: -2.5, yaw_rate_dps: 0}
  - {id: 2, class: truck, size: [10.0, 2.5, 3.2], start: {xyz: [45, -1.8, 0], yaw_deg: 0}, speed_mps: 2.5, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [70, 1.9, 0], yaw_deg: 180}, speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [25, -7.5, 0], yaw_deg: 90}, speed_mps: 1.2, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: car, size: [4.4, 1.8, 1.5], start: {xyz: [12, -5.2, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 6, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, -5.3, 0], yaw_deg: 2}, speed_mps: 0}
  - {id: 7, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [35, -5.2, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 8, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [43, -5.3, 0], yaw_deg: -3}, speed_mps: 0}
  - {id: 9, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [15, 5.2, 0], yaw_deg: 180}, speed_mps: 0}
  - {id: 10, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [48, 5.3, 0], yaw_deg: 178}, speed_mps: 0}
  - {id: 11, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [56, 5.2, 0], yaw_deg: 180}, speed_mps: 0}
  - {id: 12, class: cyclist, size: [1.8, 0.7, 1.7], start: {xyz: [22, 4.5, 0], yaw_deg: 180}, speed_mps: 0}
static: {random_boxes: 30, area: [-10, 90, -40, 40]}
