#pragma once
/// @file health_log.hpp
/// liod-replay --health FILE: one CSV line per processed scan with what /diagnostics reports of
/// it (status, IMU mode, degeneracy and the weak position axis, correspondences, residual, map
/// size, time), so a user can see where along a recording the estimator was weak, not only how
/// often (the stats JSON has the counts). Format in tools/FORMATS.md.

#include <expected>
#include <filesystem>
#include <string>

#include "liod-replay/csv_out.hpp"
#include "liod/core/odometry.hpp"

namespace liod::tools {

class HealthLog {
 public:
  /// `csv_path` empty: no output. Errors name the file.
  static std::expected<HealthLog, std::string> open(const std::filesystem::path& csv_path);

  /// Every scan LiveOdometry processed (initialising and skipped ones too).
  void add(const OdometryResult& r);
  std::expected<void, std::string> close() { return csv_.close(); }

 private:
  explicit HealthLog(CsvOut csv);
  CsvOut csv_;
};

}  // namespace liod::tools
