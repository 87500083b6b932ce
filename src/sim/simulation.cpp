#include "liod/sim/simulation.hpp"

#include <algorithm>
#include <cmath>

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
  // A rest period can only be prepended to a motion that starts (nearly) at rest: jumping from
  // rest to a recorded car's 9 m/s within a spline knot would be an unphysical acceleration.
  // Recorded motion that starts moving is used as is (the estimator then has to initialise on
  // the move).
  sim.applied_rest_s_ = c.rest_s;
  if (c.rest_s > 0.0) {
    const KinematicState s0 = motion.evaluate(motion.start_ns());
    if (s0.v_world.norm() > 0.05 || s0.omega_body.norm() > 0.05 || s0.a_world.norm() > 0.5) {
      sim.applied_rest_s_ = 0.0;
      sim.rest_note_ = "the motion starts moving (" + std::to_string(s0.v_world.norm()) +
                       " m/s): no rest period prepended";
    }
  }
  Trajectory traj = sim.applied_rest_s_ > 0.0 ? motion.with_rest(sim.applied_rest_s_) : motion;
  traj = traj.shifted(c.start_ns - traj.start_ns());  // the sequence starts at start_ns
  sim.trajectory_ = std::make_unique<Trajectory>(std::move(traj));

  // Scene around the path.
  std::vector<Eigen::Vector3d> path;
  std::vector<StampNs> path_times;
  const StampNs step = from_seconds(0.05);
  Eigen::Vector3d last(1e300, 0.0, 0.0);
  for (StampNs t = sim.trajectory_->start_ns(); t <= sim.trajectory_->end_ns(); t += step) {
    const Eigen::Vector3d p = sim.trajectory_->evaluate(t).p_world;
    if ((p - last).norm() >= 0.25) {
      path.push_back(p);
      path_times.push_back(t);
      last = p;
    }
  }
  path.push_back(sim.trajectory_->evaluate(sim.trajectory_->end_ns()).p_world);
  path_times.push_back(sim.trajectory_->end_ns());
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
  lc.seed = c.seed ^ 0x4C49444152ULL;  // "LIDAR"
  lc.first_sweep_ns = c.start_ns;
  sim.lidar_ = std::make_unique<ScanSimulator>(
      *sim.scene_, *sim.trajectory_, lc, sim.effects_->empty() ? nullptr : sim.effects_.get());
  sim.imu_ = simulate_imu(*sim.trajectory_, c.imu, c.seed ^ 0x494D55ULL);  // "IMU"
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
