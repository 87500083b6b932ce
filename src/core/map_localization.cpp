#include "liod/core/map_localization.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <unordered_set>
#include <utility>

namespace liod {
namespace {

/// The points kept one per cube of side `cell` (the first in each), within `radius` of `centre`
/// horizontally (all with radius <= 0).
void thin_map(std::vector<Eigen::Vector3f>& points, float cell, const Eigen::Vector3f& centre,
              float radius) {
  std::unordered_set<std::uint64_t> seen;
  seen.reserve(points.size());
  const float inv = 1.0F / cell;
  std::size_t kept = 0;
  for (const Eigen::Vector3f& p : points) {
    if (radius > 0.0F && (p - centre).head<2>().squaredNorm() > radius * radius) continue;
    const auto key = [inv](float v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v * inv)) & 0x1FFFFF);
    };
    const std::uint64_t k = key(p.x()) | key(p.y()) << 21U | key(p.z()) << 42U;
    if (seen.insert(k).second) points[kept++] = p;
  }
  points.resize(kept);
}

/// The relocaliser's reason as static text (its string does not outlive the attempt).
const char* reason_text(const std::string& reason) {
  static constexpr std::array<std::pair<const char*, const char*>, 6> kReasons{{
      {"inlier fraction", "too few points on the map's planes"},
      {"inlier RMS", "points too far from the map's planes"},
      {"ambiguous", "ambiguous: another place matches as well"},
      {"too few scan points", "too few scan points in range"},
      {"search region too large", "search region too large"},
      {"points near the guess", "too few map points near the guess"},
  }};
  for (const auto& [prefix, text] : kReasons) {
    if (reason.find(prefix) != std::string::npos) return text;
  }
  return "no hypothesis";
}

double yaw_of(const Eigen::Matrix3d& R) {
  return std::atan2(R(1, 0), R(0, 0));
}

}  // namespace

const char* to_string(LocalizationState s) {
  switch (s) {
    case LocalizationState::kOff:
      return "off";
    case LocalizationState::kRelocalizing:
      return "relocalizing";
    case LocalizationState::kTracking:
      return "tracking";
  }
  return "unknown";
}

MapLocalization::MapLocalization(const LocalizationConfig& config)
    : config_(config),
      state_(config.enabled ? LocalizationState::kRelocalizing : LocalizationState::kOff) {}

void MapLocalization::request(const RelocalizationGuess& guess) {
  ++counters_.requests;
  if (state_ == LocalizationState::kOff) return;
  guess_ = guess;
  state_ = LocalizationState::kRelocalizing;
  attempted_ = false;
  counters_.tracking_since_ns = 0;
}

void MapLocalization::on_reset() {
  if (state_ == LocalizationState::kOff) return;
  state_ = LocalizationState::kRelocalizing;
  attempted_ = false;
  poor_scans_ = 0;
  counters_.tracking_since_ns = 0;
}

bool MapLocalization::after_scan(Odometry& odometry, const OdometryResult& result) {
  if (state_ == LocalizationState::kOff || !result.has_pose) return false;
  if (counters_.first_scan_ns == 0) counters_.first_scan_ns = result.stamp_ns;
  if (state_ == LocalizationState::kRelocalizing) {
    // Only a scan that was deskewed (held after its points were prepared; not the scan that
    // initialised the state, nor one skipped before) can be searched with.
    if (result.health.points_downsampled == 0) return false;
    if (attempted_ && ++scans_since_attempt_ < config_.retry_scans) return false;
    attempt(odometry, result);
    return state_ != LocalizationState::kRelocalizing;
  }
  const OdometryHealth& h = result.health;
  const bool updated =
      h.status == OdometryStatus::kTracking || h.status == OdometryStatus::kDegenerate;
  counters_.match_fraction =
      updated && h.points_downsampled > 0
          ? static_cast<double>(h.valid_correspondences) / static_cast<double>(h.points_downsampled)
          : 0.0;
  if (counters_.match_fraction >= config_.min_match_fraction) {
    poor_scans_ = 0;
    return false;
  }
  if (++poor_scans_ < config_.lost_scans) return false;
  ++counters_.losses;
  poor_scans_ = 0;
  guess_.reset();  // around the last pose
  state_ = LocalizationState::kRelocalizing;
  attempted_ = false;
  counters_.tracking_since_ns = 0;
  return true;
}

/// One relocalisation on this (held) scan: its points into the IMU frame, the map thinned to the
/// relocaliser's resolution around the guess, the search; success moves the state onto the map.
void MapLocalization::attempt(Odometry& odometry, const OdometryResult& result) {
  attempted_ = true;
  scans_since_attempt_ = 0;
  ++counters_.attempts;
  counters_.last_attempt_ns = result.stamp_ns;
  const NavState& x = result.state;
  RelocalizationGuess guess;
  if (guess_) {
    guess = *guess_;
  } else {
    guess.position = x.p_world_imu;
    guess.radius_m = config_.search_radius_m;
    guess.yaw_rad = yaw_of(x.R_world_imu);
    guess.yaw_radius_rad = config_.yaw_radius_rad;
  }
  const bool whole_map = !guess_ && config_.search_radius_m <= 0.0;

  odometry.map_points(map_);
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& p : map_) box.extend(p);
  const Eigen::Vector3f extent =
      map_.empty() ? Eigen::Vector3f(Eigen::Vector3f::Zero()) : Eigen::Vector3f(box.sizes());
  const bool indoor = std::max(extent.x(), extent.y()) <= config_.indoor_extent_m;
  const RelocalizerConfig rc = indoor ? RelocalizerConfig::indoor() : RelocalizerConfig{};
  const float reach = static_cast<float>(guess.radius_m + rc.max_range_m + 2.0 * rc.coarse_cell_m);
  thin_map(map_, indoor ? 0.25F : 0.5F, guess.position.cast<float>(), whole_map ? 0.0F : reach);

  auto reloc = Relocalizer::create(map_, rc);
  RelocalizationResult res;
  if (!reloc) {
    res.reason = "the map has too few points near the guess";
  } else {
    // The held scan's points, LiDAR -> IMU frame.
    const std::span<const Eigen::Vector3f> lidar = odometry.last_scan_lidar();
    const Eigen::Matrix3f R = x.R_imu_lidar.cast<float>();
    const Eigen::Vector3f t = x.t_imu_lidar.cast<float>();
    scan_imu_.resize(lidar.size());
    for (std::size_t i = 0; i < lidar.size(); ++i) scan_imu_[i] = R * lidar[i] + t;
    res = reloc->localize(scan_imu_, Eigen::Quaterniond(x.R_world_imu),
                          whole_map ? std::nullopt : std::optional<RelocalizationGuess>(guess),
                          x.p_world_imu.z());
  }
  counters_.last_success = res.success();
  counters_.last_inlier_fraction = res.inlier_fraction;
  counters_.last_rms_m = res.rms_m;
  counters_.last_ambiguity_ratio = res.ambiguity_ratio;
  counters_.last_reason = res.success() ? "" : reason_text(res.reason);
  if (!res.success()) return;
  ++counters_.successes;
  odometry.set_initial_pose(res.world_T_body.translation(), yaw_of(res.world_T_body.linear()));
  guess_.reset();
  state_ = LocalizationState::kTracking;
  poor_scans_ = 0;
  counters_.tracking_since_ns = result.stamp_ns;
  if (counters_.first_tracking_ns == 0) counters_.first_tracking_ns = result.stamp_ns;
  odometry.hold_updates(false);
}

}  // namespace liod
