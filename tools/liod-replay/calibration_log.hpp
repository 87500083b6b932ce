#pragma once
/// @file calibration_log.hpp
/// The estimated calibration over a replay: the LiDAR-IMU time offset and the extrinsic
/// T_imu_lidar of each scan's state with their standard deviations (the filter covariance), so a
/// user sees whether and how fast the online estimates (mapping.time_offset_est_en,
/// mapping.extrinsic_est_en) converge. liod-replay writes every scan to `--calibration FILE` (CSV,
/// streamed: constant memory) and one sample per second of input plus the final values to the
/// stats JSON's "calibration" object (tools/FORMATS.md).

#include <expected>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "liod-replay/csv_out.hpp"
#include "liod/core/odometry.hpp"

namespace liod::tools {

/// One scan's calibration estimate.
struct CalibrationSample {
  StampNs stamp_ns = 0;            ///< the scan's end, LiDAR clock [ns]
  double time_offset_s = 0.0;      ///< LiDAR clock minus IMU clock [s]
  double time_offset_std_s = 0.0;  ///< its 1-sigma [s] (0 when not estimated)
  Eigen::Vector3d t_imu_lidar_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d r_imu_lidar_deg = Eigen::Vector3d::Zero();  ///< rotation vector of R_imu_lidar
  double t_std_m = 0.0;    ///< sqrt of the trace of the translation block [m]
  double r_std_deg = 0.0;  ///< sqrt of the trace of the rotation block [deg]

  static CalibrationSample from(const OdometryResult& r);
  [[nodiscard]] nlohmann::json to_json(StampNs first_stamp_ns) const;
};

/// The per-scan CSV and the per-second series.
class CalibrationLog {
 public:
  /// `csv_path` empty: no CSV. Errors name the file.
  static std::expected<CalibrationLog, std::string> open(const std::filesystem::path& csv_path);
  /// A scan with a pose (tracking, degenerate or map-initialised).
  void add(const OdometryResult& r);
  /// Closes the CSV; false (and the error) when a write failed.
  std::expected<void, std::string> close();

  /// The stats JSON's "calibration": the flags, the final estimate and one sample per second.
  [[nodiscard]] nlohmann::json to_json(bool time_offset_est_en, bool extrinsic_est_en) const;

 private:
  explicit CalibrationLog(CsvOut csv) : csv_(std::move(csv)) {}

  CsvOut csv_;
  StampNs first_stamp_ns_ = 0;
  bool have_last_ = false;
  CalibrationSample last_;
  std::vector<CalibrationSample> per_second_;
};

}  // namespace liod::tools
