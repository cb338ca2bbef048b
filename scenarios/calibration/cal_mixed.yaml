# Calibration drive: crossing and oncoming cars at other ranges and speeds, a cyclist, the ego accelerating.
name: cal_mixed
seed: 101
duration_s: 4.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 4, accel_mps2: 0.5, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [30, -20, 0], yaw_deg: 80},
     speed_mps: 9, accel_mps2: 0.5, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [53, 3.5, 0], yaw_deg: 180},
     speed_mps: 11, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: cyclist, size: [1.8, 0.6, 1.7], start: {xyz: [18, 9, 0], yaw_deg: -100},
     speed_mps: 4, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 18, area: [-10, 80, -40, 40]}
