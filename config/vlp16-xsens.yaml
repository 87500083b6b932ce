# A Velodyne VLP-16 with an external Xsens MTi (MTi-1/600 on a UART or an FTDI adapter, or an
# MTi-100/300/G-710 class device on native USB). liod reads the LiDAR on UDP 2368 and the MTi on
# imu.device; it configures the MTi itself (acceleration, rate of turn, SampleTimeFine and
# PacketCounter at imu.rate_hz) and maps the MTi's SampleTimeFine onto the host clock, which is the
# clock of the VLP-16 sweeps (their hour comes from the receive time). Set mapping.extrinsic_T /
# extrinsic_R to where the LiDAR sits in the MTi frame. Every other key keeps its default
# (config/liod.yaml documents them all).
#
#   liod --config /etc/liod/vlp16-xsens.yaml
#   liod --config config/vlp16-xsens.yaml --set imu.source=xsens_usb      # native USB MTi
#   liod-replay --config config/vlp16-xsens.yaml --input rec.pcap --imu-input imu.xbus \
#               --trajectory out.tum     # imu_xbus_times.csv beside imu.xbus
lidar:
  model: VLP-16
  # ros-drivers VLP16db.yaml style calibration; "" = the built-in VLP-16 table.
  calibration: ""
  port: 2368
  bind_address: 0.0.0.0
  source_address: ""
imu:
  source: xsens_serial
  device: /dev/ttyUSB0
  baud: 921600
  rate_hz: 400
preprocess:
  point_filter_num: 1
  blind: 0.5
mapping:
  # t_imu_lidar and R_imu_lidar: the VLP-16 origin 10 cm above the MTi, axes aligned.
  extrinsic_T: [0.0, 0.0, 0.1]
  extrinsic_R: [1, 0, 0,
                0, 1, 0,
                0, 0, 1]
  extrinsic_est_en: false
