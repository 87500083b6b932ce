# liod-sim's default Ouster OS1-64 set-up: the LiDAR 10 cm above the IMU, axes aligned
# (liod-sim --extrinsic 0,0,0.1,0,0,0). Every other key keeps its default (config/liod.yaml).
preprocess:
  # An OS1-64 at 1024x10 returns ~60k points per sweep: every 4th is plenty before the 0.5 m
  # voxel filter (about 5k points per scan remain on a street).
  point_filter_num: 4
mapping:
  extrinsic_T: [0.0, 0.0, 0.1]
  extrinsic_R: [1, 0, 0,
                0, 1, 0,
                0, 0, 1]
