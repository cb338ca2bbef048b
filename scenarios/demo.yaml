# The embedded default of `lidvel demo`: a Horizon + camera drive past crossing, oncoming and
# leading traffic and a cyclist.
name: demo
seed: 2024
duration_s: 4.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 6, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [24, -13.6, 0], yaw_deg: 90},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.5], start: {xyz: [51, 3.6, 0], yaw_deg: 180},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [17, 0, 0], yaw_deg: 0},
     speed_mps: 8, accel_mps2: 0.5, yaw_rate_dps: 0}
  - {id: 4, class: cyclist, size: [1.8, 0.7, 1.7], start: {xyz: [14, -5, 0], yaw_deg: 0},
     speed_mps: 5, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 18, area: [-10, 90, -40, 40]}
