# A street with kerbs and embankments (issue 18): the road between kerbs 15 cm high at y = −5.5
# and 5.5 m, pavements to ±9 m, then the ground rising at 10 % on both sides. Cars drive
# and one cyclist rides on the road, a pedestrian walks on the pavement; four cars are parked, three
# on the pavements and one against the kerb: the model-free detector must keep the moving ones and
# call none of the parked ones moving.
name: kerb_slope
seed: 61
duration_s: 3.0
frame_rate_hz: 10
lidar: {model: livox_horizon, range_noise_m: 0.02, angle_noise_deg: 0.05, dropout: 0.0,
        max_range_m: 130, mount: {xyz: [0, 0, 1.8], rpy_deg: [0, 0, 0]}}
camera: {width: 1520, height: 568, fx: 968.3, fy: 965.0, cx: 813.1, cy: 287.3, noise_std: 2.0,
         mount: {xyz: [0.1, 0, 1.7], rpy_deg: [-90, 0, -90]}}
ins: {rate_hz: 200, position_noise_m: 0.01, rotation_noise_deg: 0.02}
ego: {start: {xyz: [0, -1.8, 0], yaw_deg: 0}, speed_mps: 6, accel_mps2: 0, yaw_rate_dps: 0}
objects:
  - {id: 1, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [16, -1.8, 0], yaw_deg: 0},
     speed_mps: 9, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 2, class: car, size: [4.6, 1.85, 1.45], start: {xyz: [55, 1.8, 0], yaw_deg: 180},
     speed_mps: 10, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 3, class: cyclist, size: [1.8, 0.7, 1.7], start: {xyz: [12, -4.4, 0], yaw_deg: 0},
     speed_mps: 4.5, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 4, class: pedestrian, size: [0.6, 0.7, 1.75], start: {xyz: [30, 8.2, 0.15], yaw_deg: 180},
     speed_mps: 1.4, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 5, class: car, size: [4.4, 1.8, 1.5], start: {xyz: [24, 6.8, 0.15], yaw_deg: 0},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 6, class: car, size: [4.7, 1.9, 1.55], start: {xyz: [40, -7.0, 0.15], yaw_deg: 180},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 7, class: car, size: [4.5, 1.8, 1.5], start: {xyz: [18, -7.2, 0.15], yaw_deg: 5},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
  - {id: 8, class: car, size: [4.5, 1.8, 1.45], start: {xyz: [33, -4.4, 0], yaw_deg: 0},
     speed_mps: 0, accel_mps2: 0, yaw_rate_dps: 0}
static: {random_boxes: 16, area: [-10, 90, -40, 40]}
ground: {kerb_y_m: [-5.5, 5.5], kerb_height_m: 0.15, slope_y_m: [-9, 9], slope_grade: 0.1}
