# Calibration drive: objects seen partly behind others — an oncoming car in the far lane behind
# the one in the near lane, a pedestrian walking behind a parked van, a cyclist beside the lead car.
name: cal_occluded
seed: 707
duration_s: 3.5
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [58, 3.8, 0], yaw_deg: 180},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.9, 1.5], start: {xyz: [72, 7.4, 0], yaw_deg: 180},
     speed_mps: 11, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: truck, size: [6.0, 2.2, 2.6], start: {xyz: [30, -4.6, 0], yaw_deg: 0},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: pedestrian, size: [0.6, 0.6, 1.75], start: {xyz: [36, -6.8, 0], yaw_deg: 180},
     speed_mps: 1.3, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: car, size: [4.5, 1.8, 1.45], start: {xyz: [16, 0, 0], yaw_deg: 0},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 6, class: cyclist, size: [1.8, 0.7, 1.7], start: {xyz: [24, -2.4, 0], yaw_deg: 0},
     speed_mps: 5, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 7, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [62, -10, 0], yaw_deg: 90},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 14, area: [-10, 90, -40, 40]}
