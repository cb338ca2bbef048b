# Calibration drive for the yaw rate (issue 19; docs/turning.md): the fit set of its significance
# test, not part of the library nor of the `turning` suite it is reported on. Two cars turning
# (20°/s left at 8 m/s, 35°/s right at 5 m/s) and two straight ones (crossing, oncoming), so that a
# threshold is judged on both what it must find and what it must not invent.
name: cal_turns
seed: 41
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, 0, 0], yaw_deg: 0}, speed_mps: 3, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [28, -14, 0], yaw_deg: 100},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 20}
  - {id: 2, class: car, size: [4.7, 1.9, 1.5], start: {xyz: [16, 9, 0], yaw_deg: -80},
     speed_mps: 5, accel_mps2: 0, yaw_rate_dps: -35}
  - {id: 3, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [40, -20, 0], yaw_deg: 90},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [55, 3.5, 0], yaw_deg: 180},
     speed_mps: 10, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 15, area: [-10, 80, -40, 40]}
