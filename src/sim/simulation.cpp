#include "liod/sim/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "smootherstep.hpp"

namespace liod::sim {
namespace {

double default_clearance(SceneKind kind) {
  switch (kind) {
    case SceneKind::kStreet:
      return 3.0;
    case SceneKind::kField:
    case SceneKind::kTunnel:
    case SceneKind::kHighway:
      return 3.0;
    case SceneKind::kRoom:
      return 0.8;
    case SceneKind::kCorridor:
      return 0.6;
  }
  return 2.0;
}

/// Pass B of SimulationConfig::pass: pass A's path (`motion`, without its rest) retimed from
/// rest at start_offset_s into it. Motion time s(t) = s0 +- w(t) with w' rising from 0 to 1 as a
/// quintic smoothstep over the ramp (so the start is at rest with zero acceleration), then 1:
/// the same poses in the same order, forwards to the path's end or (reverse, the body turned by
/// 180 degrees about z so that it faces the way it goes) backwards to its start. The retimed
/// poses, one per knot of `motion` up to the path's end, are fitted as a spline
/// (Trajectory::fit), which keeps it within millimetres of pass A's path.
Trajectory pass_motion(const Trajectory& motion, const SimulationConfig::Pass& pass) {
  const StampNs dt = motion.knot_spacing_ns();
  const StampNs s0 = motion.start_ns() + from_seconds(pass.start_offset_s);
  const double v0 = motion.evaluate(s0).v_world.norm();
  const double ramp_s = pass.ramp_s > 0.0 ? pass.ramp_s : std::clamp(v0 / 1.0, 1.0, 15.0);
  const Eigen::Quaterniond turn =
      pass.reverse
          ? Eigen::Quaterniond(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitZ()))
          : Eigen::Quaterniond::Identity();
  const double room_s =
      to_seconds(pass.reverse ? s0 - motion.start_ns() : motion.end_ns() - s0);  // path left
  std::vector<StampedPose> samples;
  for (StampNs t = 0;; t += dt) {
    const double ts = to_seconds(t);
    const double w = ts < ramp_s ? ramp_s * detail::smootherstep_integral(ts / ramp_s)
                                 : 0.5 * ramp_s + (ts - ramp_s);
    if (w > room_s && samples.size() >= 2) break;  // the path's end: stop at the last knot
    const double along = std::min(w, room_s);
    const StampNs s = s0 + (pass.reverse ? -from_seconds(along) : from_seconds(along));
    StampedPose p = motion.evaluate(s).pose();
    p.stamp_ns = t;
    p.q = (p.q * turn).normalized();
    samples.push_back(p);
  }
  return Trajectory::fit(samples, dt);
}

/// Positions along `traj` every 0.25 m (sampled every 50 ms) with their times: what the scene is
/// generated around.
void sample_path(const Trajectory& traj, std::vector<Eigen::Vector3d>& path,
                 std::vector<StampNs>& path_times) {
  const StampNs step = from_seconds(0.05);
  Eigen::Vector3d last(1e300, 0.0, 0.0);
  for (StampNs t = traj.start_ns(); t <= traj.end_ns(); t += step) {
    const Eigen::Vector3d p = traj.evaluate(t).p_world;
    if ((p - last).norm() >= 0.25) {
      path.push_back(p);
      path_times.push_back(t);
      last = p;
    }
  }
  path.push_back(traj.evaluate(traj.end_ns()).p_world);
  path_times.push_back(traj.end_ns());
}

/// A seed salt for pass B's sensor noise (0 for pass A, whose streams stay as they were).
std::uint64_t pass_salt(const SimulationConfig::Pass& pass) {
  if (!pass.active()) return 0;
  std::uint64_t bits = 0;
  std::memcpy(&bits, &pass.start_offset_s, sizeof bits);
  return (bits * 0x9E3779B97F4A7C15ULL) ^ (pass.reverse ? 0x52455645ULL : 0ULL);
}

}  // namespace

