/// @file motion.cpp
/// Procedural ground-truth motions (drive, walk, handheld). Each is a smooth analytic pose
/// function of time sampled on a dense knot grid and turned into a cumulative B-spline, then
/// re-anchored so the spline's first pose is exactly the identity at the origin.

#include <algorithm>
#include <cmath>
#include <functional>
#include <initializer_list>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "liod/sim/trajectory.hpp"
#include "smootherstep.hpp"

namespace liod::sim {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kTwoPi = 2.0 * std::numbers::pi;

using detail::kSmootherstepPeakSlope;
using detail::smootherstep;
using detail::smootherstep_integral;
using detail::smootherstep_slope;

Eigen::Quaterniond from_yaw_pitch_roll(double yaw_rad, double pitch_rad, double roll_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
                            Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
                            Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()));
}

struct Pose {
  Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
};

/// Samples pose_at(t) at knots every dt_s and builds the spline, whose valid range starts at
/// t = 0 ns. Control pose i samples the function at (i - 2) dt: pose_at is at rest for t <= 0, so
/// the first three control poses coincide and the spline starts exactly at rest (zero velocity,
/// acceleration and angular rate), delayed by one knot. The result is re-anchored so its first
/// pose is exactly the identity.
Trajectory spline_from_function(double duration_s, double dt_s,
                                const std::function<Pose(double)>& pose_at) {
  const StampNs dt_ns = from_seconds(dt_s);
  const auto segments =
      static_cast<std::size_t>(std::max(1.0, std::ceil(duration_s / dt_s - 1e-9)));
  const std::size_t n = segments + 3;
  std::vector<Eigen::Quaterniond> rotations;
  std::vector<Eigen::Vector3d> positions;
  rotations.reserve(n);
  positions.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t_s = to_seconds((static_cast<StampNs>(i) - 2) * dt_ns);
    const Pose pose = pose_at(t_s);
    rotations.push_back(pose.q);
    positions.push_back(pose.p);
  }
  const Trajectory raw = Trajectory::from_control_poses(-dt_ns, dt_ns, rotations, positions);
  const KinematicState start = raw.evaluate(raw.start_ns());
  return raw.transformed(start.pose().isometry().inverse());
}

/// A planar path made of straight pieces and turns. A turn of total angle Theta over length L has
/// curvature kappa(l) = Theta / L (1 - cos(2 pi l / L)): it starts and ends with zero curvature
/// and zero curvature rate, so heading rate and its derivative stay continuous.
class PlanarPath {
 public:
  struct Point {
    Eigen::Vector2d xy = Eigen::Vector2d::Zero();
    double heading_rad = 0.0;
    double curvature_per_m = 0.0;  ///< signed, > 0 turning left
  };

  void add_straight(double length_m) { add_piece(length_m, 0.0); }
  void add_turn(double length_m, double angle_rad) { add_piece(length_m, angle_rad); }
  double length_m() const { return pieces_.empty() ? 0.0 : pieces_.back().s0 + pieces_.back().len; }
  double end_heading_rad() const {
    return pieces_.empty() ? 0.0 : pieces_.back().heading0 + pieces_.back().angle;
  }

  /// Point at arc length s [m] (clamped below at 0; extends straight beyond the end).
  Point at(double s_m) const {
    Point out;
    if (pieces_.empty()) return out;
    s_m = std::max(s_m, 0.0);
    auto it = std::upper_bound(pieces_.begin(), pieces_.end(), s_m,
                               [](double s, const Piece& p) { return s < p.s0; });
    const Piece& piece = *(it - 1);
    const double l = s_m - piece.s0;
    if (piece.angle == 0.0 || l >= piece.len) {
      const double heading = piece.heading0 + piece.angle;
      const double run = piece.angle == 0.0 ? l : l - piece.len;
      const Eigen::Vector2d start = piece.angle == 0.0 ? piece.xy0 : turn_end(piece);
      out.xy = start + run * Eigen::Vector2d(std::cos(heading), std::sin(heading));
      out.heading_rad = heading;
      return out;
    }
    out.xy = piece.xy0 + turn_displacement(piece, l);
    out.heading_rad = turn_heading(piece, l);
    out.curvature_per_m = piece.angle / piece.len * (1.0 - std::cos(kTwoPi * l / piece.len));
    return out;
  }

