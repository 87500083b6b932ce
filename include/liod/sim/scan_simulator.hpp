#pragma once
/// @file scan_simulator.hpp
/// Fires a LiDAR model at a scene from a moving platform. Every point is cast from the sensor pose
/// at its own firing time (the scan is *not* deskewed), with range noise, dropouts, range limits,
/// range quantisation and reflectivity-based intensity.

#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scene.hpp"
#include "liod/sim/trajectory.hpp"
#include "liod/sim/world.hpp"
#include "liod/types/scan.hpp"
#include "liod/types/stamp.hpp"

namespace liod::sim {

struct ScanNoise {
  double range_sigma_m = -1.0;       ///< 1-sigma Gaussian range noise [m]; < 0: the model's default
  double dropout_probability = 0.0;  ///< chance that a return is lost, per ray
  double min_range_m = -1.0;         ///< < 0: the model's minimum range
  double max_range_m = -1.0;         ///< < 0: the model's maximum range
};

struct ScanSimConfig {
  LidarModel model;
  /// Pose of the LiDAR's output frame in the IMU (body) frame: p_imu = T_imu_lidar * p_lidar.
  Eigen::Isometry3d T_imu_lidar = Eigen::Isometry3d::Identity();
  ScanNoise noise;
  std::uint64_t seed = 1;
  /// Time of sweep 0's start (head angle 0 / first Livox point) [ns, true clock]. Must lie inside
  /// the trajectory's time range.
  StampNs first_sweep_ns = 0;
};

/// Per-sweep figures for summaries.
struct SweepStats {
  std::size_t rays = 0;
  std::size_t returns = 0;
  std::size_t dropped_noise = 0;    ///< lost to the dropout probability or grazing incidence
  std::size_t out_of_range = 0;     ///< no surface within range
  std::size_t agent_returns = 0;    ///< returns labelled PointLabel::kAgent
  std::size_t foliage_returns = 0;  ///< returns labelled PointLabel::kFoliage
};

/// One return as the sensor measured it, before conversion to a point: what a wire-format
/// encoder needs (an Ouster packet carries ranges per column and beam, not points).
struct RayReturn {
  std::uint64_t group = 0;  ///< firing group (Ouster column) on the global grid since sweep 0
  std::uint32_t beam = 0;   ///< index into LidarModel::beams (Ouster: metadata row)
  StampNs stamp_ns = 0;     ///< firing time [ns, true clock]
  double range_m = 0.0;     ///< reported range (quantised; Ouster: from the lidar origin)
  float intensity = 0.0F;   ///< as LidarPoint::intensity
};

class ScanSimulator {
 public:
  /// The scene, trajectory and effects must outlive the simulator. With effects (not null), each
  /// ray is also cast against the agents at its own firing time, the foliage volumes (a random
  /// depth per ray, from a stream of its own) and the rough ground; the nearest return wins.
  ScanSimulator(const Scene& scene, const Trajectory& trajectory, ScanSimConfig config,
                const WorldEffects* effects = nullptr);

  /// Number of complete sweeps that fit in the trajectory after first_sweep_ns.
  std::size_t num_sweeps() const;
  /// Nominal start time of sweep k (head angle 0) [ns].
  StampNs sweep_start_ns(std::size_t k) const;

  /// Sweep k. Deterministic: the same config gives byte-identical points whatever the thread or
  /// call order (each ray has its own random stream derived from seed, sweep and ray index).
  /// Thread-safe (const, no shared mutable state).
  LidarScan sweep(std::size_t k, SweepStats* stats = nullptr) const;
  /// As above, and also appends every return of the sweep to `returns` (in firing order, the
  /// same order as the scan's points; returns->size() grows by the scan's point count).
  LidarScan sweep(std::size_t k, SweepStats* stats, std::vector<RayReturn>* returns) const;
  /// As above, and also appends each point's PointLabel (as a byte) to `labels` (same order as
  /// the scan's points).
  LidarScan sweep(std::size_t k, SweepStats* stats, std::vector<RayReturn>* returns,
                  std::vector<std::uint8_t>* labels) const;

  const ScanSimConfig& config() const { return config_; }
  const WorldEffects* effects() const { return effects_; }

 private:
  const Scene& scene_;
  const Trajectory& trajectory_;
  ScanSimConfig config_;
  const WorldEffects* effects_ = nullptr;
  double sweep_period_ns_ = 0.0;
  double range_sigma_m_ = 0.0;
  double min_range_m_ = 0.0;
  double max_range_m_ = 0.0;
};

}  // namespace liod::sim
