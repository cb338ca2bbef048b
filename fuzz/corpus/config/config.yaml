method: fusion
detector: cluster
lidar: {voxel_size_m: 0.3}
camera: {max_corners: 200}