 private:
  struct Piece {
    double s0 = 0.0;
    double len = 0.0;
    double angle = 0.0;  ///< 0 for a straight
    double heading0 = 0.0;
    Eigen::Vector2d xy0 = Eigen::Vector2d::Zero();
  };

  static double turn_heading(const Piece& p, double l) {
    const double x = l / p.len;
    return p.heading0 + p.angle * (x - std::sin(kTwoPi * x) / kTwoPi);
  }
  /// Integral of (cos, sin)(heading) over [0, l] by composite Simpson (error ~1e-9 m here).
  static Eigen::Vector2d turn_displacement(const Piece& p, double l) {
    constexpr int kIntervals = 128;
    const double h = l / kIntervals;
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    for (int k = 0; k <= kIntervals; ++k) {
      const double w = (k == 0 || k == kIntervals) ? 1.0 : (k % 2 == 1 ? 4.0 : 2.0);
      const double th = turn_heading(p, h * k);
      sum += w * Eigen::Vector2d(std::cos(th), std::sin(th));
    }
    return sum * (h / 3.0);
  }
  static Eigen::Vector2d turn_end(const Piece& p) { return p.xy0 + turn_displacement(p, p.len); }

  void add_piece(double len, double angle) {
    Piece p;
    p.len = std::max(len, 1e-3);
    p.angle = angle;
    if (!pieces_.empty()) {
      const Piece& prev = pieces_.back();
      p.s0 = prev.s0 + prev.len;
      p.heading0 = prev.heading0 + prev.angle;
      p.xy0 = prev.angle == 0.0
                  ? Eigen::Vector2d(prev.xy0 + prev.len * Eigen::Vector2d(std::cos(prev.heading0),
                                                                          std::sin(prev.heading0)))
                  : turn_end(prev);
    }
    pieces_.push_back(p);
  }

  std::vector<Piece> pieces_;
};

/// A speed profile in time made of phases that move from speed va to vb with the quintic
/// smoothstep (continuous acceleration and jerk), or hold a constant speed.
class SpeedProfile {
 public:
  struct State {
    double s_m = 0.0;
    double v_mps = 0.0;
    double a_mps2 = 0.0;
  };

  void add(double duration_s, double v_start_mps, double v_end_mps) {
    Phase ph;
    ph.duration = std::max(duration_s, 1e-6);
    ph.va = v_start_mps;
    ph.vb = v_end_mps;
    if (!phases_.empty()) {
      const Phase& prev = phases_.back();
      ph.t0 = prev.t0 + prev.duration;
      ph.s0 = prev.s0 + distance(prev, prev.duration);
    }
    phases_.push_back(ph);
  }
  /// Adds a transition with peak acceleration a_peak; returns the distance it covers [m].
  double add_transition(double v_start_mps, double v_end_mps, double a_peak_mps2) {
    const double duration =
        kSmootherstepPeakSlope * std::abs(v_end_mps - v_start_mps) / a_peak_mps2;
    if (duration <= 0.0) return 0.0;
    add(duration, v_start_mps, v_end_mps);
    return 0.5 * duration * (v_start_mps + v_end_mps);
  }
  double end_s() const {
    return phases_.empty() ? 0.0 : phases_.back().t0 + phases_.back().duration;
  }

  /// State at time t [s]; at rest at s = 0 before the first phase, constant speed after the last.
  State at(double t_s) const {
    State out;
    if (phases_.empty() || t_s <= 0.0) return out;
    auto it = std::upper_bound(phases_.begin(), phases_.end(), t_s,
                               [](double t, const Phase& p) { return t < p.t0; });
    const Phase& ph = *(it - 1);
    const double tau = t_s - ph.t0;
    if (tau >= ph.duration) {
      out.s_m = ph.s0 + distance(ph, ph.duration) + ph.vb * (tau - ph.duration);
      out.v_mps = ph.vb;
      return out;
    }
    const double x = tau / ph.duration;
    out.s_m = ph.s0 + distance(ph, tau);
    out.v_mps = ph.va + (ph.vb - ph.va) * smootherstep(x);
    out.a_mps2 = (ph.vb - ph.va) / ph.duration * smootherstep_slope(x);
    return out;
  }

