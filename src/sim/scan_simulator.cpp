#include "liod/sim/scan_simulator.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace liod::sim {
namespace {

constexpr double kTwoPi = 2.0 * std::numbers::pi;

// SplitMix64 finaliser: a counter-based generator, so every ray draws from its own stream.
constexpr std::uint64_t mix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}

class RayRandom {
 public:
  RayRandom(std::uint64_t seed, std::uint64_t sweep, std::uint64_t ray)
      : state_(mix64(seed ^ mix64(sweep * 0x2545F4914F6CDD1DULL ^ mix64(ray)))) {}

  /// Uniform in [0, 1).
  double uniform() {
    state_ = mix64(state_);
    return static_cast<double>(state_ >> 11) * 0x1.0p-53;
  }
  /// Standard normal (Box-Muller).
  double normal() {
    const double u1 = 1.0 - uniform();  // (0, 1]
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(kTwoPi * u2);
  }

 private:
  std::uint64_t state_;
};

// Livox-style non-repetitive pattern: 4 lines, each sweeping the full elevation field of view with
// a fast oscillation while the pattern turns about z; the frequencies are incommensurate with each
// other and with the frame rate, so the pattern never repeats and coverage grows with time.
constexpr double kLivoxAzimuthHz = 13.0901699437;  // 10 Hz * (golden ratio - 0.5)
constexpr double kLivoxElevationHz = 617.2839506;

