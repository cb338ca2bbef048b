# Fit drive for the static map (issue 18): a queue that stops at a light and starts off again; oncoming traffic; parked cars.
name: cal_park_queue
seed: 303
duration_s: 5.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.02, rotation_noise_deg: 0.05}
ego: {start: {xyz: [0, -1.8, 0], yaw_deg: 0}, speed_mps: 3, accel_mps2: -1.0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [12, -1.8, 0], yaw_deg: 0}, speed_mps: 4, accel_mps2: -1.5, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [20, -1.8, 0], yaw_deg: 0}, speed_mps: 4, accel_mps2: -1.2, yaw_rate_dps: 0}
  - {id: 3, class: car, size: [4.4, 1.8, 1.5], start: {xyz: [28, -1.8, 0], yaw_deg: 0}, speed_mps: 0, accel_mps2: 1.5, yaw_rate_dps: 0}
  - {id: 4, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [60, 1.9, 0], yaw_deg: 180}, speed_mps: 10, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: truck, size: [9.0, 2.5, 3.0], start: {xyz: [80, 1.9, 0], yaw_deg: 180}, speed_mps: 2, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 6, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [10, -5.3, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 7, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [17, -5.3, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 8, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [24, 5.3, 0], yaw_deg: 180}, speed_mps: 0}
  - {id: 9, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [19, 7, 0], yaw_deg: 0}, speed_mps: 0}
  - {id: 10, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [30, -7.5, 0], yaw_deg: 180}, speed_mps: 1.3, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 30, area: [-10, 90, -40, 40]}