 private:
  struct Phase {
    double t0 = 0.0;
    double duration = 0.0;
    double s0 = 0.0;
    double va = 0.0;
    double vb = 0.0;
  };
  static double distance(const Phase& p, double tau) {
    return p.va * tau + (p.vb - p.va) * p.duration * smootherstep_integral(tau / p.duration);
  }
  std::vector<Phase> phases_;
};

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

// ---------------------------------------------------------------------------------------------
// Drive: a street grid whose heading is always +x or +-y (each turn to +-y is followed by the
// turn back to +x), so x never decreases and the route cannot cross itself; parallel streets are
// at least one straight run (>= 40 m) apart.

constexpr double kDriveKnotS = 0.05;
constexpr double kDriveMinRunM = 40.0;
constexpr double kDriveMaxRunM = 150.0;
constexpr double kDriveAccelPeakMps2 = 1.8;
constexpr double kDriveYawRatePeakRadps = 0.45;
constexpr double kDrivePitchPerAccel = 0.008;  ///< body pitch per longitudinal accel [rad/(m/s^2)]
constexpr double kDriveRollPerAccel = 0.010;   ///< body roll per lateral accel [rad/(m/s^2)]
constexpr double kDrivePivotBelowSensorM = 1.3;  ///< body roll/pitch centre below the sensor [m]

/// A car body on a planar path driven with a speed profile: heading along the path, pitch from
/// braking and accelerating, roll from cornering, small road vibration faded in with speed.
class DriveBody {
 public:
  DriveBody(const PlanarPath& path, const SpeedProfile& speed, std::mt19937_64& rng)
      : path_(path),
        speed_(speed),
        vib_phase_z_(uniform(rng, 0.0, kTwoPi)),
        vib_phase_p_(uniform(rng, 0.0, kTwoPi)),
        vib_phase_r_(uniform(rng, 0.0, kTwoPi)) {}

  Pose operator()(double t_s) const {
    const SpeedProfile::State st = speed_.at(t_s);
    const PlanarPath::Point pt = path_.at(st.s_m);
    const double a_lat = st.v_mps * st.v_mps * pt.curvature_per_m;
    const double fade = st.v_mps * st.v_mps / (st.v_mps * st.v_mps + 9.0);
    const double z_vib = fade * (0.0015 * std::sin(kTwoPi * 1.3 * t_s + vib_phase_z_) +
                                 0.0008 * std::sin(kTwoPi * 2.9 * t_s + vib_phase_z_ * 1.7));
    const double pitch = -kDrivePitchPerAccel * st.a_mps2 +
                         fade * 0.0008 * std::sin(kTwoPi * 1.1 * t_s + vib_phase_p_);
    const double roll =
        kDriveRollPerAccel * a_lat + fade * 0.0008 * std::sin(kTwoPi * 0.9 * t_s + vib_phase_r_);
    Pose pose;
    pose.q = from_yaw_pitch_roll(pt.heading_rad, pitch, roll);
    // The body tilts about a centre below the sensor, which moves the sensor slightly.
    const Eigen::Vector3d pivot(0.0, 0.0, kDrivePivotBelowSensorM);
    const Eigen::Vector3d tilt_offset =
        Eigen::AngleAxisd(pt.heading_rad, Eigen::Vector3d::UnitZ()) *
        (from_yaw_pitch_roll(0.0, pitch, roll) * pivot - pivot);
    pose.p = Eigen::Vector3d(pt.xy.x(), pt.xy.y(), z_vib) + tilt_offset;
    return pose;
  }

 private:
  const PlanarPath& path_;
  const SpeedProfile& speed_;
  double vib_phase_z_;
  double vib_phase_p_;
  double vib_phase_r_;
};