Eigen::Vector3d livox_direction(const LidarModel& m, std::uint64_t n, double t_s) {
  const int line = static_cast<int>(n % static_cast<std::uint64_t>(m.lines));
  const double phase = kTwoPi * line / m.lines;
  const double az = kTwoPi * kLivoxAzimuthHz * t_s + phase;
  const double s = 0.5 + 0.5 * std::sin(kTwoPi * kLivoxElevationHz * t_s + phase * 0.5);
  const double el =
      m.fov_min_elevation_rad + s * (m.fov_max_elevation_rad - m.fov_min_elevation_rad);
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

/// Salt of the foliage's per-ray random stream (kept apart from the noise stream, so the static
/// returns are the same with and without foliage).
constexpr std::uint64_t kFoliageSalt = 0x464F4C49414745ULL;  // "FOLIAGE"

/// Axis-aligned box with a slab test, for culling agents per sweep.
struct SweptBounds {
  Eigen::Vector3d min = Eigen::Vector3d::Constant(1e300);
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-1e300);

  void extend(const Eigen::Vector3d& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  bool empty() const { return (max.array() < min.array()).any(); }
  /// True when the ray meets the box within (t_min, t_max).
  bool hit(const Ray& ray, double t_min, double t_max) const {
    for (int i = 0; i < 3; ++i) {
      const double d = ray.direction[i];
      if (std::abs(d) < 1e-15) {
        if (ray.origin[i] < min[i] || ray.origin[i] > max[i]) return false;
        continue;
      }
      double t0 = (min[i] - ray.origin[i]) / d;
      double t1 = (max[i] - ray.origin[i]) / d;
      if (t0 > t1) std::swap(t0, t1);
      t_min = std::max(t_min, t0);
      t_max = std::min(t_max, t1);
      if (t_min > t_max) return false;
    }
    return true;
  }
  double distance(const Eigen::Vector3d& p) const {
    return (p - p.cwiseMax(min).cwiseMin(max)).norm();
  }
};

/// Bounds of an agent's primitive over [t0, t1] (sampled every 20 ms, padded for the motion
/// between samples); empty when it is inactive throughout.
SweptBounds agent_bounds(const Agent& a, StampNs t0, StampNs t1) {
  SweptBounds box;
  const StampNs step = 20'000'000;
  const double radius = a.half_extents.head<2>().norm();
  for (StampNs t = t0;; t += step) {
    const StampNs tc = std::min(t, t1);
    const Agent::State s = a.state(tc);
    if (s.active) {
      const Eigen::Vector3d c = s.T_world_agent.translation();
      const Eigen::Vector3d e(radius, radius, a.half_extents.z());
      box.extend(c - e);
      box.extend(c + e);
    }
    if (tc == t1) break;
  }
  if (!box.empty()) {
    // Between samples an agent moves at most speed * step (plus its turn, well inside 0.3 m).
    const double pad = 0.3 + a.speed_mps * to_seconds(step);
    box.min.array() -= pad;
    box.max.array() += pad;
  }
  return box;
}

/// One sweep's ray caster: casts rays given in the model's internal frame from the pose at their
/// firing time and collects the sweep's points, stats and (when asked) returns.
class SweepCaster {
 public:
  /// The simulator's effective range limits and noise [m].
  struct Limits {
    double min_range_m = 0.0;
    double max_range_m = 0.0;
    double range_sigma_m = 0.0;
  };

  /// `effects` may be null (a static world); `labels` (may be null) receives each point's label;
  /// [start, end] spans the sweep's firing times.
  SweepCaster(const Scene& scene, const Trajectory& trajectory, const ScanSimConfig& config,
              const Limits& limits, std::size_t k, StampNs start, LidarScan& scan,
              SweepStats& stats, std::vector<RayReturn>* returns, const WorldEffects* effects,
              std::vector<std::uint8_t>* labels, StampNs end)
      : scene_(scene),
        trajectory_(trajectory),
        config_(config),
        m_(config.model),
        limits_(limits),
        k_(k),
        start_(start),
        last_t_(start),
        scan_(scan),
        stats_(stats),
        returns_(returns),
        effects_(effects),
        labels_(labels) {
    if (effects_ == nullptr) return;
    // Agents that can be within range during this sweep, with their swept bounds.
    const Eigen::Vector3d p0 = trajectory_.evaluate(start).p_world;
    const double reach =
        limits_.max_range_m + (trajectory_.evaluate(end).p_world - p0).norm() + 2.0;
    for (std::size_t i = 0; i < effects_->agents.size(); ++i) {
      const SweptBounds box = agent_bounds(effects_->agents[i], start, end);
      if (!box.empty() && box.distance(p0) <= reach) candidates_.push_back({i, box});
    }
  }

  /// Casts one ray fired at `t`; `range_offset_m` is added to the reported range (Ouster beam
  /// origin).
  void cast(StampNs t, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
            double range_offset_m, std::uint16_t ring, std::uint64_t ray_index, std::uint64_t group,
            std::uint32_t beam) {
    ++stats_.rays;
    if (first_t_ < 0) first_t_ = t;
    last_t_ = t;
    const Eigen::Isometry3d& T = pose_at(t);
    Ray ray{T * origin, T.linear() * dir};
    Hit hit;
    const double max_s = limits_.max_range_m - range_offset_m + 4.0 * limits_.range_sigma_m;
    bool found = scene_.intersect(ray, 1e-6, max_s, hit);
    PointLabel label = PointLabel::kStatic;
    double leaf_cos = 1.0;
    if (effects_ != nullptr) {
      found = cast_effects(ray, t, max_s, ray_index, found, hit, label, leaf_cos);
    }
    if (!found) {
      ++stats_.out_of_range;
      return;
    }
    RayRandom rng(config_.seed, k_, ray_index);
    const double cos_inc =
        label == PointLabel::kFoliage ? leaf_cos : std::abs(hit.normal.dot(ray.direction));
    if (cos_inc < 0.02 || rng.uniform() < config_.noise.dropout_probability) {
      ++stats_.dropped_noise;
      return;
    }
    double range = hit.distance + range_offset_m + limits_.range_sigma_m * rng.normal();
    range = std::round(range / m_.range_resolution_m) * m_.range_resolution_m;
    if (range < limits_.min_range_m || range > limits_.max_range_m) {
      ++stats_.out_of_range;
      return;
    }
    const Eigen::Vector3d p_internal = origin + (range - range_offset_m) * dir;
    const Eigen::Vector3d p = m_.T_output_internal * p_internal;
    LidarPoint pt;
    pt.x = static_cast<float>(p.x());
    pt.y = static_cast<float>(p.y());
    pt.z = static_cast<float>(p.z());
    pt.intensity = static_cast<float>(std::round(255.0 * hit.reflectivity * cos_inc));
    pt.offset_ns = static_cast<std::uint32_t>(t - start_);
    pt.ring = ring;
    scan_.points.push_back(pt);
    if (returns_ != nullptr) returns_->push_back(RayReturn{group, beam, t, range, pt.intensity});
    if (labels_ != nullptr) labels_->push_back(static_cast<std::uint8_t>(label));
    ++stats_.returns;
    if (label == PointLabel::kAgent) ++stats_.agent_returns;
    if (label == PointLabel::kFoliage) ++stats_.foliage_returns;
  }

  /// Time of the sweep's first ray (-1 before any) and of its last (the nominal start before any).
  [[nodiscard]] StampNs first_t() const { return first_t_; }
  [[nodiscard]] StampNs last_t() const { return last_t_; }

 private:
  /// The effects on a ray whose static hit (when `found`) is `hit`: rough ground moves a ground
  /// hit onto the height field, a nearer agent or foliage return replaces it. Returns whether
  /// anything was hit; sets the label and, for foliage, the leaf's incidence cosine.
  bool cast_effects(const Ray& ray, StampNs t, double max_s, std::uint64_t ray_index, bool found,
                    Hit& hit, PointLabel& label, double& leaf_cos) const {
    const WorldEffects& fx = *effects_;
    if (found && fx.rough_ground.enabled() && fx.rough_ground.is_ground(hit.primitive_id)) {
      hit.distance = fx.rough_ground_hit(ray, hit.distance, hit.normal);
    }
    double best = found ? hit.distance : max_s;
    for (const Candidate& c : candidates_) {
      if (!c.bounds.hit(ray, 1e-6, best)) continue;
      Hit h;
      if (fx.agents[c.index].intersect(ray, t, 1e-6, best, h)) {
        hit = h;
        best = h.distance;
        found = true;
        label = PointLabel::kAgent;
      }
    }
    if (fx.foliage_volumes.empty()) return found;
    RayRandom rng(config_.seed ^ kFoliageSalt, k_, ray_index);
    double cursor = 1e-6;
    Hit entry;
    while (cursor < best && fx.foliage.intersect(ray, cursor, best, entry)) {
      double t_in = 0.0;
      double t_out = 0.0;
      if (!fx.foliage_span(entry.primitive_id, ray, cursor, t_in, t_out)) break;
      const FoliageVolume& v = fx.foliage_volumes[entry.primitive_id];
      // Beer-Lambert: the free path inside the volume is exponential with mean 1 / extinction.
      const double depth = -std::log(1.0 - rng.uniform()) / v.extinction_per_m;
      if (t_in + depth < std::min(t_out, best)) {
        hit.distance = t_in + depth;
        hit.reflectivity = v.reflectivity;
        hit.normal = -ray.direction;
        hit.primitive_id = entry.primitive_id;
        leaf_cos = 0.2 + 0.8 * rng.uniform();  // a leaf or blade at a random angle
        label = PointLabel::kFoliage;
        return true;
      }
      cursor = std::max(t_out, std::nextafter(t_in, 1e300));
    }
    return found;
  }

  /// Pose cache: consecutive rays often share a firing time (an Ouster column).
  const Eigen::Isometry3d& pose_at(StampNs t) {
    if (!have_cache_ || t != cached_t_) {
      const KinematicState s = trajectory_.evaluate(t);
      Eigen::Isometry3d T_world_imu = Eigen::Isometry3d::Identity();
      T_world_imu.linear() = s.q_world_body.toRotationMatrix();
      T_world_imu.translation() = s.p_world;
      T_world_internal_ = T_world_imu * config_.T_imu_lidar * m_.T_output_internal;
      cached_t_ = t;
      have_cache_ = true;
    }
    return T_world_internal_;
  }

  const Scene& scene_;
  const Trajectory& trajectory_;
  const ScanSimConfig& config_;
  const LidarModel& m_;
  Limits limits_;
  std::size_t k_;
  StampNs start_;
  StampNs first_t_ = -1;
  StampNs last_t_;
  LidarScan& scan_;
  SweepStats& stats_;
  std::vector<RayReturn>* returns_;
  const WorldEffects* effects_ = nullptr;
  std::vector<std::uint8_t>* labels_ = nullptr;
  struct Candidate {
    std::size_t index;
    SweptBounds bounds;
  };
  std::vector<Candidate> candidates_;
  StampNs cached_t_ = -1;
  bool have_cache_ = false;
  Eigen::Isometry3d T_world_internal_ = Eigen::Isometry3d::Identity();
};

/// Casts a spinning LiDAR's sweep k, [start, next_start): its firing groups (a fixed count per
/// sweep for an Ouster, those starting in the interval otherwise), every beam of each.
void cast_spinning(const ScanSimConfig& config, double sweep_period_ns, std::size_t k,
                   StampNs start, StampNs next_start, LidarScan& scan, SweepCaster& caster) {
  const LidarModel& m = config.model;
  const double rev_ns = sweep_period_ns;
  const double ccw = m.clockwise ? -1.0 : 1.0;
  const std::size_t nb = m.beams.size();
  std::uint64_t g_begin = 0;
  std::uint64_t g_end = 0;
  if (m.groups_per_sweep > 0) {
    g_begin = static_cast<std::uint64_t>(k) * static_cast<std::uint64_t>(m.groups_per_sweep);
    g_end = g_begin + static_cast<std::uint64_t>(m.groups_per_sweep);
  } else {
    const double rel0 = static_cast<double>(start - config.first_sweep_ns);
    const double rel1 = static_cast<double>(next_start - config.first_sweep_ns);
    g_begin = static_cast<std::uint64_t>(std::ceil(rel0 / m.group_period_ns));
    g_end = static_cast<std::uint64_t>(std::ceil(rel1 / m.group_period_ns));
  }
  scan.points.reserve((g_end - g_begin) * nb);
  for (std::uint64_t g = g_begin; g < g_end; ++g) {
    // Group time on the global firing grid (kept exact over long sequences).
    const double group_rel_ns = static_cast<double>(g) * m.group_period_ns;
    const StampNs t_group =
        config.first_sweep_ns + static_cast<StampNs>(std::llround(group_rel_ns));
    for (std::size_t b = 0; b < nb; ++b) {
      const Beam& beam = m.beams[b];
      const StampNs t = t_group + beam.time_offset_ns;
      // Head angle: Ouster reports the encoder angle of the column; a Velodyne turns
      // continuously, so each firing sees its own angle.
      double head;
      if (m.groups_per_sweep > 0) {
        head = kTwoPi * static_cast<double>(g % static_cast<std::uint64_t>(m.groups_per_sweep)) /
               m.groups_per_sweep;
      } else {
        head = kTwoPi * std::fmod(group_rel_ns + beam.time_offset_ns, rev_ns) / rev_ns;
      }
      const double theta_e = ccw * head;
      const double theta = theta_e + beam.azimuth_offset_rad;
      const double ce = std::cos(beam.elevation_rad);
      const Eigen::Vector3d dir(std::cos(theta) * ce, std::sin(theta) * ce,
                                std::sin(beam.elevation_rad));
      const double n = m.beam_origin_offset_m;
      const Eigen::Vector3d origin(n * std::cos(theta_e), n * std::sin(theta_e), 0.0);
      caster.cast(t, origin, dir, n, m.ring_of_beam[b], g * nb + b, g,
                  static_cast<std::uint32_t>(b));
    }
  }
}

/// Casts a Livox sweep k: its share of the non-repetitive pattern's points.
void cast_livox(const ScanSimConfig& config, std::size_t k, LidarScan& scan, SweepCaster& caster) {
  const LidarModel& m = config.model;
  const double dt_ns = 1e9 / m.points_per_second;
  const auto per_sweep =
      static_cast<std::uint64_t>(std::llround(m.points_per_second / m.frame_rate_hz));
  const std::uint64_t n0 = static_cast<std::uint64_t>(k) * per_sweep;
  scan.points.reserve(per_sweep);
  for (std::uint64_t n = n0; n < n0 + per_sweep; ++n) {
    const double rel_ns = static_cast<double>(n) * dt_ns;
    const StampNs t = config.first_sweep_ns + static_cast<StampNs>(std::llround(rel_ns));
    const Eigen::Vector3d dir = livox_direction(m, n, rel_ns * 1e-9);
    caster.cast(t, Eigen::Vector3d::Zero(), dir, 0.0,
                static_cast<std::uint16_t>(n % static_cast<std::uint64_t>(m.lines)), n, n,
                static_cast<std::uint32_t>(n % static_cast<std::uint64_t>(m.lines)));
  }
}

}  // namespace

