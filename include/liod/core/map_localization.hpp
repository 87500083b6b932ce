#pragma once
/// @file map_localization.hpp
/// Localisation on a prior map (issue 17): the state machine between LiveOdometry and Odometry
/// that decides when the estimate is on the map, and finds it there (relocalizer.hpp) when it is
/// not: at the start (around mapping.initial_position), after a reset, when tracking is lost, and
/// when a pose guess arrives (/initialpose).
///
///   relocalizing --(Relocalizer success)--> tracking --(lost_scans poor matches)--> relocalizing
///   relocalizing --(attempt lost)--> relocalizing (retried every retry_scans scans)
///   any --(request(guess), reset)--> relocalizing
///
/// While relocalizing, Odometry's updates are held (Odometry::hold_updates): each scan is still
/// deskewed and the state propagated with the IMU, so the odom frame stays continuous; the
/// relocaliser works on the held scan's points. Success moves the state onto the map with
/// Odometry::set_initial_pose (position and yaw; roll and pitch stay the gravity's): the
/// correction goes into map -> odom (REP-105), odom does not jump. A match quality below the
/// relocaliser's thresholds is "lost", never a guess.
///
/// Match quality while tracking: the fraction of the scan's downsampled points that found a
/// plane of the map (OdometryHealth::valid_correspondences / points_downsampled); a skipped scan
/// counts as 0.
///
/// Pure computation (no I/O, threads or clocks): driven by LiveOdometry on its caller's thread,
/// so the daemon and liod-replay see the same relocalisations. A relocalisation costs about
/// 0.1 s (the relocaliser's search structures over the loaded map) plus 0.15 s (the search,
/// 10 m and any yaw); it runs inside the scan's processing, and the stream's queues take up the
/// delay (the daemon marks it as housekeeping).

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "liod/core/odometry.hpp"
#include "liod/core/relocalizer.hpp"

namespace liod {

enum class LocalizationState : std::uint8_t {
  kOff,           ///< mapping.mode odometry, or relocalisation disabled: nothing is checked
  kRelocalizing,  ///< searching the map for the pose (updates held)
  kTracking,      ///< registered on the map
};
const char* to_string(LocalizationState s);

struct LocalizationConfig {
  /// Relocalise at all (mapping.relocalize); false: the initial pose is trusted, never checked.
  bool enabled = false;
  /// Search radius around the guess (the initial position, the last pose when lost) [m]; 0 =
  /// the whole loaded map (mapping.relocalize_radius).
  double search_radius_m = 10.0;
  /// Yaw searched around the guess's yaw [rad]; pi = any (mapping.relocalize_yaw_radius).
  double yaw_radius_rad = 3.141592653589793;
  /// Below this match fraction a tracked scan is poor (mapping.min_match_fraction).
  double min_match_fraction = 0.3;
  /// This many poor scans in a row: lost, relocalise (mapping.lost_scans).
  int lost_scans = 10;
  /// After a failed attempt, the next one this many scans later (a new view of the place).
  int retry_scans = 3;
  /// Maps whose horizontal extent is at most this use RelocalizerConfig::indoor() [m].
  double indoor_extent_m = 60.0;
};

/// What happened so far, for /diagnostics and the replay's stats.
struct LocalizationCounters {
  std::uint64_t attempts = 0;   ///< relocaliser runs
  std::uint64_t successes = 0;  ///< that found the pose
  std::uint64_t losses = 0;     ///< tracking -> relocalizing for poor matches
  std::uint64_t requests = 0;   ///< pose guesses received (request())
  /// The last attempt's verdict and quality (RelocalizationResult).
  bool last_success = false;
  double last_inlier_fraction = 0.0;
  double last_rms_m = 0.0;
  double last_ambiguity_ratio = 0.0;
  const char* last_reason = "";   ///< why the last attempt was lost (static text), "" on success
  StampNs last_attempt_ns = 0;    ///< scan end of the last attempt (sensor clock)
  StampNs tracking_since_ns = 0;  ///< scan end of the last success, 0 while not tracking
  double match_fraction = 0.0;    ///< of the last scan
  StampNs first_scan_ns = 0;      ///< end of the first scan with a pose (sensor clock)
  StampNs first_tracking_ns = 0;  ///< scan end of the first success, 0 before it
};

class MapLocalization {
 public:
  explicit MapLocalization(const LocalizationConfig& config);

  /// Before each bundle's Odometry::process: holds the updates while relocalizing.
  void before_scan(Odometry& odometry) const {
    odometry.hold_updates(state_ == LocalizationState::kRelocalizing);
  }
  /// After it: the match quality checked, or (relocalizing) an attempt on this scan.
  /// True when the state changed (for the caller's log).
  bool after_scan(Odometry& odometry, const OdometryResult& result);
  /// A pose guess (an operator's /initialpose, or the start): relocalise around it.
  void request(const RelocalizationGuess& guess);
  /// The estimator was re-initialised (it starts again at its last pose): relocalise there.
  void on_reset();

  [[nodiscard]] LocalizationState state() const { return state_; }
  [[nodiscard]] const LocalizationCounters& counters() const { return counters_; }

 private:
  void attempt(Odometry& odometry, const OdometryResult& result);

  LocalizationConfig config_;
  LocalizationState state_;
  LocalizationCounters counters_;
  std::optional<RelocalizationGuess> guess_;  // the pending request's, else around the state
  int poor_scans_ = 0;
  int scans_since_attempt_ = 0;
  bool attempted_ = false;  // since entering kRelocalizing
  std::vector<Eigen::Vector3f> map_;
  std::vector<Eigen::Vector3f> scan_imu_;
};

}  // namespace liod