Trajectory make_drive(std::uint64_t seed, double duration_s, double speed_mps) {
  std::mt19937_64 rng(seed);
  PlanarPath path;
  SpeedProfile speed;
  double v_in = 0.0;
  double turn_sign = uniform(rng, 0.0, 1.0) < 0.5 ? 1.0 : -1.0;
  bool heading_x = true;
  const double horizon_s = duration_s + 5.0;
  while (speed.end_s() < horizon_s) {
    const double run_m = uniform(rng, kDriveMinRunM, kDriveMaxRunM);
    const double v_drawn = uniform(rng, 9.0, 12.0);
    const double v_cap = speed_mps > 0.0 ? speed_mps : v_drawn;
    const double v_turn = uniform(rng, 3.0, 4.5);
    // Peak yaw rate of the turn is v * pi / L for a 90 degree turn with the cosine profile.
    const double turn_m = kPi * v_turn / kDriveYawRatePeakRadps;
    // Highest cruise speed that still fits both transitions into the run (closed form of
    // 1.875 (2 v^2 - v_in^2 - v_out^2) / (2 a) = run).
    const double v_fit =
        std::sqrt(0.5 * (2.0 * kDriveAccelPeakMps2 * run_m / kSmootherstepPeakSlope + v_in * v_in +
                         v_turn * v_turn));
    const double v_top = std::max({std::min(v_cap, v_fit), v_in, v_turn});
    double covered = speed.add_transition(v_in, v_top, kDriveAccelPeakMps2);
    const double decel_m = kSmootherstepPeakSlope * std::abs(v_top * v_top - v_turn * v_turn) /
                           (2.0 * kDriveAccelPeakMps2);
    const double cruise_m = std::max(0.0, run_m - covered - decel_m);
    if (cruise_m > 0.0) speed.add(cruise_m / v_top, v_top, v_top);
    covered += cruise_m + speed.add_transition(v_top, v_turn, kDriveAccelPeakMps2);
    path.add_straight(covered);
    speed.add(turn_m / v_turn, v_turn, v_turn);
    path.add_turn(turn_m, turn_sign * 0.5 * kPi);
    if (heading_x) {
      heading_x = false;
      turn_sign = -turn_sign;  // the next turn goes back to +x
    } else {
      heading_x = true;
      turn_sign = uniform(rng, 0.0, 1.0) < 0.5 ? 1.0 : -1.0;
    }
    v_in = v_turn;
  }
  path.add_straight(1e4);  // runs on at constant speed if the profile is exceeded

  // Small road vibration, faded in with speed so the car is still at rest at the start.
  const DriveBody body(path, speed, rng);
  return spline_from_function(duration_s, kDriveKnotS, body);
}

// ---------------------------------------------------------------------------------------------
// Highway: accelerate from rest to the cruise speed (peak 2.5 m/s^2), then cruise on a path of
// long straights and gentle curves (3-10 degrees over 250-500 m).

constexpr double kHighwayAccelPeakMps2 = 2.5;
constexpr double kHighwayDefaultSpeedMps = 27.0;

Trajectory make_highway(std::uint64_t seed, double duration_s, double speed_mps) {
  std::mt19937_64 rng(seed);
  const double v = speed_mps > 0.0 ? speed_mps : kHighwayDefaultSpeedMps;
  SpeedProfile speed;
  speed.add_transition(0.0, v, kHighwayAccelPeakMps2);
  PlanarPath path;
  path.add_straight(uniform(rng, 300.0, 500.0));
  const double needed_m = v * (duration_s + 5.0) + 100.0;
  while (path.length_m() < needed_m) {
    const double sign = uniform(rng, 0.0, 1.0) < 0.5 ? 1.0 : -1.0;
    path.add_turn(uniform(rng, 250.0, 500.0), sign * uniform(rng, 3.0, 10.0) * kPi / 180.0);
    path.add_straight(uniform(rng, 200.0, 600.0));
  }
  path.add_straight(1e4);
  const DriveBody body(path, speed, rng);
  return spline_from_function(duration_s, kDriveKnotS, body);
}

// ---------------------------------------------------------------------------------------------
// Walk: laps of a closed loop (half straight, 180 degree turn, straight back, 180 degree turn,
// half straight) that always returns to the origin heading +x; each lap's straight length is
// random, so the area stays within about 20 x 8 m.

constexpr double kWalkKnotS = 0.05;
constexpr double kWalkTurnM = 12.0;
constexpr double kWalkStepM = 0.7;  ///< step length: head bob at v / step (~2 Hz)
constexpr double kWalkRampS = 2.0;
constexpr double kWalkGridS = 1e-3;

