#pragma once
/// @file imu_rate_poses.hpp
/// The high-rate pose (publish.imu_rate): the last scan update's state propagated, mean only
/// (ImuPropagator::propagate_mean), through the IMU samples since that update, one pose per
/// sample, with the update's covariance. Every sample is kept from the update's stamp on, so a
/// scan update that comes after later samples costs the high-rate poses no motion; samples the
/// new update already covers are dropped. Across an IMU gap (a step longer than imu_gap_ns) or a
/// stamp that does not advance there is no pose until the next update: the estimator
/// re-initialises there. After max_samples samples without an update the base is stale: the
/// poses pause (counted) until the next update.
/// The daemon's publisher thread runs it (so a high-rate pose never waits behind a scan update).
/// Pure: time only from the inputs. Allocation: none after construction. One owner.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "liod/core/imu_propagator.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/nav_state.hpp"
#include "liod/types/stamp.hpp"

namespace liod {

struct ImuRatePosesConfig {
  /// A longer step between samples is an IMU gap (runtime.imu_gap) [ns].
  StampNs imu_gap_ns = 500'000'000;
  /// Samples kept at most (seconds without a scan update at any IMU rate liod supports).
  std::size_t max_samples = 4096;
};

class ImuRatePoses {
 public:
  explicit ImuRatePoses(const ImuRatePosesConfig& config = {});

  /// A scan update: the new base of the poses (its state and covariance).
  void on_update(const NavState& state, const Mat24& covariance);
  /// The estimator started again: no poses until the next update.
  void on_reset();
  /// One IMU sample (estimator's clock, liod's IMU frame). True with `out` the base propagated
  /// to its stamp; false when there is no pose for it (no base yet, inside the last update,
  /// after a gap, propagation refused).
  bool on_sample(const ImuSample& sample, NavState& out);

  /// The covariance published with the poses: the last update's.
  [[nodiscard]] const Mat24& covariance() const { return covariance_; }
  /// Times the samples filled up without an update (the poses paused).
  [[nodiscard]] std::uint64_t overflows() const { return overflows_; }

 private:
  ImuRatePosesConfig config_;
  NavState base_;
  Mat24 covariance_ = Mat24::Zero();
  bool have_base_ = false;
  StampNs last_stamp_ns_ = 0;       // the last sample seen
  std::vector<ImuSample> samples_;  // since base_.stamp_ns, capacity max_samples
  std::uint64_t overflows_ = 0;
};

}  // namespace liod
