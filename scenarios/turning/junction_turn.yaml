# Turning objects at a junction (issue 19): the ego creeps up to the junction while three cars turn
# across and into its lane, at 30°/s (left), −28°/s (right) and 40°/s (a tight, slow turn) — over
# one 100 ms frame their far corners move 8–12 cm off a pure translation.
name: junction_turn
seed: 19
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 1.5, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [20, -12, 0], yaw_deg: 90},
     speed_mps: 6, accel_mps2: 0, yaw_rate_dps: 30}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [35, 10, 0], yaw_deg: -90},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: -28}
  - {id: 3, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [25, 5, 0], yaw_deg: 90},
     speed_mps: 4, accel_mps2: 0, yaw_rate_dps: 40}
static: {random_boxes: 15, area: [-10, 70, -40, 40]}