Trajectory make_walk(std::uint64_t seed, double duration_s, double speed_mps) {
  std::mt19937_64 rng(seed);
  const double side = uniform(rng, 0.0, 1.0) < 0.5 ? 1.0 : -1.0;
  const double v_drawn = uniform(rng, 1.3, 1.5);
  const double v_nominal = speed_mps > 0.0 ? speed_mps : v_drawn;
  const double phase_v1 = uniform(rng, 0.0, kTwoPi);
  const double phase_v2 = uniform(rng, 0.0, kTwoPi);
  const double phase_look = uniform(rng, 0.0, kTwoPi);
  const double phase_tilt = uniform(rng, 0.0, kTwoPi);
  auto speed_at = [&](double t_s) {
    return v_nominal * smootherstep(t_s / kWalkRampS) *
           (1.0 + 0.07 * std::sin(kTwoPi * t_s / 9.3 + phase_v1) +
            0.04 * std::sin(kTwoPi * t_s / 4.1 + phase_v2));
  };
  // Arc length by the trapezoid rule on a fine grid (error ~1e-9 m).
  const double horizon_s = duration_s + 1.0;
  const auto grid_n = static_cast<std::size_t>(std::ceil(horizon_s / kWalkGridS)) + 2;
  std::vector<double> arc(grid_n, 0.0);
  for (std::size_t k = 1; k < grid_n; ++k) {
    const double t = static_cast<double>(k) * kWalkGridS;
    arc[k] = arc[k - 1] + 0.5 * kWalkGridS * (speed_at(t - kWalkGridS) + speed_at(t));
  }
  auto arc_at = [&](double t_s) {
    if (t_s <= 0.0) return 0.0;
    const double x = t_s / kWalkGridS;
    const auto k = std::min(static_cast<std::size_t>(x), grid_n - 2);
    const double f = x - static_cast<double>(k);
    return arc[k] + f * (arc[k + 1] - arc[k]);
  };

  PlanarPath path;
  while (path.length_m() < arc.back() + 10.0) {
    const double straight = uniform(rng, 8.0, 12.0);
    path.add_straight(0.5 * straight);
    path.add_turn(kWalkTurnM, side * kPi);
    path.add_straight(straight);
    path.add_turn(kWalkTurnM, side * kPi);
    path.add_straight(0.5 * straight);
  }

  auto pose_at = [&](double t_s) {
    const double s = arc_at(t_s);
    const double amp = smootherstep(t_s / kWalkRampS);
    const PlanarPath::Point pt = path.at(s);
    const double step_phase = kTwoPi * s / kWalkStepM;  // one vertical bob per step
    const double sway_phase = 0.5 * step_phase;         // one lateral sway per stride
    const double bob_z = amp * 0.02 * std::sin(step_phase);
    const double sway_y = amp * 0.025 * std::sin(sway_phase);
    const double yaw = pt.heading_rad + amp * (0.03 * std::sin(sway_phase + 0.3) +
                                               0.06 * std::sin(kTwoPi * t_s / 13.0 + phase_look));
    const double pitch = amp * (0.015 * std::sin(step_phase + 0.5) +
                                0.03 * std::sin(kTwoPi * t_s / 7.7 + phase_tilt));
    const double roll = amp * 0.02 * std::sin(sway_phase);
    const Eigen::Vector2d left(-std::sin(pt.heading_rad), std::cos(pt.heading_rad));
    Pose pose;
    pose.q = from_yaw_pitch_roll(yaw, pitch, roll);
    pose.p = Eigen::Vector3d(pt.xy.x() + sway_y * left.x(), pt.xy.y() + sway_y * left.y(), bob_z);
    return pose;
  };
  return spline_from_function(duration_s, kWalkKnotS, pose_at);
}

// ---------------------------------------------------------------------------------------------
// Handheld: sums of sinusoids with seeded, mutually incommensurate frequencies and random
// phases, faded in from rest. The amplitudes of each position axis sum to less than the half
// box (2.0, 1.5, 0.75) m, so the motion stays in a 4 x 3 x 1.5 m box around the origin; the
// fast components give angular-rate peaks above 3 rad/s and acceleration peaks above 10 m/s^2.

