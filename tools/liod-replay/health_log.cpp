/// @file health_log.cpp
/// liod-replay's per-scan health CSV (health_log.hpp).

#include "liod-replay/health_log.hpp"

#include <utility>

namespace liod::tools {
namespace {

constexpr const char* kHeader =
    "stamp_s,status,skip_reason,imu_mode,saturated_samples,iterations,converged,"
    "correspondences,residual_rms_m,min_info_pos,weak_pos_x,weak_pos_y,weak_pos_z,"
    "weak_axes_left_to_imu,min_info_rot,points_in,points_used,map_points,points_not_inserted,"
    "map_points_carved,scan_ms,zero_velocity\n";

}  // namespace

std::expected<HealthLog, std::string> HealthLog::open(const std::filesystem::path& csv_path) {
  auto csv = CsvOut::open(csv_path, kHeader);
  if (!csv) return std::unexpected(csv.error());
  return HealthLog(std::move(*csv));
}

HealthLog::HealthLog(CsvOut csv) : csv_(std::move(csv)) {}

void HealthLog::add(const OdometryResult& r) {
  if (!csv_.enabled()) return;
  const OdometryHealth& h = r.health;
  // The weak direction in the estimator's world frame, signed as /diagnostics reports it.
  const Eigen::Vector3d weak = canonical_axis(h.weak_pos_dir);
  csv_.line(
      "%.9f,%s,\"%s\",%s,%d,%d,%d,%d,%.6f,%.6g,%.4f,%.4f,%.4f,%d,%.6g,%zu,%zu,%zu,%zu,%zu,%.3f,%"
      "d\n",
      to_seconds(r.stamp_ns), to_string(h.status), h.skip_reason, to_string(h.imu_mode),
      h.saturated_samples, h.iterations, h.converged ? 1 : 0, h.valid_correspondences,
      h.residual_rms_m, h.min_info_pos, weak.x(), weak.y(), weak.z(), h.remapped_pos_dims,
      h.min_info_rot, h.points_in, h.points_downsampled, h.map_points, h.points_not_inserted,
      h.map_points_carved, r.timing.total_ms, h.zero_velocity ? 1 : 0);
}

}  // namespace liod::tools