std::expected<Simulation, std::string> Simulation::create(const SimulationConfig& config) {
  Simulation sim;
  sim.config_ = std::make_unique<SimulationConfig>(config);
  const SimulationConfig& c = *sim.config_;

  LidarModel model;
  std::string error;
  if (!make_lidar_model(c.lidar, c.lidar_mode, model, error)) return std::unexpected(error);
  if (c.imu.rate_hz < 100.0 || c.imu.rate_hz > 1000.0) {
    return std::unexpected("imu rate " + std::to_string(c.imu.rate_hz) +
                           " Hz is out of range: allowed 100 - 1000 Hz");
  }
  if (c.rest_s < 0.0) return std::unexpected("rest period must be >= 0 s");
  if (c.world.agents < 0 || c.world.agents > 10000) {
    return std::unexpected("agents must be 0 - 10000");
  }
  if (!(c.world.foliage >= 0.0 && c.world.foliage <= 1.0)) {
    return std::unexpected("foliage density must be in [0, 1]");
  }
  if (!(c.world.rough_ground_m >= 0.0 && c.world.rough_ground_m <= 0.5)) {
    return std::unexpected("rough ground amplitude must be in [0, 0.5] m");
  }

  // Motion, shifted to start at start_ns (after the rest period).
  Trajectory motion;
  if (c.ground_truth_samples.empty()) {
    if (c.motion.duration_s <= 0.0) return std::unexpected("motion duration must be > 0 s");
    motion = make_motion(c.motion);
  } else {
    if (c.ground_truth_samples.size() < 4) {
      return std::unexpected("a ground-truth trajectory needs at least 4 poses");
    }
    std::vector<StampedPose> samples = c.ground_truth_samples;
    if (c.max_duration_s > 0.0) {
      const StampNs limit = samples.front().stamp_ns + from_seconds(c.max_duration_s);
      samples.erase(std::remove_if(samples.begin(), samples.end(),
                                   [&](const StampedPose& p) { return p.stamp_ns > limit; }),
                    samples.end());
      if (samples.size() < 4) return std::unexpected("max duration leaves fewer than 4 poses");
    }
    // Start at the origin, keeping the world's orientation (gravity stays along -z).
    const Eigen::Vector3d p0 = samples.front().p;
    for (StampedPose& p : samples) p.p -= p0;
    motion = Trajectory::fit(samples, from_seconds(c.knot_dt_s));
  }
  if (c.pass.active()) {
    if (!(c.pass.start_offset_s < motion.duration_s() - 0.5)) {
      return std::unexpected("pass start offset " + std::to_string(c.pass.start_offset_s) +
                             " s must lie at least 0.5 s before the motion's end (" +
                             std::to_string(motion.duration_s()) + " s)");
    }
    if (c.pass.reverse && c.pass.start_offset_s < 0.5) {
      return std::unexpected("a reverse pass needs a start offset of at least 0.5 s");
    }
    if (!(c.pass.ramp_s >= 0.0 && c.pass.ramp_s <= 60.0)) {
      return std::unexpected("pass ramp must be in [0, 60] s");
    }
  } else if (c.pass.start_offset_s < 0.0 || !std::isfinite(c.pass.start_offset_s)) {
    return std::unexpected("pass start offset must be >= 0 s");
  } else if (c.pass.reverse) {
    return std::unexpected("a reverse pass needs a start offset > 0 s");
  }
  // A rest period can only be prepended to a motion that starts (nearly) at rest: jumping from
  // rest to a recorded car's 9 m/s within a spline knot would be an unphysical acceleration.
  // Recorded motion that starts moving is used as is (the estimator then has to initialise on
  // the move). Pass A's trajectory defines the scene; pass B (starting at rest) its sensors.
  auto with_rest_if_at_rest = [&](const Trajectory& m, double& applied, std::string& note) {
    applied = c.rest_s;
    if (c.rest_s > 0.0) {
      const KinematicState s0 = m.evaluate(m.start_ns());
      if (s0.v_world.norm() > 0.05 || s0.omega_body.norm() > 0.05 || s0.a_world.norm() > 0.5) {
        applied = 0.0;
        note = "the motion starts moving (" + std::to_string(s0.v_world.norm()) +
               " m/s): no rest period prepended";
      }
    }
    Trajectory t = applied > 0.0 ? m.with_rest(applied) : m;
    return t.shifted(c.start_ns - t.start_ns());  // the sequence starts at start_ns
  };
  double rest_a = 0.0;
  std::string note_a;
  const Trajectory traj_a = with_rest_if_at_rest(motion, rest_a, note_a);
  if (c.pass.active()) {
    sim.trajectory_ = std::make_unique<Trajectory>(
        with_rest_if_at_rest(pass_motion(motion, c.pass), sim.applied_rest_s_, sim.rest_note_));
  } else {
    sim.applied_rest_s_ = rest_a;
    sim.rest_note_ = note_a;
    sim.trajectory_ = std::make_unique<Trajectory>(traj_a);
  }

  // Scene around pass A's path.
  std::vector<Eigen::Vector3d> path;
  std::vector<StampNs> path_times;
  sample_path(traj_a, path, path_times);
  SceneConfig sc;
  sc.kind = c.scene;
  sc.seed = c.seed;
  sc.clearance_m = c.clearance_m >= 0.0 ? c.clearance_m : default_clearance(c.scene);
  WorldConfig wc = c.world;
  wc.start_ns = sim.trajectory_->start_ns();
  wc.end_ns = sim.trajectory_->end_ns();
  GeneratedWorld world = generate_world(sc, wc, path, path_times);
  sim.scene_ = std::make_unique<Scene>(std::move(world.scene));
  sim.effects_ = std::make_unique<WorldEffects>(std::move(world.effects));
  sim.features_ = std::move(world.features);

  // Sensors: the first sweep starts with the sequence.
  ScanSimConfig lc;
  lc.model = std::move(model);
  lc.T_imu_lidar = c.T_imu_lidar;
  lc.noise = c.noise;
  lc.seed = c.seed ^ 0x4C49444152ULL ^ pass_salt(c.pass);  // "LIDAR"
  lc.first_sweep_ns = c.start_ns;
  sim.lidar_ = std::make_unique<ScanSimulator>(
      *sim.scene_, *sim.trajectory_, lc, sim.effects_->empty() ? nullptr : sim.effects_.get());
  sim.imu_ = simulate_imu(*sim.trajectory_, c.imu,
                          c.seed ^ 0x494D55ULL ^ pass_salt(c.pass));  // "IMU"
  return sim;
}

std::vector<StampedPose> Simulation::ground_truth() const {
  std::vector<StampedPose> out;
  out.reserve(imu_.samples.size());
  const StampNs offset = from_seconds(config_->imu.clock_offset_s);
  for (const ImuSample& s : imu_.samples)
    out.push_back(trajectory_->evaluate(s.stamp_ns - offset).pose());
  return out;
}

MotionSummary Simulation::motion_summary() const {
  MotionSummary m;
  m.duration_s = trajectory_->duration_s();
  const StampNs step = from_seconds(1.0 / config_->imu.rate_hz);
  Eigen::Vector3d prev = trajectory_->evaluate(trajectory_->start_ns()).p_world;
  for (StampNs t = trajectory_->start_ns(); t <= trajectory_->end_ns(); t += step) {
    const KinematicState s = trajectory_->evaluate(t);
    m.path_length_m += (s.p_world - prev).norm();
    prev = s.p_world;
    m.max_speed_mps = std::max(m.max_speed_mps, s.v_world.norm());
    m.max_angular_rate_radps = std::max(m.max_angular_rate_radps, s.omega_body.norm());
    m.max_accel_mps2 = std::max(m.max_accel_mps2, s.a_world.norm());
  }
  return m;
}

}  // namespace liod::sim
