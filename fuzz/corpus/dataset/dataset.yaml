format_version: 1
name: crossing
lidar: {model: livox_horizon}
frame_rate_hz: 10
T_B_L: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.8, 0, 0, 0, 1]
T_B_C: [0, 0, 1, 0.1, -1, 0, 0, 0, 0, -1, 0, 1.7, 0, 0, 0, 1]
camera: {width: 320, height: 120, fx: 200, fy: 200, cx: 160, cy: 60}
