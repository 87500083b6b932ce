# A Velodyne VLP-16 with a CAN IMU on SocketCAN: a J1939 IMU (Angular Rate Information PGN 61482
# and Acceleration Sensor PGN 61485, e.g. an Aceinna OpenIMU300RI at source address 128) or an
# Xsens MTi-600 with CAN output (imu.can_protocol: xsens). The kernel filters the configured
# identifiers and stamps each frame on receipt (CLOCK_REALTIME), the clock of the VLP-16 sweeps.
# Bring the interface up first, e.g. `ip link set can0 up type can bitrate 250000`. Set
# mapping.extrinsic_T / extrinsic_R to where the LiDAR sits in the IMU frame. Every other key
# keeps its default (config/liod.yaml documents them all).
#
#   liod --config /etc/liod/vlp16-can.yaml
#   liod-replay --config config/vlp16-can.yaml --input rec.pcap --imu-input imu.candump \
#               --trajectory out.tum
lidar:
  model: VLP-16
  calibration: ""
  port: 2368
  bind_address: 0.0.0.0
  source_address: ""
imu:
  source: can
  can_interface: can0
  can_protocol: j1939
  can_source_address: 128
  # The IMU's configured output rate (used for gap detection).
  rate_hz: 100
preprocess:
  point_filter_num: 1
  blind: 0.5
mapping:
  extrinsic_T: [0.0, 0.0, 0.1]
  extrinsic_R: [1, 0, 0,
                0, 1, 0,
                0, 0, 1]
  extrinsic_est_en: false
  # The kernel stamps CAN frames on receipt, an unknown latency after the measurement (5-30 ms
  # for J1939 IMUs): estimated online from mapping.time_offset (config/liod.yaml).
  time_offset_est_en: true
