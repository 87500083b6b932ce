/// @file calibration_log.cpp
/// liod-replay's calibration series (calibration_log.hpp).

#include "liod-replay/calibration_log.hpp"

#include <cmath>
#include <numbers>
#include <utility>

#include "liod/math/so3.hpp"

namespace liod::tools {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr const char* kCsvHeader =
    "stamp_s,time_offset_s,time_offset_std_s,ext_tx_m,ext_ty_m,ext_tz_m,ext_rx_deg,ext_ry_deg,"
    "ext_rz_deg,ext_t_std_m,ext_r_std_deg\n";

/// sqrt of the trace of a 3x3 diagonal block of P (clamped at 0 against round-off).
double block_std(const Mat24& P, int index) {
  return std::sqrt(std::max(0.0, P.block<3, 3>(index, index).trace()));
}

nlohmann::json vec_json(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

}  // namespace

CalibrationSample CalibrationSample::from(const OdometryResult& r) {
  CalibrationSample s;
  s.stamp_ns = r.stamp_ns;
  s.time_offset_s = r.state.time_offset_s;
  s.time_offset_std_s =
      std::sqrt(std::max(0.0, r.covariance(ErrIdx::kTimeOffset, ErrIdx::kTimeOffset)));
  s.t_imu_lidar_m = r.state.t_imu_lidar;
  s.r_imu_lidar_deg = math::log_so3(r.state.R_imu_lidar) * kRadToDeg;
  s.t_std_m = block_std(r.covariance, ErrIdx::kPosExt);
  s.r_std_deg = block_std(r.covariance, ErrIdx::kRotExt) * kRadToDeg;
  return s;
}

nlohmann::json CalibrationSample::to_json(StampNs first_stamp_ns) const {
  return {{"t_s", to_seconds(stamp_ns - first_stamp_ns)},
          {"time_offset_s", time_offset_s},
          {"time_offset_std_s", time_offset_std_s},
          {"extrinsic_T_m", vec_json(t_imu_lidar_m)},
          {"extrinsic_rotvec_deg", vec_json(r_imu_lidar_deg)},
          {"extrinsic_T_std_m", t_std_m},
          {"extrinsic_R_std_deg", r_std_deg}};
}

std::expected<CalibrationLog, std::string> CalibrationLog::open(
    const std::filesystem::path& csv_path) {
  auto csv = CsvOut::open(csv_path, kCsvHeader);
  if (!csv) return std::unexpected(csv.error());
  return CalibrationLog(std::move(*csv));
}

void CalibrationLog::add(const OdometryResult& r) {
  if (!r.has_pose || r.health.status == OdometryStatus::kSkipped) return;
  const CalibrationSample s = CalibrationSample::from(r);
  if (!have_last_) first_stamp_ns_ = s.stamp_ns;
  have_last_ = true;
  last_ = s;
  // One sample per second of input (LiDAR clock): the first scan at or after each second.
  const double t_s = to_seconds(s.stamp_ns - first_stamp_ns_);
  if (per_second_.empty() || t_s >= static_cast<double>(per_second_.size())) {
    per_second_.push_back(s);
  }
  csv_.line("%.9f,%.9f,%.9f,%.6f,%.6f,%.6f,%.5f,%.5f,%.5f,%.6f,%.5f\n", to_seconds(s.stamp_ns),
            s.time_offset_s, s.time_offset_std_s, s.t_imu_lidar_m.x(), s.t_imu_lidar_m.y(),
            s.t_imu_lidar_m.z(), s.r_imu_lidar_deg.x(), s.r_imu_lidar_deg.y(),
            s.r_imu_lidar_deg.z(), s.t_std_m, s.r_std_deg);
}

std::expected<void, std::string> CalibrationLog::close() {
  return csv_.close();
}

nlohmann::json CalibrationLog::to_json(bool time_offset_est_en, bool extrinsic_est_en) const {
  nlohmann::json j;
  j["time_offset_est_en"] = time_offset_est_en;
  j["extrinsic_est_en"] = extrinsic_est_en;
  if (!have_last_) return j;
  j["final"] = last_.to_json(first_stamp_ns_);
  nlohmann::json series = nlohmann::json::array();
  for (const CalibrationSample& s : per_second_) series.push_back(s.to_json(first_stamp_ns_));
  j["per_second"] = std::move(series);
  return j;
}

}  // namespace liod::tools
