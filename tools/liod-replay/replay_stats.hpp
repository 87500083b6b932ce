#pragma once
/// @file replay_stats.hpp
/// What liod-replay reports of a run: every scan's status, timing and health folded into
/// constant-memory summaries (so peak RSS over a long recording is the estimator's), the peak RSS
/// after every minute of input, and the stats JSON built from them and the live policy's counters.

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry.hpp"
#include "liod/eval/streaming_summary.hpp"

namespace liod::tools {

/// The process's peak resident set size so far [MB].
double peak_rss_mb();

/// The count, mean, p50, p95, p99, max and exactness of a summary, as the stats JSON writes it.
nlohmann::json percentiles(const eval::StreamingSummary& s);

/// The per-scan series of a replay.
class ReplayStats {
 public:
  /// The per-scan series of the stats JSON's "stages".
  static constexpr std::array<const char*, 9> kStageNames = {
      "propagate_ms", "preprocess_ms",      "deskew_ms",    "downsample_ms", "update_ms",
      "map_ms",       "points_downsampled", "min_info_pos", "min_info_rot"};

  ReplayStats();

  /// One processed scan (LiveOdometrySink::on_scan).
  void add(const OdometryResult& r);

  /// Scans the filter updated (tracking or degenerate).
  [[nodiscard]] std::size_t updated() const { return n_updates_; }
  /// Of those, the degenerate ones.
  [[nodiscard]] std::size_t degenerate() const { return degenerate_; }

  /// What the run's input and outputs add to the stats JSON.
  struct Run {
    std::string input;
    std::size_t scans_in_input = 0;
    nlohmann::json input_reader;
    std::size_t poses_written = 0;
    std::size_t map_points_final = 0;
    double peak_rss_mb = 0.0;
    double wall_s = 0.0;
    std::size_t imu_implausible = 0;
  };

  /// The stats JSON (liod-replay --stats): these series, `run` and `live`'s counters.
  [[nodiscard]] nlohmann::json to_json(const Run& run, const LiveOdometry& live) const;

 private:
  /// Minutes of input the RSS-by-minute list is reserved for (it grows by one entry a minute).
  static constexpr std::size_t kReservedMinutes = 240;

  eval::StreamingSummary t_total_;
  std::array<eval::StreamingSummary, kStageNames.size()> t_stage_;
  std::map<std::string, std::size_t> status_count_;
  std::map<std::string, std::size_t> skip_count_;
  std::size_t max_map_ = 0;
  std::size_t degenerate_ = 0;
  std::size_t remapped_ = 0;  ///< scans with an axis left to the IMU
  Eigen::Vector3d degenerate_axis_ = Eigen::Vector3d::Zero();  ///< sum of |weak_pos_dir|
  std::size_t carved_ = 0;
  std::size_t zero_velocity_ = 0;  ///< scans taken as at rest (update.zero_velocity)
  std::size_t not_inserted_ = 0;
  double sum_iter_ = 0.0;
  double sum_corr_ = 0.0;
  std::size_t n_updates_ = 0;
  /// Peak RSS after every minute of input (LiDAR clock): whether memory stays bounded.
  std::vector<std::pair<double, double>> rss_by_minute_;
  StampNs first_stamp_ = 0;
};

}  // namespace liod::tools
