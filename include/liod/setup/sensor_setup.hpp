#pragma once
/// @file sensor_setup.hpp
/// What liod-replay and the daemon share between the config and the drivers: the sensor spec
/// from the `lidar` section, the Ouster extrinsic from its metadata, and the CAN IMU decoder's
/// settings from the `imu` section.

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <expected>
#include <string>

#include "liod/config/config.hpp"
#include "liod/drivers/can/imu_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::setup {

/// The CAN IMU decoder for imu.can_protocol (and imu.can_source_address for J1939): the daemon's
/// SocketCAN source and liod-replay's candump input decode alike.
inline drivers::can::CanImuAssemblerConfig can_imu_assembler_config(
    const config::ImuInputConfig& imu) {
  drivers::can::CanImuAssemblerConfig ac;
  switch (imu.can_protocol) {
    case config::CanProtocol::kJ1939:
      ac.protocol = drivers::can::CanImuProtocol::kJ1939;
      ac.j1939_source_address = static_cast<std::uint8_t>(imu.can_source_address);
      break;
    case config::CanProtocol::kXsens:
      ac.protocol = drivers::can::CanImuProtocol::kXsens;
      break;
  }
  return ac;
}

inline drivers::sensor::SensorSpec sensor_spec_from(const config::LidarInputConfig& lidar) {
  drivers::sensor::SensorSpec spec;
  spec.model = lidar.model;
  spec.metadata_path = lidar.metadata;
  spec.calibration_path = lidar.calibration;
  if (lidar.port > 0) spec.lidar_port = static_cast<std::uint16_t>(lidar.port);
  if (lidar.imu_port > 0) spec.imu_port = static_cast<std::uint16_t>(lidar.imu_port);
  return spec;
}

/// For an Ouster with lidar.extrinsic_from_metadata, replaces mapping.extrinsic_T / extrinsic_R
/// by the metadata's: T_imu_lidar = imu_to_sensor_transform^-1 (the points are in the sensor
/// frame, the IMU samples in the IMU frame; metadata translations are in mm). Returns a line for
/// the log, or "" when nothing changed.
inline std::expected<std::string, std::string> apply_metadata_extrinsic(
    config::LiodConfig& cfg, const drivers::sensor::LidarStream& stream) {
  if (stream.model().vendor != drivers::sensor::Vendor::kOuster ||
      !cfg.lidar.extrinsic_from_metadata) {
    return std::string{};
  }
  auto meta = drivers::ouster::load_metadata(cfg.lidar.metadata);
  if (!meta) return std::unexpected("lidar.metadata: " + meta.error());
  Eigen::Matrix4d T_sensor_imu = meta->imu_to_sensor_transform;
  T_sensor_imu.topRightCorner<3, 1>() *= 1e-3;
  const Eigen::Matrix4d T_device_sensor = T_sensor_imu.inverse();
  // The metadata's IMU frame is the device's; imu.rotation maps it into liod's IMU frame.
  cfg.odometry.extrinsic.extrinsic_R = cfg.imu.rotation * T_device_sensor.topLeftCorner<3, 3>();
  cfg.odometry.extrinsic.extrinsic_T = cfg.imu.rotation * T_device_sensor.topRightCorner<3, 1>();
  const Eigen::Vector3d& t = cfg.odometry.extrinsic.extrinsic_T;
  return "extrinsic from " + cfg.lidar.metadata + " (imu_to_sensor_transform^-1): t_imu_lidar = [" +
         std::to_string(t.x()) + ", " + std::to_string(t.y()) + ", " + std::to_string(t.z()) +
         "] m";
}

}  // namespace liod::setup
