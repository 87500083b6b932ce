#pragma once
/// @file zero_velocity.hpp
/// Zero-velocity updates: a sweep during which the IMU says the body neither turns nor
/// accelerates, while the filter's own speed is low, is taken as a measurement v_world = 0.
///
/// Why: where the LiDAR leaves a direction weak (a tunnel, a corridor; the update hands it to the
/// IMU, iekf.hpp), the accelerometer bias along it is observable only through the velocity. At a
/// stop the LiDAR's scan-to-map pulls of a few millimetres per scan are correlated from scan to
/// scan (the same map, the same geometry), and without a velocity measurement the filter reads
/// them as motion and as bias: on a simulated tunnel with a perfect IMU that left 0.016 m/s^2 of
/// accelerometer bias error and 2.5 m of error along the axis over 400 m. A stationary sweep pins
/// the velocity (and through the filter's correlations, that bias) instead. The speed gate keeps
/// constant-velocity cruising (which a noise-free IMU cannot tell from rest) out.
///
/// Pure functions: no I/O, no clocks.

#include <span>

#include "liod/core/odometry_config.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/nav_state.hpp"

namespace liod {

/// The sweep's samples say "at rest": at least kMinZeroVelocitySamples of them, none saturated,
/// the mean bias-corrected angular rate below zero_velocity_gyro_max, every accelerometer axis'
/// standard deviation below zero_velocity_accel_std, and the mean gravity-compensated
/// acceleration (R (f - ba) + g, with the state's attitude, bias and gravity) below
/// zero_velocity_accel_max.
bool imu_stationary(std::span<const ImuSample> imu, const NavState& x, const UpdateConfig& c);
inline constexpr int kMinZeroVelocitySamples = 5;

/// The Kalman update of x and P with the pseudo-measurement v_world = 0, noise sigma_mps per axis
/// (a linear measurement of the Euclidean velocity block: K = P H^T (H P H^T + R)^-1).
void zero_velocity_update(NavState& x, Mat24& P, double sigma_mps);

}  // namespace liod
