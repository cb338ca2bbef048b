# Dense traffic on a multi-lane road plus a crossing street: eight objects, occlusions.
name: dense_traffic
seed: 43
duration_s: 4.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [18, 0, 0], yaw_deg: 0},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.5], start: {xyz: [25, 3.6, 0], yaw_deg: 0},
     speed_mps: 11, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: truck, size: [9.0, 2.5, 3.4], start: {xyz: [35, -3.6, 0], yaw_deg: 0},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [70, 7.2, 0], yaw_deg: 180},
     speed_mps: 10, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [85, 10.8, 0], yaw_deg: 180},
     speed_mps: 12, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 6, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [45, -33, 0], yaw_deg: 90},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 7, class: cyclist, size: [1.8, 0.7, 1.7], start: {xyz: [12, -6.5, 0], yaw_deg: 0},
     speed_mps: 5, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 8, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [55, 9.5, 0], yaw_deg: -90},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 24, area: [-10, 120, -40, 40]}
