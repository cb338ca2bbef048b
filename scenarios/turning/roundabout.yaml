# A roundabout ahead (issue 19): three cars circulating counter-clockwise at 7 m/s on a 16 m
# radius around (30, 0) — 25°/s each, seen from the south, the west and the north of the ring.
name: roundabout
seed: 23
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 2, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [30, -16, 0], yaw_deg: 0},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 25.07}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [14, 0, 0], yaw_deg: -90},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 25.07}
  - {id: 3, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [30, 16, 0], yaw_deg: 180},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 25.07}
static: {random_boxes: 12, area: [-10, 70, -40, 40]}
