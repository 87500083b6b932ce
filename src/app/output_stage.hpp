#pragma once
/// @file output_stage.hpp
/// The publisher thread's data work: the estimator's outputs, the IMU thread's samples (the
/// high-rate poses, liod::ImuRatePoses) and the registered clouds, each drained at its own pace
/// onto DDS, so the estimator never waits for DDS and a high-rate pose never waits behind a
/// scan update. Stamps: publish.stamp_source host (the sensor time mapped onto the host clock;
/// an output without a mapping is withheld, counted) or sensor.
/// Frames (liod/publish/odometry_message.hpp, frames.hpp): the odometry, tf, path and IMU-rate
/// poses are the base's (T_base_imu from frames.imu_in_base) in the odom frame of the current
/// estimator run (the base's start pose, z up, yaw 0; a re-initialisation starts a new one and
/// clears the path); the clouds are moved from the estimator's world frame into odom, and for
/// publish.cloud_body into the base frame at the scan's end.
/// Allocation: none in steady state. Thread-safety: one thread (the publisher's).

#include <chrono>
#include <expected>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "liod/core/imu_rate_poses.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "liod/publish/frames.hpp"
#include "liod/publish/odometry_message.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/runtime/spsc_ring.hpp"
#include "pipeline_parts.hpp"

namespace liod::app {

struct OutputLinks {
  runtime::SpscRing<Output>& outputs;
  runtime::SpscRing<FastImuRecord>& imu;         ///< the IMU thread's samples (publish.imu_rate)
  runtime::RecyclingChannel<CloudSlot>* clouds;  ///< null unless publish.cloud
  PublisherCounters& counters;
};

struct OutputOptions {
  bool host_stamps = true;           ///< publish.stamp_source host
  bool imu_rate = true;              ///< publish.imu_rate
  bool tf = true;                    ///< publish.tf
  bool path = false;                 ///< publish.path
  std::size_t path_max_poses = 1;    ///< publish.path_max_poses
  double path_min_distance_m = 0.0;  ///< publish.path_min_distance
  bool cloud_body = false;           ///< publish.cloud_body
  /// On a prior map (mapping.mode localization / mapping_on_prior): map -> odom on tf and the
  /// base's pose in the map (publish.map_frame, map_pose_topic) with every scan's odometry.
  bool map = false;
  publish::RigidTransform T_base_imu;   ///< frames.imu_in_base
  publish::RigidTransform T_imu_lidar;  ///< mapping.extrinsic_* (or an Ouster's metadata)
  StampNs time_offset_ns = 0;           ///< mapping.time_offset: IMU time -> LiDAR time
  ImuRatePosesConfig imu_rate_poses;
  publish::DriftModel drift;  ///< publish.drift_*: added to the published pose covariance
  /// Errors of a write (on the publisher thread).
  std::function<void(LogLevel, const std::string&)> log;
};

class OutputStage {
 public:
  OutputStage(publish::DdsPublisher publisher, const OutputLinks& links, OutputOptions options);

  /// Publishes everything queued in the three rings.
  void drain();
  /// /tf_static (publish.tf_static): base -> IMU and base -> LiDAR, stamped now; once, at start.
  std::expected<void, std::string> publish_static_frames();
  /// True when a ring has something to publish (the publisher thread's wait condition).
  [[nodiscard]] bool has_data() const;

  [[nodiscard]] publish::DdsPublisher& publisher() { return publisher_; }
  /// The last scan output published, or nullptr before any.
  [[nodiscard]] const Output* last_output() const { return have_out_ ? &last_out_ : nullptr; }
  /// Where the odom frame of the last scan output's run lies in its world frame.
  [[nodiscard]] const publish::OdomOrigin& odom_origin() const { return origin_; }
  /// The stamp an output is published with (see the file comment); nullopt when withheld
  /// (counted when `count`).
  std::optional<StampNs> publish_stamp(StampNs sensor_ns, bool mapped, StampNs host_minus_sensor_ns,
                                       bool count = true);

 private:
  void publish(const Output& o);
  void publish_imu_rate(const FastImuRecord& queued);
  void publish_cloud(CloudSlot& c);
  void publish_map(StampNs stamp_ns, const Output& o);
  void publish_path(StampNs stamp_ns, const publish::OdometryMessage& m);

  publish::DdsPublisher publisher_;
  OutputLinks links_;
  OutputOptions options_;
  ImuRatePoses imu_rate_;
  /// Distance the base travelled since the start or the last reset, from the scan poses: the
  /// published pose covariance carries the drift of that distance (publish::DriftModel).
  publish::TravelledDistance travelled_;
  publish::Mat6 drift_cov_ = publish::Mat6::Zero();
  publish::BaseExtrinsic base_;  // T_imu_base
  publish::OdomOrigin origin_;   // of the last scan output's run
  publish::PathHistory path_;
  std::vector<Eigen::Vector3f> cloud_body_;  // reserved for kMaxCloudPoints with cloud_body
  Output out_;                               // drain buffers
  FastImuRecord sample_;
  CloudSlot cloud_;
  Output last_out_;
  bool have_out_ = false;
};

}  // namespace liod::app
