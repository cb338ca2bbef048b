# Calibration drive (issue 18): a narrower street, kerbs 12 cm high, a steeper embankment on both
# sides, traffic and parked cars — the fit set of the zone ground model's thresholds.
name: cal_kerbs
seed: 404
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, -1.6, 0], yaw_deg: 0}, speed_mps: 5, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.4, 1.8, 1.45], start: {xyz: [20, -1.6, 0], yaw_deg: 0},
     speed_mps: 7, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.5], start: {xyz: [48, 1.6, 0], yaw_deg: 180},
     speed_mps: 8, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: pedestrian, size: [0.6, 0.7, 1.7], start: {xyz: [22, -6.0, 0.12], yaw_deg: 0},
     speed_mps: 1.3, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [28, 5.8, 0.12], yaw_deg: 180},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: car, size: [4.3, 1.75, 1.45], start: {xyz: [14, -3.7, 0], yaw_deg: 0},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 14, area: [-10, 80, -35, 35]}
ground: {kerb_y_m: [-4.8, 4.5], kerb_height_m: 0.12, slope_y_m: [-7.5, 7], slope_grade: 0.14}
