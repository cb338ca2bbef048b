# Calibration drive: cars seen over the roofs of the cars in front of them — two oncoming cars one
# behind the other in the far lane, a van hiding most of the car behind it, and in the ego lane a
# lead car with another ahead of it. The hidden cars' near ends are the occluders' shadow lines.
name: cal_following
seed: 808
duration_s: 3.5
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [46, 3.6, 0], yaw_deg: 180},
     speed_mps: 10, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [62, 3.5, 0], yaw_deg: 180},
     speed_mps: 10, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: truck, size: [5.8, 2.1, 2.4], start: {xyz: [70, 7.2, 0], yaw_deg: 180},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [84, 7.0, 0], yaw_deg: 180},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: car, size: [4.5, 1.8, 1.45], start: {xyz: [14, 0, 0], yaw_deg: 0},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 6, class: car, size: [4.6, 1.8, 1.5], start: {xyz: [30, 0.2, 0], yaw_deg: 0},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 12, area: [-10, 100, -40, 40]}
