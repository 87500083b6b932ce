#pragma once
/// @file estimator_stage.hpp
/// The estimator thread's work: the heads of the IMU and scan rings taken in receive-time order
/// (arrival_order.hpp: a head waits while the other stream may still deliver something received
/// earlier) into liod::LiveOdometry, whose poses, resets and registered clouds go to the
/// publisher's rings. The same LiveOdometry as liod-replay: fed the same sequence, it gives the
/// same results.
/// Allocation: none in steady state (LiveOdometry's rare events are housekeeping).
/// Thread-safety: run() on one thread; the counters it writes are readable from any.

#include <array>
#include <atomic>
#include <expected>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include "liod/core/arrival_order.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "liod/publish/frames.hpp"
#include "liod/runtime/notifier.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/runtime/spsc_ring.hpp"
#include "liod/setup/prior_map.hpp"
#include "pipeline_parts.hpp"

namespace liod::app {

/// Longest a ring's head waits for the other stream's watermark (receive time to now) before it
/// is taken anyway: a device thread stuck in a read must not stall the estimator [ns].
inline constexpr StampNs kArrivalWaitBudgetNs = 500'000'000;

/// What the estimator thread reads and writes; owned by the pipeline.
struct EstimatorLinks {
  runtime::SpscRing<ImuRecord>& imu;
  runtime::RecyclingChannel<ScanSlot>& scans;
  Watermark& imu_watermark;
  Watermark& scan_watermark;
  runtime::Notifier& wake;  ///< the estimator waits on it
  runtime::SpscRing<Output>& outputs;
  runtime::RecyclingChannel<CloudSlot>* clouds;  ///< null unless publish.cloud
  runtime::Notifier& outputs_notifier;           ///< the publisher waits on it
  EstimatorCounters& counters;
};

class EstimatorStage {
 public:
  /// `prior`: with mapping.mode localization / mapping_on_prior, the prior map's tiles (already
  /// loaded around the start), kept around the pose after each scan.
  EstimatorStage(LiveOdometry live, const EstimatorLinks& links,
                 std::optional<setup::PriorMapKeeper> prior = std::nullopt);

  /// Pose requests (/initialpose, the publisher's reader fills `slot`): each is taken between
  /// inputs and handed to LiveOdometry::request_pose as a guess for the IMU, from the base's
  /// pose in `map_frame` (T_base_imu: frames.imu_in_base) and its covariance (search radius and
  /// yaw range 3 sigma, at least 1 m and 10 degrees). A request in another frame is refused
  /// (counted).
  void take_pose_requests(std::shared_ptr<publish::PoseRequestSlot> slot,
                          const publish::RigidTransform& T_base_imu, std::string map_frame);

  /// Waits for input and processes it until `stop`; then one pass more, which drains what the
  /// device threads (ended by then, their watermarks at the limit) delivered.
  void run(const std::atomic<bool>& stop);

  /// Writes the map to `path` (liod's map file; with a prior map in mapping_on_prior, its tiles
  /// not loaded now are kept): the points written. Only while run() is not running.
  std::expected<std::size_t, std::string> save_map(const std::filesystem::path& path) const;

  /// While run() runs (any thread): the map saved to `path` as soon as the estimator is between
  /// inputs: the points copied there (housekeeping), written by a thread of its own. False while
  /// a save is in progress.
  bool request_save(const std::filesystem::path& path);
  /// The outcome of the last save, once (any thread).
  std::optional<MapSaveOutcome> take_save_outcome();
  /// Waits for a save in progress to finish (before the exit's save to the same path).
  void finish_save() {
    if (saver_.joinable()) saver_.join();
  }
  ~EstimatorStage();
  EstimatorStage(EstimatorStage&&) = delete;

 private:
  /// LiveOdometry's outputs. Its rare events (a reset, a bridging sweep) may allocate:
  /// housekeeping for the allocation check.
  struct Sink final : LiveOdometrySink {
    EstimatorStage* self = nullptr;
    void on_pose(const OdometryResult& early, StampNs received_ns) override {
      self->push_pose(early, received_ns);
    }
    void on_scan(const OdometryResult& result) override;
    void on_reset(std::string_view reason) override { self->on_reset(reason); }
    void on_rare_event_begin() override;
    void on_rare_event_end() override;
  };

  NextInput next_input();
  void take(NextInput which);
  void mirror_counters();
  void on_reset(std::string_view reason);
  void push_pose(const OdometryResult& r, StampNs received_ns);
  void push_cloud(const CloudSlot& header);
  void push_output(Output&& o);
  void take_pose_request();
  void start_requested_save();
  std::expected<std::vector<Eigen::Vector3f>, std::string> map_copy() const;
  void report_localization();

  LiveOdometry live_;
  EstimatorLinks links_;
  std::optional<setup::PriorMapKeeper> prior_;
  std::shared_ptr<publish::PoseRequestSlot> requests_;  // null: no /initialpose reader
  publish::RigidTransform T_base_imu_;
  std::string map_frame_;
  publish::PoseRequest request_;
  EstimatorCounters::Localization localization_;
  // Saves while running: the request (path under the mutex, flag), the saver thread, its outcome.
  std::mutex save_mutex_;
  std::filesystem::path save_path_;
  std::atomic<bool> save_requested_{false};
  std::atomic<bool> saving_{false};
  std::optional<MapSaveOutcome> save_outcome_;
  std::thread saver_;
  Sink sink_;
  // The rings' heads, taken in arrival order.
  ImuRecord imu_head_;
  bool have_imu_head_ = false;
  ScanSlot scan_head_;
  bool have_scan_head_ = false;
  ImuRecord last_imu_;  // its host-clock mapping goes with the next pose
  bool have_imu_ = false;
  // The latency breakdown: when the last scans were queued and taken (by their receive stamp),
  // and the receive stamp of the record being taken (the one that releases a bundle).
  struct Taken {
    HostRealNs received_ns = 0;
    HostRealNs queued_ns = 0;
    HostRealNs taken_ns = 0;
  };
  static constexpr std::size_t kTakenSlots = 16;
  std::array<Taken, kTakenSlots> taken_{};
  std::size_t taken_next_ = 0;
  HostRealNs taking_received_ns_ = 0;
};

}  // namespace liod::app
