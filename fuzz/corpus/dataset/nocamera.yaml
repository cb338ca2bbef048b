format_version: 1
lidar: {model: velodyne_hdl64}
frame_rate_hz: 10
T_B_L: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 1.8, 0, 0, 0, 1]
