#pragma once
/// @file simulation.hpp
/// A whole simulated sequence: scene, ground-truth motion, IMU stream and LiDAR sweeps, all from
/// one config and seed. This is what liod-sim writes to disk and what tests use in-process.

#include <Eigen/Geometry>
#include <cstdint>
#include <expected>
#include <memory>
#include <string>
#include <vector>

#include "liod/sim/imu_model.hpp"
#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/sim/scene.hpp"
#include "liod/sim/trajectory.hpp"
#include "liod/sim/world.hpp"
#include "liod/types/pose.hpp"

namespace liod::sim {

struct SimulationConfig {
  std::uint64_t seed = 1;
  SceneKind scene = SceneKind::kStreet;
  double clearance_m = -1.0;  ///< < 0: a default per scene kind
  /// Agents, foliage, rough ground, facade relief (all off by default). start_ns/end_ns are set
  /// by create() to the sequence's span.
  WorldConfig world;

  /// Procedural motion, used when ground_truth_samples is empty.
  MotionConfig motion;
  /// Real motion (e.g. from a TUM/KITTI/EuRoC file), body frame z up. Moved so that it starts at
  /// the origin (translation only: the gravity direction is kept) and at start_ns.
  std::vector<StampedPose> ground_truth_samples;
  double knot_dt_s = 0.05;      ///< B-spline knot spacing for real motion [s]
  double max_duration_s = 0.0;  ///< crop real motion to this long (0 = all)

  double rest_s = 2.0;  ///< at rest at the start [s]

  /// A later pass through the same scene (issue 17: a map from one pass, localisation in
  /// another). With pass.start_offset_s > 0 the scene is exactly the one this config generates
  /// with pass left at its defaults ("pass A": same seed, motion, duration, rest, clearance), and
  /// the sensors ("pass B") follow pass A's path from start_offset_s seconds into its motion
  /// (counted after the rest): at rest there for rest_s, then moving off along the same path
  /// (see Simulation::pass_trajectory). Both passes' ground truth lies in the one world (scene)
  /// frame: pass A's sequence starts at the identity, pass B's at pass A's pose start_offset_s
  /// into the motion (turned by 180 degrees about z with reverse).
  struct Pass {
    double start_offset_s = 0.0;  ///< where along the motion the pass starts [s]; 0 = pass A
    /// Drive the path backwards from there, facing the other way (back to pass A's start).
    bool reverse = false;
    /// Time to reach the path's own pace from rest [s]; 0 = |v| / (1 m/s^2) at the start point,
    /// clamped to 1 - 15 s.
    double ramp_s = 0.0;
    bool active() const { return start_offset_s > 0.0; }
  } pass;

  std::string lidar = "OS1-64";
  std::string lidar_mode;  ///< model-specific, e.g. "1024x10"; empty = the model's default
  ScanNoise noise;
  Eigen::Isometry3d T_imu_lidar = Eigen::Isometry3d::Identity();

  ImuModel imu;

  /// The true clock's time at the start of the sequence [ns]. The LiDAR reports this clock.
  StampNs start_ns = 1'700'000'000LL * kNsPerSecond;
};

/// Figures of the ground-truth motion, sampled at the IMU rate.
struct MotionSummary {
  double duration_s = 0.0;
  double path_length_m = 0.0;
  double max_speed_mps = 0.0;
  double max_angular_rate_radps = 0.0;
  double max_accel_mps2 = 0.0;  ///< kinematic acceleration (without gravity)
};

class Simulation {
 public:
  static std::expected<Simulation, std::string> create(const SimulationConfig& config);

  const SimulationConfig& config() const { return *config_; }
  const Scene& scene() const { return *scene_; }
  const Trajectory& trajectory() const { return *trajectory_; }
  const LidarModel& lidar_model() const { return lidar_->config().model; }
  const ScanSimulator& lidar() const { return *lidar_; }
  const ImuSimulation& imu() const { return imu_; }
  /// The world's effects (agents, foliage, rough ground); empty without them.
  const WorldEffects& effects() const { return *effects_; }
  /// Sparse features of the scene (tunnel niches, signs, lamps, cross-passages).
  const std::vector<SceneFeature>& features() const { return features_; }

  /// The rest period actually prepended: config().rest_s, or 0 when the motion starts moving.
  double applied_rest_s() const { return applied_rest_s_; }
  /// Why the rest period was not applied (empty when it was).
  const std::string& rest_note() const { return rest_note_; }

  /// Pose of the IMU frame in the world (scene) frame at the start of the sequence.
  StampedPose start_pose() const { return trajectory_->evaluate(trajectory_->start_ns()).pose(); }

  /// Pose of the IMU frame in the world at each IMU sample's true time.
  std::vector<StampedPose> ground_truth() const;
  MotionSummary motion_summary() const;

 private:
  // Held by pointer so the ScanSimulator's references stay valid when a Simulation moves.
  std::unique_ptr<SimulationConfig> config_;
  std::unique_ptr<Scene> scene_;
  std::unique_ptr<WorldEffects> effects_;
  std::vector<SceneFeature> features_;
  std::unique_ptr<Trajectory> trajectory_;
  std::unique_ptr<ScanSimulator> lidar_;
  ImuSimulation imu_;
  double applied_rest_s_ = 0.0;
  std::string rest_note_;
};

}  // namespace liod::sim
