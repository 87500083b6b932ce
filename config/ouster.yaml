# An Ouster OS0 / OS1 / OS2 with its built-in IMU: liod reads the lidar packets on UDP 7502 and
# the IMU packets on UDP 7503, decodes them with the sensor's metadata JSON, and takes the
# LiDAR-IMU extrinsic from that metadata (imu_to_sensor_transform). Point lidar.metadata at the
# JSON the sensor gives you (http://<sensor>/api/v1/sensor/metadata or `ouster-cli source
# <sensor> save meta.json`); set lidar.model to your unit. Every other key keeps its default
# (config/liod.yaml documents them all).
#
#   liod --config /etc/liod/ouster.yaml
#   liod-replay --config config/ouster.yaml --set lidar.metadata=meta.json --input rec.pcap \
#               --trajectory out.tum
lidar:
  model: OS1-64
  metadata: /etc/liod/ouster_metadata.json
  port: 7502
  imu_port: 7503
  bind_address: 0.0.0.0
  # Accept only the sensor's datagrams, e.g. 192.168.1.10 (empty = any sender).
  source_address: ""
  extrinsic_from_metadata: true
imu:
  source: lidar
preprocess:
  # A 64-beam Ouster at 1024x10 returns ~60k points per sweep: every 4th is plenty before the
  # 0.5 m voxel filter. Use 2 for 32 beams, 8 for 128.
  point_filter_num: 4
  # The sensor's own housing and the robot's body (raise it for a vehicle roof mount).
  blind: 0.5
mapping:
  # The Ouster IMU (legacy IMU packets at 100 Hz): the defaults fit; extrinsic_T / extrinsic_R
  # are ignored while lidar.extrinsic_from_metadata is true.
  extrinsic_est_en: false
