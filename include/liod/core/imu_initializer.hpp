#pragma once
/// @file imu_initializer.hpp
/// Initial state and covariance from the first init.window seconds of IMU data.
///
/// World frame: z up with gravity (0, 0, -g) and the initial yaw 0 (not the FAST-LIO convention
/// world = initial IMU frame). The mean specific force f (IMU frame) points up, so R_world_imu
/// is the roll/pitch rotation R = Ry(pitch) Rx(roll) with R^T e_z = f / |f|:
///   roll = atan2(f_y, f_z),  pitch = atan2(-f_x, sqrt(f_y^2 + f_z^2))
/// (ZYX Euler angles with yaw 0; defined except for a pitch of exactly +-90 deg). The gravity
/// state is (0, 0, -g) with pole -e_z (its initial direction).
/// Static window (every axis' std of gyro below static_gyro_std and of accel below
/// static_acc_std): gyro bias = mean gyro, static_init = true. Otherwise (moving start) the
/// rotation still comes from the mean specific force (only approximate then), gyro bias 0,
/// static_init = false. The accelerometer bias starts at 0 (not separable from tilt at rest).

#include <Eigen/Core>
#include <cstddef>
#include <expected>
#include <string>

#include "liod/core/odometry_config.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/nav_state.hpp"

namespace liod {

/// Initial standard deviations that InitConfig does not carry (kept here so that the config
/// struct stays FAST-LIO2-like; the defaults are deliberately loose).
struct ImuInitStd {
  double rot_rad = 0.01;         ///< attitude (all axes)
  double vel_static_mps = 0.01;  ///< velocity after a static window
  double vel_moving_mps = 1.0;   ///< velocity after a moving start
  double gravity_rad = 1e-4;     ///< gravity direction (S2 tangent)
  double rot_ext_rad = 0.05;     ///< extrinsic rotation, when estimated
  double pos_ext_m = 0.05;       ///< extrinsic translation, when estimated
  double time_offset_s = 0.01;   ///< time offset, when estimated
};

/// Result of the initialisation.
struct ImuInitResult {
  NavState state;  ///< at the stamp of the last sample of the window
  Mat24 covariance = Mat24::Zero();
  bool static_init = false;
  math::Vec3 gyro_std_radps = math::Vec3::Zero();  ///< per-axis std over the window
  math::Vec3 acc_std_mps2 = math::Vec3::Zero();
  std::size_t samples = 0;
};

/// Collects samples (running mean and variance, no storage). Not thread-safe.
class ImuInitializer {
 public:
  ImuInitializer(const InitConfig& init, const ImuNoiseConfig& imu,
                 const ExtrinsicConfig& extrinsic, const ImuInitStd& std_dev = {});

  /// Adds a sample (non-finite samples and samples older than the last one are ignored).
  /// Returns ready().
  bool add(const ImuSample& sample);
  /// True once the samples span at least init.window seconds.
  bool ready() const;
  /// The initial state; an error when not ready() or when the mean specific force is ~0
  /// (free fall: no gravity direction).
  std::expected<ImuInitResult, std::string> initialize() const;
  /// Forget all samples.
  void reset();

 private:
  InitConfig init_;
  ImuNoiseConfig imu_;
  ExtrinsicConfig extrinsic_;
  ImuInitStd std_;
  std::size_t n_ = 0;
  StampNs first_ns_ = 0;
  StampNs last_ns_ = 0;
  math::Vec3 mean_gyro_ = math::Vec3::Zero();
  math::Vec3 mean_acc_ = math::Vec3::Zero();
  math::Vec3 m2_gyro_ = math::Vec3::Zero();  ///< Welford sums of squared deviations
  math::Vec3 m2_acc_ = math::Vec3::Zero();
};

}  // namespace liod