ScanSimulator::ScanSimulator(const Scene& scene, const Trajectory& trajectory, ScanSimConfig config,
                             const WorldEffects* effects)
    : scene_(scene), trajectory_(trajectory), config_(std::move(config)), effects_(effects) {
  const LidarModel& m = config_.model;
  sweep_period_ns_ = 1e9 / m.frame_rate_hz;
  range_sigma_m_ =
      config_.noise.range_sigma_m >= 0.0 ? config_.noise.range_sigma_m : m.range_sigma_m;
  min_range_m_ = config_.noise.min_range_m >= 0.0 ? config_.noise.min_range_m : m.min_range_m;
  max_range_m_ = config_.noise.max_range_m >= 0.0 ? config_.noise.max_range_m : m.max_range_m;
}

std::size_t ScanSimulator::num_sweeps() const {
  const double avail = static_cast<double>(trajectory_.end_ns() - config_.first_sweep_ns);
  if (avail <= 0.0) return 0;
  // The last firing of a sweep happens before the next sweep's start.
  return static_cast<std::size_t>(std::floor(avail / sweep_period_ns_));
}

StampNs ScanSimulator::sweep_start_ns(std::size_t k) const {
  return config_.first_sweep_ns +
         static_cast<StampNs>(std::llround(static_cast<double>(k) * sweep_period_ns_));
}