constexpr double kHandheldKnotS = 0.025;
constexpr double kHandheldRampS = 1.5;

struct Sinusoid {
  double amplitude = 0.0;
  double frequency_hz = 0.0;
  double phase_rad = 0.0;
};

struct SinusoidSum {
  std::vector<Sinusoid> terms;
  double at(double t_s) const {
    double sum = 0.0;
    for (const Sinusoid& s : terms) {
      sum += s.amplitude * std::sin(kTwoPi * s.frequency_hz * t_s + s.phase_rad);
    }
    return sum;
  }
};

SinusoidSum random_sum(std::mt19937_64& rng,
                       std::initializer_list<std::pair<double, double>> spec) {
  SinusoidSum out;
  for (const auto& [amplitude, frequency_hz] : spec) {
    // +-10 % frequency jitter makes the frequencies incommensurate with each other.
    out.terms.push_back(
        Sinusoid{amplitude, frequency_hz * uniform(rng, 0.9, 1.1), uniform(rng, 0.0, kTwoPi)});
  }
  return out;
}

Trajectory make_handheld(std::uint64_t seed, double duration_s) {
  std::mt19937_64 rng(seed);
  // (amplitude [m or rad], frequency [Hz])
  const SinusoidSum x = random_sum(rng, {{0.9, 0.11}, {0.5, 0.29}, {0.15, 0.83}, {0.035, 2.6}});
  const SinusoidSum y = random_sum(rng, {{0.6, 0.13}, {0.4, 0.31}, {0.12, 0.97}, {0.035, 2.9}});
  const SinusoidSum z = random_sum(rng, {{0.3, 0.17}, {0.2, 0.43}, {0.08, 1.1}, {0.03, 3.1}});
  const SinusoidSum yaw = random_sum(rng, {{1.2, 0.05}, {0.5, 0.23}, {0.2, 1.3}});
  const SinusoidSum pitch = random_sum(rng, {{0.3, 0.19}, {0.12, 1.7}, {0.05, 3.3}});
  const SinusoidSum roll = random_sum(rng, {{0.25, 0.21}, {0.1, 1.9}, {0.05, 3.7}});
  auto pose_at = [&](double t_s) {
    const double amp = smootherstep(t_s / kHandheldRampS);
    Pose pose;
    pose.q = from_yaw_pitch_roll(amp * yaw.at(t_s), amp * pitch.at(t_s), amp * roll.at(t_s));
    pose.p = amp * Eigen::Vector3d(x.at(t_s), y.at(t_s), z.at(t_s));
    return pose;
  };
  return spline_from_function(duration_s, kHandheldKnotS, pose_at);
}

}  // namespace

bool parse_motion_kind(std::string_view name, MotionKind& out) {
  if (name == "drive") {
    out = MotionKind::kDrive;
  } else if (name == "walk") {
    out = MotionKind::kWalk;
  } else if (name == "handheld") {
    out = MotionKind::kHandheld;
  } else if (name == "highway") {
    out = MotionKind::kHighway;
  } else {
    return false;
  }
  return true;
}

std::string_view motion_kind_name(MotionKind kind) {
  switch (kind) {
    case MotionKind::kDrive:
      return "drive";
    case MotionKind::kWalk:
      return "walk";
    case MotionKind::kHandheld:
      return "handheld";
    case MotionKind::kHighway:
      return "highway";
  }
  return "unknown";
}

Trajectory make_motion(const MotionConfig& config) {
  const double duration_s =
      std::isfinite(config.duration_s) && config.duration_s > 0.0 ? config.duration_s : 1.0;
  const double speed =
      std::isfinite(config.speed_mps) && config.speed_mps > 0.0 ? config.speed_mps : 0.0;
  switch (config.kind) {
    case MotionKind::kDrive:
      return make_drive(config.seed, duration_s, speed);
    case MotionKind::kWalk:
      return make_walk(config.seed, duration_s, speed);
    case MotionKind::kHandheld:
      return make_handheld(config.seed, duration_s);
    case MotionKind::kHighway:
      return make_highway(config.seed, duration_s, speed);
  }
  return make_drive(config.seed, duration_s, speed);
}

}  // namespace liod::sim
