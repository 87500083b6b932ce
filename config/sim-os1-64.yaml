# liod-sim's default Ouster OS1-64 set-up: the LiDAR 10 cm above the IMU, axes aligned
# (liod-sim --extrinsic 0,0,0.1,0,0,0). Every other key keeps its default (config/liod.yaml).
mapping:
  extrinsic_T: [0.0, 0.0, 0.1]
  extrinsic_R: [1, 0, 0,
                0, 1, 0,
                0, 0, 1]