LidarScan ScanSimulator::sweep(std::size_t k, SweepStats* stats_out) const {
  return sweep(k, stats_out, nullptr);
}

LidarScan ScanSimulator::sweep(std::size_t k, SweepStats* stats_out,
                               std::vector<RayReturn>* returns) const {
  return sweep(k, stats_out, returns, nullptr);
}

LidarScan ScanSimulator::sweep(std::size_t k, SweepStats* stats_out,
                               std::vector<RayReturn>* returns,
                               std::vector<std::uint8_t>* labels) const {
  LidarScan scan;
  SweepStats stats;
  const StampNs start = sweep_start_ns(k);
  // A sweep's firings lie in [start, next start] (Livox: its share of the pattern, likewise).
  SweepCaster caster(
      scene_, trajectory_, config_,
      {.min_range_m = min_range_m_, .max_range_m = max_range_m_, .range_sigma_m = range_sigma_m_},
      k, start, scan, stats, returns, effects_, labels, sweep_start_ns(k + 1));
  if (config_.model.pattern == LidarPattern::kSpinning) {
    cast_spinning(config_, sweep_period_ns_, k, start, sweep_start_ns(k + 1), scan, caster);
  } else {
    cast_livox(config_, k, scan, caster);
  }

  // Offsets are relative to the first firing of the sweep.
  scan.start_ns = caster.first_t() >= 0 ? caster.first_t() : start;
  const auto shift = static_cast<std::uint32_t>(scan.start_ns - start);
  for (LidarPoint& p : scan.points) p.offset_ns -= shift;
  scan.end_ns = caster.last_t();
  if (stats_out != nullptr) *stats_out = stats;
  return scan;
}

}  // namespace liod::sim
