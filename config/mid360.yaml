# A Livox Mid-360 with its built-in IMU: liod reads the point packets on UDP 56301 and
# the IMU packets on UDP 56401. The Mid-360 sends to the host address configured in the sensor
# (Livox Viewer 2 or its JSON config); set lidar.source_address to the sensor's address to ignore
# other senders. Every other key keeps its default (config/liod.yaml documents them all).
#
#   liod --config /etc/liod/mid360.yaml
#   liod-replay --config config/mid360.yaml --input rec.pcap --trajectory out.tum
lidar:
  model: Mid-360
  port: 56301
  imu_port: 56401
  bind_address: 0.0.0.0
  source_address: ""
imu:
  source: lidar
preprocess:
  # ~20k points per 100 ms sweep: every 2nd before the voxel filter.
  point_filter_num: 2
  blind: 0.5
mapping:
  # t_imu_lidar: the LiDAR origin in the IMU frame; the Mid-360's IMU sits off the optical centre
  # (the offset Livox publishes for the unit, as FAST-LIO's mid360 configuration uses it).
  extrinsic_T: [-0.011, -0.02329, 0.04412]
  extrinsic_R: [1, 0, 0,
                0, 1, 0,
                0, 0, 1]
  extrinsic_est_en: false
