#include "pipeline.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "host_clock.hpp"
#include "imu_source.hpp"
#include "liod/core/clock_mapper.hpp"
#include "liod/core/imu_propagator.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry.hpp"
#include "liod/drivers/io/udp_receiver.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "liod/publish/odometry_message.hpp"
#include "liod/runtime/failure_episodes.hpp"
#include "liod/runtime/latency_histogram.hpp"
#include "liod/runtime/notifier.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/runtime/spsc_ring.hpp"
#include "liod/runtime/thread_role.hpp"
#include "liod/setup/sensor_setup.hpp"

namespace liod::app {
namespace {

/// A sweep in the LiDAR channel with the receive time of the datagram that completed it.
struct ScanSlot {
  LidarScan scan;
  StampNs received_ns = 0;  ///< CLOCK_REALTIME (kernel receive stamp) [ns]
};

/// The registered scan on its way to the publisher (odom frame).
struct CloudSlot {
  std::vector<Eigen::Vector3f> points_odom_m;
  StampNs sensor_ns = 0;
  bool mapped = false;
  StampNs host_minus_sensor_ns = 0;
};

/// Largest registered cloud published [points]; the buffers are reserved for it once, so that
/// publishing never allocates. Larger (unusually dense) scans are published truncated, counted.
constexpr std::size_t kMaxCloudPoints = 262144;

/// IMU samples the high-rate pose propagates through at most (seconds without a scan update at
/// any IMU rate liod supports); beyond, high-rate poses pause, counted.
constexpr std::size_t kMaxFastSamples = 4096;

/// "2.05" for 2'049'000'000 ns.
std::string seconds_text(StampNs ns) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.2f", to_seconds(ns));
  return buf;
}

LatencySummary summarize(const runtime::LatencyHistogram& h) {
  LatencySummary s;
  s.count = h.count();
  s.p50_ms = static_cast<double>(h.percentile_ns(0.50)) * 1e-6;
  s.p99_ms = static_cast<double>(h.percentile_ns(0.99)) * 1e-6;
  s.max_ms = static_cast<double>(h.max_ns()) * 1e-6;
  return s;
}

/// What the estimator hands to the publisher.
struct Output {
  /// kScan: a scan's update (also the new base of the high-rate poses); kReset: the estimator
  /// started again, the high-rate poses stop until the next kScan.
  enum class Kind : std::uint8_t { kScan, kReset };
  Kind kind = Kind::kScan;
  StampNs sensor_ns = 0;
  bool mapped = false;
  StampNs host_minus_sensor_ns = 0;
  NavState state;
  Mat24 covariance = Mat24::Zero();
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();  ///< raw gyro (bias not subtracted)
  OdometryStatus status = OdometryStatus::kInitializing;
  double min_info_pos = 0.0;
  double min_info_rot = 0.0;
  std::size_t map_points = 0;
  int valid_correspondences = 0;
  double total_ms = 0.0;
  /// Receive time (CLOCK_REALTIME) of the last datagram of the scan, or of the IMU sample.
  StampNs received_ns = 0;
};

class LivePipeline final : public Pipeline {
 public:
  LivePipeline(config::LiodConfig cfg, PipelineHooks hooks)
      : cfg_(std::move(cfg)), hooks_(std::move(hooks)) {}
  ~LivePipeline() override { stop(); }

  std::expected<void, std::string> init() {
    // One notifier per waiting thread (a Notifier has a single waiter): the estimator waits for
    // input, the publisher for outputs.
    for (std::unique_ptr<runtime::Notifier>* n : {&notifier_, &output_notifier_}) {
      auto notifier = runtime::Notifier::create();
      if (!notifier) return std::unexpected("runtime: " + notifier.error());
      *n = std::move(*notifier);
    }

    const drivers::sensor::SensorSpec spec = liod::setup::sensor_spec_from(cfg_.lidar);
    auto lidar_stream = drivers::sensor::make_lidar_stream(spec);
    if (!lidar_stream)
      return std::unexpected("lidar.model / lidar.metadata: " + lidar_stream.error());
    lidar_stream_ = std::move(*lidar_stream);

    // The same extrinsic rule as liod-replay: an Ouster's from its metadata (with imu.rotation).
    if (auto ext = liod::setup::apply_metadata_extrinsic(cfg_, *lidar_stream_); !ext) {
      return std::unexpected(ext.error());
    }
    remap_axes_ = !cfg_.imu.rotation.isIdentity(0.0);
    time_offset_ns_ = from_seconds(cfg_.odometry.extrinsic.time_offset);
    host_stamps_ = cfg_.publish.stamp_source == config::StampSource::kHost;
    imu_gap_ns_ = from_seconds(cfg_.runtime.imu_gap);
    auto odo = Odometry::create(cfg_.odometry, &steady_ns);
    if (!odo) return std::unexpected(odo.error());
    live_.emplace(config::live_odometry_config(cfg_), std::move(*odo));
    live_sink_.self = this;

    // Sockets.
    auto open = [&](std::uint16_t port) -> std::expected<drivers::io::UdpReceiver, std::string> {
      drivers::io::UdpReceiverOptions o;
      o.bind_address = cfg_.lidar.bind_address;
      o.port = port;
      o.receive_buffer_bytes = cfg_.lidar.receive_buffer_bytes;
      if (!cfg_.lidar.source_address.empty()) {
        auto ip = drivers::io::IpAddress::parse(cfg_.lidar.source_address);
        if (!ip) return std::unexpected("lidar.source_address: " + ip.error());
        o.source = *ip;
      }
      if (!cfg_.lidar.multicast_group.empty()) o.multicast_group = cfg_.lidar.multicast_group;
      o.share_port = cfg_.lidar.share_port;
      auto r = drivers::io::UdpReceiver::open(o);
      if (!r) {
        const char* key = port == lidar_stream_->ports().lidar ? "lidar.port" : "lidar.imu_port";
        return std::unexpected("UDP port " + std::to_string(port) + " (" + key +
                               ", lidar.bind_address " + cfg_.lidar.bind_address +
                               ", lidar.share_port " + (o.share_port ? "true" : "false") +
                               "): " + r.error());
      }
      if (o.share_port) {
        log(LogLevel::kWarning, "lidar.share_port is true: UDP port " + std::to_string(port) +
                                    " is bound shared; another process binding it can take the "
                                    "sensor's datagrams");
      }
      return r;
    };
    auto lidar_rx = open(lidar_stream_->ports().lidar);
    if (!lidar_rx) return std::unexpected(lidar_rx.error());
    lidar_rx_.emplace(std::move(*lidar_rx));
    auto imu_source = make_imu_source(cfg_, spec, *lidar_stream_, open);
    if (!imu_source) return std::unexpected(imu_source.error());
    imu_source_ = std::move(*imu_source);

    auto pub = publish::DdsPublisher::create(cfg_.publish.dds);
    if (!pub) return std::unexpected("publish (DDS): " + pub.error());
    publisher_.emplace(std::move(*pub));

    scans_ = std::make_unique<runtime::RecyclingChannel<ScanSlot>>(
        static_cast<std::size_t>(cfg_.runtime.lidar_ring_capacity),
        static_cast<std::size_t>(cfg_.runtime.lidar_ring_capacity) + 2, [] {
          ScanSlot s;
          s.scan.points.reserve(131072);
          return s;
        });
    if (cfg_.publish.dds.publish_cloud) {
      clouds_ = std::make_unique<runtime::RecyclingChannel<CloudSlot>>(2, 4, [] {
        CloudSlot c;
        c.points_odom_m.reserve(kMaxCloudPoints);
        return c;
      });
    }
    imu_ = std::make_unique<runtime::SpscRing<ImuRecord>>(
        static_cast<std::size_t>(cfg_.runtime.imu_ring_capacity));
    outputs_ = std::make_unique<runtime::SpscRing<Output>>(
        static_cast<std::size_t>(cfg_.runtime.result_ring_capacity));
    fast_imu_ = std::make_unique<runtime::SpscRing<ImuRecord>>(
        static_cast<std::size_t>(cfg_.runtime.imu_ring_capacity));
    fast_samples_.reserve(kMaxFastSamples);
    if (lidar_stream_->model().name == drivers::sensor::kAutoModel) {
      log(LogLevel::kNotice,
          "lidar.model auto without lidar.metadata: listening on UDP " +
              std::to_string(lidar_stream_->ports().lidar) +
              " for a Velodyne, Hesai or Livox to identify itself (a Livox sends to 56301: set "
              "lidar.port); an Ouster needs lidar.metadata");
    }
    log(LogLevel::kInfo, "lidar " + std::string(lidar_stream_->model().name) + " on UDP " +
                             std::to_string(lidar_stream_->ports().lidar) + ", IMU " +
                             std::string(config::to_string(cfg_.imu.source)) + " on " +
                             imu_source_->describe() + ", publishing " +
                             publisher_->dds_topic(publish::Stream::kOdometry) + " on domain " +
                             std::to_string(cfg_.publish.dds.domain_id));
    return {};
  }

  std::expected<void, std::string> start() override {
    // MCL_ONFAULT: pages are locked as they are first touched, so address space reserved but
    // not used (the map's node pool reserves its bound up front) does not become resident.
    if (cfg_.runtime.mlockall && ::mlockall(MCL_CURRENT | MCL_FUTURE | MCL_ONFAULT) != 0) {
      log(LogLevel::kWarning, std::string("runtime.mlockall: mlockall failed: ") +
                                  std::strerror(errno) + " (needs CAP_IPC_LOCK or LimitMEMLOCK)");
    }
    using runtime::ThreadRole;
    auto spawn = [this](ThreadRole role, const char* name, void (LivePipeline::*loop)()) {
      return std::thread([this, role, name, loop] {
        runtime::set_thread_role(role, name);
        (this->*loop)();
      });
    };
    lidar_thread_ = spawn(ThreadRole::kLidar, "liod-lidar", &LivePipeline::lidar_loop);
    imu_thread_ = spawn(ThreadRole::kImu, "liod-imu", &LivePipeline::imu_loop);
    estimator_thread_ =
        spawn(ThreadRole::kEstimator, "liod-estimator", &LivePipeline::estimator_loop);
    publisher_thread_ =
        spawn(ThreadRole::kPublisher, "liod-publish", &LivePipeline::publisher_loop);
    configure_threads();
    return {};
  }

  /// Stops in the direction of the data flow, so that what was received is estimated and what
  /// was estimated is published: the device threads end first (within their 100 ms receive
  /// time-out), then the estimator after draining the rings, then the publisher after draining
  /// the outputs.
  /// runtime.estimator_cpu pins the estimator; runtime.realtime_priority P > 0 runs the
  /// estimator and the LiDAR thread at SCHED_FIFO P and the IMU and publisher threads at P + 1,
  /// so that a high-rate pose (IMU sample in, pose out: short bursts) preempts a scan update
  /// instead of queueing behind it. A refusal is a warning naming the key (needs CAP_SYS_NICE).
  void configure_threads() {
    if (cfg_.runtime.estimator_cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<unsigned>(cfg_.runtime.estimator_cpu), &set);
      if (const int e =
              pthread_setaffinity_np(estimator_thread_.native_handle(), sizeof(set), &set);
          e != 0) {
        log(LogLevel::kWarning, "runtime.estimator_cpu: " + std::string(std::strerror(e)));
      }
    }
    const int p = cfg_.runtime.realtime_priority;
    if (p <= 0) return;
    const int high = std::min(p + 1, sched_get_priority_max(SCHED_FIFO));
    for (const auto& [thread, priority] :
         {std::pair{&estimator_thread_, p}, std::pair{&lidar_thread_, p},
          std::pair{&imu_thread_, high}, std::pair{&publisher_thread_, high}}) {
      sched_param sp{};
      sp.sched_priority = priority;
      if (const int e = pthread_setschedparam(thread->native_handle(), SCHED_FIFO, &sp); e != 0) {
        log(LogLevel::kWarning, "runtime.realtime_priority: SCHED_FIFO refused: " +
                                    std::string(std::strerror(e)) + " (needs CAP_SYS_NICE)");
        return;
      }
    }
  }

  void stop() override {
    stop_inputs_.store(true, std::memory_order_release);
    for (std::thread* t : {&lidar_thread_, &imu_thread_}) {
      if (t->joinable()) t->join();
    }
    stop_estimator_.store(true, std::memory_order_release);
    if (notifier_) notifier_->request_stop();
    if (estimator_thread_.joinable()) estimator_thread_.join();
    stop_publisher_.store(true, std::memory_order_release);
    if (output_notifier_) output_notifier_->request_stop();
    if (publisher_thread_.joinable()) publisher_thread_.join();
  }

  [[nodiscard]] PipelineSnapshot snapshot() const override {
    PipelineSnapshot s;
    s.lidar_datagrams = lidar_datagrams_.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < lidar_drops_.size(); ++i) {
      s.lidar_drops.count[i] = lidar_drops_[i].load(std::memory_order_relaxed);
    }
    s.imu_datagrams = imu_source_->counters().packets.load(std::memory_order_relaxed);
    s.scans_received = scans_received_.load(std::memory_order_relaxed);
    s.scans_dropped = scans_dropped_.load(std::memory_order_relaxed);
    s.scans_given_up_imu_late = sync_imu_late_.load(std::memory_order_relaxed);
    s.scans_given_up_no_imu = sync_no_imu_.load(std::memory_order_relaxed);
    s.scans_given_up_out_of_order = sync_out_of_order_.load(std::memory_order_relaxed);
    s.scans_given_up_queue = sync_queue_.load(std::memory_order_relaxed);
    s.imu_lag_ns = imu_lag_ns_.load(std::memory_order_relaxed);
    s.imu_samples = imu_samples_.load(std::memory_order_relaxed);
    s.imu_dropped = imu_dropped_.load(std::memory_order_relaxed);
    s.scans_processed = scans_processed_.load(std::memory_order_relaxed);
    s.odometry_published = odometry_published_.load(std::memory_order_relaxed);
    s.imu_rate_published = imu_rate_published_.load(std::memory_order_relaxed);
    s.resets = resets_.load(std::memory_order_relaxed);
    s.clock_placed = imu_source_->counters().placed.load(std::memory_order_relaxed);
    for (std::size_t i = 0; i < status_counts_.size(); ++i) {
      s.status_counts[i] = status_counts_[i].load(std::memory_order_relaxed);
    }
    s.last_skip_reason = last_skip_reason_.load();
    s.clock_unplaced = imu_source_->counters().unplaced.load(std::memory_order_relaxed);
    s.stamps_unmapped = unmapped_published_.load(std::memory_order_relaxed);
    s.outputs_dropped = outputs_dropped_.load(std::memory_order_relaxed);
    s.clouds_published = clouds_published_.load(std::memory_order_relaxed);
    s.clouds_dropped = clouds_dropped_.load(std::memory_order_relaxed);
    s.lidar_filtered_source = lidar_filtered_.load(std::memory_order_relaxed);
    s.imu_filtered_source = imu_source_->counters().filtered_source.load(std::memory_order_relaxed);
    s.lidar_receive_errors = lidar_failures_.failures();
    s.scan_latency = summarize(scan_latency_);
    s.imu_latency = summarize(imu_latency_);
    return s;
  }

 private:
  [[nodiscard]] std::string last_reset_reason() const {
    const std::lock_guard lock(reset_mutex_);
    return last_reset_reason_;
  }

  void log(LogLevel level, const std::string& text) {
    if (hooks_.log) hooks_.log(level, text);
  }

  // ---- LiDAR data thread: datagrams -> sweeps -> scan channel.
  struct ScanSink final : drivers::sensor::Sink {
    LivePipeline* self = nullptr;
    void on_scan(const LidarScan& scan, const drivers::sensor::SweepInfo& /*info*/) override {
      ScanSlot slot;
      if (!self->scans_->acquire(slot)) {
        self->scans_dropped_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      slot.scan.start_ns = scan.start_ns;
      slot.scan.end_ns = scan.end_ns;
      slot.scan.points.assign(scan.points.begin(), scan.points.end());
      slot.received_ns = received_ns;
      self->scans_->publish(std::move(slot));
      self->scans_received_.fetch_add(1, std::memory_order_relaxed);
      self->notifier_->notify();
    }
    void on_imu(const ImuSample& /*sample*/) override {}
    StampNs received_ns = 0;  ///< the datagram being pushed (CLOCK_REALTIME kernel stamp)
  };

  void lidar_loop() {
    ScanSink sink;
    sink.self = this;
    while (!stop_inputs_.load(std::memory_order_acquire)) {
      auto batch = lidar_rx_->receive(100);
      if (!batch) {
        const runtime::HousekeepingScope rare_event;  // the error's text
        pause_inputs(lidar_failures_.on_failure(batch.error()));
        continue;
      }
      lidar_failures_.on_success();
      for (const drivers::io::UdpDatagram& d : *batch) {
        lidar_datagrams_.fetch_add(1, std::memory_order_relaxed);
        last_lidar_packet_ns_.store(steady_ns(), std::memory_order_relaxed);
        sink.received_ns = d.capture_ns;
        (void)lidar_stream_->push(d, sink);
      }
      lidar_malformed_.store(lidar_stream_->counters().malformed, std::memory_order_relaxed);
      lidar_late_.store(lidar_stream_->counters().dropped, std::memory_order_relaxed);
      for (std::size_t i = 0; i < lidar_drops_.size(); ++i) {
        lidar_drops_[i].store(lidar_stream_->counters().drops.count[i], std::memory_order_relaxed);
      }
      // The receiver's counters are plain fields of this thread: published through atomics.
      lidar_kernel_drops_.store(lidar_rx_->counters().kernel_drops, std::memory_order_relaxed);
      lidar_filtered_.store(lidar_rx_->counters().filtered_source, std::memory_order_relaxed);
    }
  }

  /// Waits `wait` before a device thread tries again, in steps of at most 100 ms (the device
  /// threads' stop latency).
  void pause_inputs(std::chrono::milliseconds wait) {
    constexpr std::chrono::milliseconds kStep{100};
    for (auto left = wait; left.count() > 0 && !stop_inputs_.load(std::memory_order_acquire);
         left -= kStep) {
      std::this_thread::sleep_for(std::min(left, kStep));
    }
  }

  // ---- IMU thread: the configured source -> IMU ring (records on the estimator's clock).
  // Each sample goes to the estimator (scan updates) and to the publisher, which propagates the
  // last scan's state with it at once (the high-rate pose never waits for a scan update).
  struct RingSink final : ImuRecordSink {
    LivePipeline* self = nullptr;
    void on_record(const ImuRecord& record) override {
      if (!plausible_imu(record.sample)) {
        self->imu_implausible_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      ImuRecord r = record;
      // imu.rotation: the device's axes into liod's IMU frame (identity: nothing to do).
      if (self->remap_axes_) liod::setup::remap_imu_axes(self->cfg_.imu, r.sample);
      if (self->cfg_.publish.dds.publish_imu_rate) {
        (void)self->fast_imu_->push_drop_oldest(ImuRecord(r));
        self->output_notifier_->notify();
      }
      if (self->imu_->push_drop_oldest(std::move(r))) {
        self->imu_dropped_.fetch_add(1, std::memory_order_relaxed);
      }
      self->imu_samples_.fetch_add(1, std::memory_order_relaxed);
      self->notifier_->notify();
    }
  };

  void imu_loop() {
    RingSink sink;
    sink.self = this;
    while (!stop_inputs_.load(std::memory_order_acquire)) imu_source_->poll(sink);
    imu_source_->close();
  }

  // ---- Estimator thread.
  void push_output(Output&& o) {
    if (outputs_->push_drop_oldest(std::move(o))) {
      outputs_dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    output_notifier_->notify();
  }

  void estimator_loop() {
    ImuRecord rec;
    ScanSlot slot;
    // After stop_estimator_ the loop runs once more: the device threads have ended, so that pass
    // drains everything they delivered.
    for (bool last_pass = false; !last_pass;) {
      last_pass = stop_estimator_.load(std::memory_order_acquire);
      if (!last_pass) {
        (void)notifier_->wait_for([this] { return imu_->has_data() || scans_->has_data(); },
                                  std::chrono::milliseconds(100));
      }
      while (imu_->try_pop(rec)) {
        last_imu_ = rec;
        have_imu_ = true;
        live_->push_imu(rec.sample, rec.received_ns, live_sink_);
      }
      while (scans_->receive(slot)) {
        // The filled points go to the estimator; the channel object goes back to the LiDAR
        // thread with a buffer the synchronizer no longer needs (capacity kept), so the LiDAR
        // thread fills the next sweep without allocating.
        live_->push_scan(slot.scan, slot.received_ns, live_sink_);
        scans_->release(std::move(slot));
        slot = ScanSlot{};
        live_->process_ready(live_sink_);
      }
      // A scan waits in the synchronizer until IMU data covers its end, which usually comes
      // after the scan: the IMU samples just drained may release it.
      live_->process_ready(live_sink_);
      mirror_counters();
      // Alive, and waiting for data (nothing left in the rings): the watchdog's "not hung".
      estimator_waiting_.store(!imu_->has_data() && !scans_->has_data(), std::memory_order_relaxed);
      estimator_pass_ns_.store(steady_ns(), std::memory_order_release);
    }
  }

  /// LiveOdometry's counters (estimator thread) for the publisher.
  void mirror_counters() {
    const LiveCounters& c = live_->counters();
    scans_processed_.store(c.scans_processed, std::memory_order_relaxed);
    for (std::size_t i = 0; i < status_counts_.size(); ++i) {
      status_counts_[i].store(c.status_counts[i], std::memory_order_relaxed);
    }
    last_skip_reason_.store(c.last_skip_reason);
    status_.store(static_cast<int>(c.last_status), std::memory_order_relaxed);
    imu_gaps_.store(c.imu_gaps, std::memory_order_relaxed);
    last_imu_gap_ns_.store(c.last_imu_gap_ns, std::memory_order_relaxed);
    lidar_gaps_.store(c.lidar_gaps, std::memory_order_relaxed);
    last_lidar_gap_ns_.store(c.last_lidar_gap_ns, std::memory_order_relaxed);
    lidar_gaps_bridged_.store(c.lidar_gaps_bridged, std::memory_order_relaxed);
    clock_jumps_.store(c.clock_jumps, std::memory_order_relaxed);
    sync_imu_late_.store(c.sync.scans_given_up_imu_late, std::memory_order_relaxed);
    sync_no_imu_.store(c.sync.scans_without_imu, std::memory_order_relaxed);
    sync_out_of_order_.store(c.sync.scans_out_of_order, std::memory_order_relaxed);
    sync_queue_.store(c.sync.scans_dropped_waiting, std::memory_order_relaxed);
    imu_lag_ns_.store(c.imu_lag_ns, std::memory_order_relaxed);
    // Last: the publisher reads it (acquire) before the reason.
    resets_.store(c.resets, std::memory_order_release);
  }

  /// LiveOdometry re-initialised the estimator: the reason for /diagnostics and the log (the
  /// publisher's), and the high-rate poses stop until the next scan update. A rare event: it may
  /// allocate.
  void on_reset(std::string_view reason) {
    const runtime::HousekeepingScope rare_event;  // the reason's string
    {
      const std::lock_guard lock(reset_mutex_);
      last_reset_reason_.assign(reason);
    }
    initialized_.store(false, std::memory_order_relaxed);
    mirror_counters();
    Output o;
    o.kind = Output::Kind::kReset;
    push_output(std::move(o));
  }

  /// A bundle processed (after its pose went out through push_pose).
  void on_scan(const OdometryResult& /*result*/) {
    mirror_counters();
    last_progress_ns_.store(steady_ns(), std::memory_order_relaxed);
    initialized_.store(live_->odometry().initialized(), std::memory_order_relaxed);
  }

  /// A scan's pose, from Odometry::process before its map insert, to the publisher.
  void push_pose(const OdometryResult& r, StampNs received_ns) {
    Output o;
    o.kind = Output::Kind::kScan;
    o.sensor_ns = r.stamp_ns;
    o.mapped = have_imu_ && last_imu_.mapped;
    o.host_minus_sensor_ns = last_imu_.host_minus_sensor_ns;
    o.state = r.state;
    o.covariance = r.covariance;
    // The raw reading: make_odometry_message subtracts the state's gyro bias.
    o.gyro_radps = have_imu_ ? last_imu_.sample.gyro_radps : r.state.bg;
    o.status = r.health.status;
    o.min_info_pos = r.health.min_info_pos;
    o.min_info_rot = r.health.min_info_rot;
    o.map_points = r.health.map_points;
    o.valid_correspondences = r.health.valid_correspondences;
    o.total_ms = r.timing.total_ms;
    o.received_ns = received_ns;
    if (clouds_) push_cloud(o);
    push_output(std::move(o));
  }

  /// LiveOdometry's outputs (estimator thread). Its rare events (a reset, a bridging sweep) may
  /// allocate: housekeeping for the allocation check.
  struct LiveSink final : LiveOdometrySink {
    LivePipeline* self = nullptr;
    void on_pose(const OdometryResult& early, StampNs received_ns) override {
      self->push_pose(early, received_ns);
    }
    void on_scan(const OdometryResult& result) override { self->on_scan(result); }
    void on_reset(std::string_view reason) override { self->on_reset(reason); }
    void on_rare_event_begin() override { runtime::begin_housekeeping(); }
    void on_rare_event_end() override { runtime::end_housekeeping(); }
  };

  /// The registered scan to the publisher: copied into a recycled, reserved buffer (no
  /// allocation); dropped and counted when the publisher still holds both buffers.
  void push_cloud(const Output& o) {
    CloudSlot c;
    if (!clouds_->acquire(c)) {
      clouds_dropped_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    const std::span<const Eigen::Vector3f> pts = live_->odometry().last_registered_scan();
    const std::size_t n = std::min(pts.size(), kMaxCloudPoints);
    if (n < pts.size()) clouds_truncated_.fetch_add(1, std::memory_order_relaxed);
    c.points_odom_m.assign(pts.begin(), pts.begin() + static_cast<std::ptrdiff_t>(n));
    c.sensor_ns = o.sensor_ns;
    c.mapped = o.mapped;
    c.host_minus_sensor_ns = o.host_minus_sensor_ns;
    clouds_->publish(std::move(c));
  }

  // ---- Publisher thread: DDS, diagnostics, systemd notifications.
  void publisher_loop() {
    Output o;
    bool ready = false;
    StampNs next_diag_ns = steady_ns();
    StampNs next_status_ns = steady_ns();
    StampNs next_watchdog_ns = steady_ns();
    const auto period_ns = static_cast<StampNs>(cfg_.publish.diagnostics_period * 1e9);
    const auto stall_ns = static_cast<StampNs>(cfg_.runtime.watchdog_stall * 1e9);
    const auto input_timeout_ns = static_cast<StampNs>(cfg_.runtime.input_timeout * 1e9);
    const StampNs started_ns = steady_ns();
    bool warned_lidar = false;
    bool warned_imu = false;
    CloudSlot cloud;
    ImuRecord fast;
    for (bool last_pass = false; !last_pass;) {
      // After stop_publisher_ one more pass publishes what the estimator produced last.
      last_pass = stop_publisher_.load(std::memory_order_acquire);
      // Outputs are drained at their own pace; the estimator never waits for DDS.
      while (outputs_->try_pop(o)) publish(o);
      while (fast_imu_->try_pop(fast)) publish_imu_rate(fast);
      while (clouds_ && clouds_->receive(cloud)) {
        publish_cloud(cloud);
        clouds_->release(std::move(cloud));
        cloud = CloudSlot{};
      }
      if (last_pass) break;
      // From here to the wait: events, STATUS, diagnostics (strings; not the hot path).
      const runtime::HousekeepingScope housekeeping;
      const StampNs now = steady_ns();
      const StampNs last_lidar = last_lidar_packet_ns_.load(std::memory_order_relaxed);
      const StampNs last_imu =
          imu_source_->counters().last_packet_ns.load(std::memory_order_relaxed);
      if (const std::uint64_t e = imu_source_->counters().errors.load(std::memory_order_relaxed);
          e != imu_errors_seen_) {
        imu_errors_seen_ = e;
        log(LogLevel::kWarning, "IMU " + imu_source_->describe() + ": " +
                                    imu_source_->last_error() + " (" + std::to_string(e) +
                                    " device errors so far)");
      }
      report_lidar_failures();
      if (const std::uint64_t n = resets_.load(std::memory_order_acquire); n != resets_logged_) {
        resets_logged_ = n;
        log(LogLevel::kWarning, "estimator re-initialised: " + last_reset_reason() + " (" +
                                    std::to_string(n) + " so far)");
      }
      if (!ready && scans_received_.load() > 0 && imu_samples_.load() > 0) {
        ready = true;
        notify("READY=1\nSTATUS=receiving LiDAR and IMU data; initialising");
        log(LogLevel::kNotice, "devices deliver data: ready");
      }
      const bool lidar_stale = now - (last_lidar != 0 ? last_lidar : started_ns) > input_timeout_ns;
      const bool imu_stale = now - (last_imu != 0 ? last_imu : started_ns) > input_timeout_ns;
      if (lidar_stale != warned_lidar) {
        warned_lidar = lidar_stale;
        log(lidar_stale ? LogLevel::kWarning : LogLevel::kNotice,
            lidar_stale
                ? "no LiDAR packets on UDP " + std::to_string(lidar_stream_->ports().lidar) +
                      " for " + std::to_string(cfg_.runtime.input_timeout) + " s"
                : "LiDAR packets arrive again");
      }
      if (imu_stale != warned_imu) {
        warned_imu = imu_stale;
        log(imu_stale ? LogLevel::kWarning : LogLevel::kNotice,
            imu_stale ? "no IMU data from " + imu_source_->describe() + " for " +
                            std::to_string(cfg_.runtime.input_timeout) + " s"
                      : "IMU data arrives again");
      }
      // The watchdog is fed while the estimator makes progress, or loops waiting for data with
      // nothing queued (no data yet, or an input outage, which /diagnostics and the log report:
      // a restart would not bring the sensor back and would lose the state). It is withheld when
      // the estimator stops looping or data waits without scans being processed (a hang).
      const StampNs progress = last_progress_ns_.load(std::memory_order_relaxed);
      const bool progressing = progress != 0 && now - progress < stall_ns;
      const bool waiting = estimator_waiting_.load(std::memory_order_relaxed) &&
                           now - estimator_pass_ns_.load(std::memory_order_acquire) < stall_ns;
      if (hooks_.watchdog_interval_ns > 0 && now >= next_watchdog_ns &&
          (progressing || waiting || (!ready && now - started_ns < stall_ns))) {
        next_watchdog_ns = now + hooks_.watchdog_interval_ns;
        notify("WATCHDOG=1");
      }
      if (now >= next_status_ns) {
        next_status_ns = now + kNsPerSecond;
        const PipelineSnapshot s = snapshot();
        const char* state = !ready                                          ? "waiting for data"
                            : !initialized_.load(std::memory_order_relaxed) ? "initialising"
                                                                            : "tracking";
        notify("STATUS=" + std::string(state) + "; scans " + std::to_string(s.scans_processed) +
               ", published " + std::to_string(s.odometry_published) + ", dropped scans " +
               std::to_string(s.scans_dropped) + ", imu " + std::to_string(s.imu_samples) +
               " (placed on the host clock " + std::to_string(s.clock_placed) + ", not " +
               std::to_string(s.clock_unplaced) + ")");
      }
      if (now >= next_diag_ns) {
        next_diag_ns = now + period_ns;
        publish_diagnostics(ready, lidar_stale, imu_stale);
      }
      (void)output_notifier_->wait_for(
          [this] {
            return outputs_->has_data() || fast_imu_->has_data() ||
                   (clouds_ && clouds_->has_data());
          },
          std::chrono::milliseconds(50));
    }
    // The last pose is delivered to the reliable subscribers before the participant goes (a
    // subscriber that does not acknowledge costs at most this bound of the 1 s stop budget).
    if (!publisher_->flush(std::chrono::milliseconds(300))) {
      log(LogLevel::kWarning, "stopping: not every subscriber acknowledged the last samples");
    }
    notify("STOPPING=1");
  }

  /// The stamp an output is published with: publish.stamp_source host -> the sensor time mapped to
  /// the host clock (nullopt when the sample could not be placed: never publish a stamp we cannot
  /// place; counted when `count`), sensor -> the sensor's own time.
  std::optional<StampNs> publish_stamp(StampNs sensor_ns, bool mapped, StampNs host_minus_sensor_ns,
                                       bool count = true) {
    if (!host_stamps_) return sensor_ns;
    if (!mapped) {
      if (count) unmapped_published_.fetch_add(1, std::memory_order_relaxed);
      return std::nullopt;
    }
    return sensor_ns + host_minus_sensor_ns;
  }

  void publish_cloud(const CloudSlot& c) {
    // Withheld exactly when its scan's odometry is, which is counted already.
    const auto stamp = publish_stamp(c.sensor_ns, c.mapped, c.host_minus_sensor_ns, false);
    if (!stamp) return;
    if (auto r = publisher_->publish_cloud(*stamp, c.points_odom_m); !r) {
      log(LogLevel::kError, "publish cloud: " + r.error());
      return;
    }
    clouds_published_.fetch_add(1, std::memory_order_relaxed);
  }

  void notify(const std::string& s) {
    if (hooks_.notify) hooks_.notify(s);
  }

  /// The high-rate pose: the last scan's state propagated (mean only, the core's pure
  /// ImuPropagator::propagate_mean) through the samples since that scan's end, published with the
  /// scan's covariance.
  void publish_imu_rate(const ImuRecord& rec) {
    const StampNs t = rec.sample.stamp_ns;
    // Every sample is kept (the next scan update may come after it: its latency does not cost
    // the high-rate poses any motion). Across an IMU gap or a clock step back there is no
    // high-rate pose: the estimator re-initialises; wait for its update.
    if (last_fast_stamp_ns_ != 0 &&
        (t - last_fast_stamp_ns_ > imu_gap_ns_ || t <= last_fast_stamp_ns_)) {
      have_fast_base_ = false;
      fast_samples_.clear();
    }
    last_fast_stamp_ns_ = t;
    if (fast_samples_.size() >= fast_samples_.capacity()) {
      // No scan update for long (kMaxFastSamples samples): the base is stale; keep the newer
      // half of the samples for the next one (no allocation).
      fast_overflow_.fetch_add(1, std::memory_order_relaxed);
      have_fast_base_ = false;
      fast_samples_.erase(
          fast_samples_.begin(),
          fast_samples_.begin() + static_cast<std::ptrdiff_t>(fast_samples_.size() / 2));
    }
    fast_samples_.push_back(rec.sample);
    if (!have_fast_base_ || t <= fast_base_.stamp_ns) return;  // already inside the last update
    NavState x = fast_base_;
    if (!ImuPropagator::propagate_mean(x, fast_samples_, t)) return;
    const auto stamp =
        publish_stamp(rec.sample.stamp_ns + time_offset_ns_, rec.mapped, rec.host_minus_sensor_ns);
    if (!stamp) return;
    const publish::OdometryMessage m =
        publish::make_odometry_message(*stamp, x, fast_covariance_, rec.sample.gyro_radps);
    if (auto r = publisher_->publish_imu_rate_odometry(m); r) {
      if (rec.received_ns != 0) imu_latency_.add(realtime_ns() - rec.received_ns);
      imu_rate_published_.fetch_add(1, std::memory_order_relaxed);
    }
  }

  /// A scan update becomes the base of the high-rate poses; samples it already covers go.
  void set_fast_base(const Output& o) {
    fast_base_ = o.state;
    fast_covariance_ = o.covariance;
    have_fast_base_ = true;
    // Keep the last sample at or before the base (the reading over its first interval) and
    // every later one.
    std::size_t first = 0;
    while (first + 1 < fast_samples_.size() &&
           fast_samples_[first + 1].stamp_ns <= fast_base_.stamp_ns) {
      ++first;
    }
    fast_samples_.erase(fast_samples_.begin(),
                        fast_samples_.begin() + static_cast<std::ptrdiff_t>(first));
  }

  void publish(const Output& o) {
    if (o.kind == Output::Kind::kReset) {
      have_fast_base_ = false;
      fast_samples_.clear();
      return;
    }
    if (cfg_.publish.dds.publish_imu_rate) set_fast_base(o);
    const auto stamp = publish_stamp(o.sensor_ns, o.mapped, o.host_minus_sensor_ns);
    if (!stamp) return;
    const publish::OdometryMessage m =
        publish::make_odometry_message(*stamp, o.state, o.covariance, o.gyro_radps);
    if (auto r = publisher_->publish_odometry(m); !r) {
      log(LogLevel::kError, "publish odometry: " + r.error());
      return;
    }
    if (o.received_ns != 0) scan_latency_.add(realtime_ns() - o.received_ns);
    if (cfg_.publish.dds.publish_tf) (void)publisher_->publish_tf(m);
    odometry_published_.fetch_add(1, std::memory_order_relaxed);
    last_out_ = o;
    have_out_ = true;
  }

  /// Logs the first error of each LiDAR receive failure episode and its end (publisher thread).
  void report_lidar_failures() {
    const std::string port = std::to_string(lidar_stream_->ports().lidar);
    if (const std::uint64_t e = lidar_failures_.episodes(); e != lidar_episodes_logged_) {
      lidar_episodes_logged_ = e;
      lidar_failure_open_ = true;
      log(LogLevel::kError, "LiDAR UDP " + port + ": " + lidar_failures_.last_error() +
                                " (retrying, waits 10 ms doubling to 1 s; " +
                                std::to_string(lidar_failures_.failures()) +
                                " receive errors so far)");
    }
    if (lidar_failure_open_ && !lidar_failures_.failing()) {
      lidar_failure_open_ = false;
      log(LogLevel::kNotice, "LiDAR UDP " + port + ": receiving again (" +
                                 std::to_string(lidar_failures_.failures()) +
                                 " receive errors so far)");
    }
  }

  void publish_diagnostics(bool ready, bool lidar_stale, bool imu_stale) {
    using Level = publish::DiagnosticEntry::Level;
    const PipelineSnapshot s = snapshot();
    std::vector<publish::DiagnosticEntry> entries(2);
    publish::DiagnosticEntry& in = entries[0];
    in.name = "liod: inputs";
    in.hardware_id = std::string(lidar_stream_->model().name);
    // Sweeps given up since the last diagnostics: the IMU is too late (or gone) for them.
    const std::uint64_t given_up = s.scans_given_up_imu_late + s.scans_given_up_no_imu +
                                   s.scans_given_up_out_of_order + s.scans_given_up_queue;
    const bool giving_up = given_up != given_up_reported_;
    if (giving_up && !was_giving_up_) {
      log(LogLevel::kError, "scans given up waiting for IMU data: " + std::to_string(given_up) +
                                " so far (IMU " + seconds_text(s.imu_lag_ns) +
                                " s behind the LiDAR; budget runtime.imu_wait " +
                                seconds_text(from_seconds(cfg_.runtime.imu_wait)) + " s)");
    }
    was_giving_up_ = giving_up;
    given_up_reported_ = given_up;
    in.level = (lidar_stale || imu_stale || giving_up) ? Level::kError : Level::kOk;
    in.message = giving_up && !lidar_stale && !imu_stale
                     ? "scans given up waiting for IMU data (IMU " + seconds_text(s.imu_lag_ns) +
                           " s behind the LiDAR, runtime.imu_wait " +
                           seconds_text(from_seconds(cfg_.runtime.imu_wait)) + " s)"
                 : lidar_stale && imu_stale
                     ? (ready ? "LiDAR and IMU inputs stalled" : "waiting for data")
                 : lidar_stale ? "LiDAR input stalled"
                 : imu_stale   ? "IMU input stalled"
                 : !ready      ? "waiting for data"
                               : "ok";
    in.values = {{"lidar_datagrams", std::to_string(s.lidar_datagrams)},
                 {"imu_datagrams", std::to_string(s.imu_datagrams)},
                 {"lidar_kernel_drops", std::to_string(lidar_kernel_drops_.load())},
                 {"lidar_filtered_source", std::to_string(s.lidar_filtered_source)},
                 {"lidar_receive_errors", std::to_string(s.lidar_receive_errors)},
                 {"lidar_receive_error",
                  lidar_failures_.failing() ? lidar_failures_.last_error() : std::string()},
                 {"scans_received", std::to_string(s.scans_received)},
                 {"scans_dropped", std::to_string(s.scans_dropped)},
                 {"scans_given_up_imu_late", std::to_string(s.scans_given_up_imu_late)},
                 {"scans_given_up_no_imu", std::to_string(s.scans_given_up_no_imu)},
                 {"scans_given_up_out_of_order", std::to_string(s.scans_given_up_out_of_order)},
                 {"scans_given_up_queue", std::to_string(s.scans_given_up_queue)},
                 {"imu_lag_s", seconds_text(s.imu_lag_ns)},
                 {"imu_samples", std::to_string(s.imu_samples)},
                 {"imu_dropped", std::to_string(s.imu_dropped)},
                 {"stamps_unmapped", std::to_string(s.stamps_unmapped)},
                 {"imu_source",
                  std::string(config::to_string(cfg_.imu.source)) + " " + imu_source_->describe()},
                 {"imu_clock_placed", std::to_string(s.clock_placed)},
                 {"imu_clock_unplaced", std::to_string(s.clock_unplaced)},
                 {"lidar_stalled", lidar_stale ? "true" : "false"},
                 {"imu_stalled", imu_stale ? "true" : "false"},
                 {"lidar_malformed", std::to_string(lidar_malformed_.load())},
                 {"lidar_dropped", std::to_string(lidar_late_.load())},
                 {"lidar_gaps", std::to_string(lidar_gaps_.load())},
                 {"last_lidar_gap_s", seconds_text(last_lidar_gap_ns_.load())},
                 {"imu_gaps", std::to_string(imu_gaps_.load())},
                 {"last_imu_gap_s", seconds_text(last_imu_gap_ns_.load())},
                 {"clock_jumps", std::to_string(clock_jumps_.load())},
                 {"imu_implausible", std::to_string(imu_implausible_.load())},
                 {"odometry_subscribers",
                  std::to_string(publisher_->matched_subscribers(publish::Stream::kOdometry))}};
    for (std::size_t i = 0; i < lidar_drops_.size(); ++i) {
      in.values.push_back(
          {"lidar_drop_" + std::string(to_string(static_cast<drivers::sensor::DropReason>(i))),
           std::to_string(lidar_drops_[i].load(std::memory_order_relaxed))});
    }
    for (auto& kv : imu_source_->diagnostics()) in.values.push_back(std::move(kv));
    publish::DiagnosticEntry& est = entries[1];
    est.name = "liod: estimator";
    const auto status = static_cast<OdometryStatus>(status_.load(std::memory_order_relaxed));
    est.level = status == OdometryStatus::kDegenerate ? Level::kWarn
                : status == OdometryStatus::kSkipped  ? Level::kWarn
                                                      : Level::kOk;
    est.message = to_string(status);
    est.values = {{"scans_processed", std::to_string(s.scans_processed)},
                  {"odometry_published", std::to_string(s.odometry_published)},
                  {"resets", std::to_string(s.resets)},
                  {"last_reset", last_reset_reason()},
                  {"lidar_gaps_bridged", std::to_string(lidar_gaps_bridged_.load())}};
    if (have_out_) {
      est.values.emplace_back("map_points", std::to_string(last_out_.map_points));
      est.values.emplace_back("min_info_pos", std::to_string(last_out_.min_info_pos));
      est.values.emplace_back("min_info_rot", std::to_string(last_out_.min_info_rot));
      est.values.emplace_back("correspondences", std::to_string(last_out_.valid_correspondences));
      est.values.emplace_back("scan_time_ms", std::to_string(last_out_.total_ms));
    }
    // Receive -> publish latency since start: the scan's last datagram to its odometry, an IMU
    // sample to its high-rate pose.
    est.values.emplace_back("scan_latency_p50_ms", std::to_string(s.scan_latency.p50_ms));
    est.values.emplace_back("scan_latency_p99_ms", std::to_string(s.scan_latency.p99_ms));
    est.values.emplace_back("scan_latency_max_ms", std::to_string(s.scan_latency.max_ms));
    est.values.emplace_back("imu_latency_p50_ms", std::to_string(s.imu_latency.p50_ms));
    est.values.emplace_back("imu_latency_p99_ms", std::to_string(s.imu_latency.p99_ms));
    est.values.emplace_back("imu_latency_max_ms", std::to_string(s.imu_latency.max_ms));
    est.values.emplace_back("outputs_dropped", std::to_string(s.outputs_dropped));
    est.values.emplace_back("imu_rate_published", std::to_string(s.imu_rate_published));
    est.values.emplace_back("imu_rate_paused", std::to_string(fast_overflow_.load()));
    if (clouds_) {
      est.values.emplace_back("clouds_published", std::to_string(s.clouds_published));
      est.values.emplace_back("clouds_dropped", std::to_string(s.clouds_dropped));
      est.values.emplace_back("clouds_truncated", std::to_string(clouds_truncated_.load()));
    }
    const StampNs stamp =
        have_out_ ? last_out_.sensor_ns + (host_stamps_ ? last_out_.host_minus_sensor_ns : 0) : 0;
    (void)publisher_->publish_diagnostics(stamp, entries);
  }

  config::LiodConfig cfg_;
  PipelineHooks hooks_;
  std::atomic<bool> stop_inputs_{false};
  std::atomic<bool> stop_estimator_{false};
  std::atomic<bool> stop_publisher_{false};
  std::unique_ptr<runtime::Notifier> notifier_;         // the estimator waits on it
  std::unique_ptr<runtime::Notifier> output_notifier_;  // the publisher waits on it
  std::unique_ptr<drivers::sensor::LidarStream> lidar_stream_;
  std::optional<drivers::io::UdpReceiver> lidar_rx_;
  std::unique_ptr<ImuSource> imu_source_;  // polled by the IMU thread only
  // Estimator thread only (initialized_ mirrors its state, the atomics below its counters).
  std::optional<LiveOdometry> live_;
  std::optional<publish::DdsPublisher> publisher_;  // publisher thread only
  std::unique_ptr<runtime::RecyclingChannel<ScanSlot>> scans_;
  std::unique_ptr<runtime::RecyclingChannel<CloudSlot>> clouds_;  // null unless publish.cloud
  std::unique_ptr<runtime::SpscRing<ImuRecord>> imu_;
  std::unique_ptr<runtime::SpscRing<Output>> outputs_;
  // Estimator-thread state.
  bool remap_axes_ = false;  // read by the IMU thread
  ImuRecord last_imu_;       // its host-clock mapping goes with the next pose
  bool have_imu_ = false;
  LiveSink live_sink_;
  StampNs imu_gap_ns_ = 0;  // runtime.imu_gap (read by the publisher; set before start)
  // Publisher-thread state.
  Output last_out_;
  std::unique_ptr<runtime::SpscRing<ImuRecord>> fast_imu_;  // IMU thread -> publisher
  NavState fast_base_;
  Mat24 fast_covariance_ = Mat24::Zero();
  bool have_fast_base_ = false;
  StampNs last_fast_stamp_ns_ = 0;       // the last sample the publisher saw (IMU clock)
  std::vector<ImuSample> fast_samples_;  // since fast_base_.stamp_ns, capacity kMaxFastSamples
  StampNs time_offset_ns_ = 0;
  bool host_stamps_ = true;  // publish.stamp_source == host
  bool have_out_ = false;
  std::uint64_t imu_errors_seen_ = 0;
  std::uint64_t resets_logged_ = 0;
  std::uint64_t given_up_reported_ = 0;  // scans given up at the last diagnostics
  bool was_giving_up_ = false;
  std::uint64_t lidar_episodes_logged_ = 0;
  bool lidar_failure_open_ = false;  // an episode logged, its end not yet
  // Shared counters.
  std::atomic<std::uint64_t> lidar_datagrams_{0};
  std::atomic<std::uint64_t> scans_received_{0};
  std::atomic<std::uint64_t> scans_dropped_{0};
  std::atomic<std::uint64_t> imu_samples_{0};
  std::atomic<std::uint64_t> imu_dropped_{0};
  std::atomic<std::uint64_t> scans_processed_{0};
  std::atomic<std::uint64_t> odometry_published_{0};
  std::atomic<std::uint64_t> imu_rate_published_{0};
  std::atomic<std::uint64_t> resets_{0};
  // Faults (written by the device / estimator threads, read by the publisher).
  std::atomic<std::uint64_t> lidar_malformed_{0};
  std::atomic<std::uint64_t> lidar_late_{0};
  std::array<std::atomic<std::uint64_t>, drivers::sensor::kDropReasonCount> lidar_drops_{};
  std::atomic<std::uint64_t> lidar_kernel_drops_{0};
  std::atomic<std::uint64_t> lidar_filtered_{0};
  std::atomic<std::uint64_t> imu_implausible_{0};
  std::atomic<std::uint64_t> imu_gaps_{0};
  std::atomic<std::uint64_t> lidar_gaps_{0};
  std::atomic<std::uint64_t> lidar_gaps_bridged_{0};
  std::atomic<std::uint64_t> clock_jumps_{0};
  std::atomic<std::uint64_t> sync_imu_late_{0};  // SyncCounters, mirrored per estimator pass
  std::atomic<std::uint64_t> sync_no_imu_{0};
  std::atomic<std::uint64_t> sync_out_of_order_{0};
  std::atomic<std::uint64_t> sync_queue_{0};
  std::atomic<StampNs> imu_lag_ns_{0};
  std::atomic<StampNs> last_imu_gap_ns_{0};
  std::atomic<StampNs> last_lidar_gap_ns_{0};
  mutable std::mutex reset_mutex_;
  std::string last_reset_reason_;  // guarded by reset_mutex_
  std::array<std::atomic<std::uint64_t>, 5> status_counts_{};
  std::atomic<const char*> last_skip_reason_{""};
  std::atomic<std::uint64_t> unmapped_published_{0};
  std::atomic<std::uint64_t> outputs_dropped_{0};
  std::atomic<std::uint64_t> clouds_published_{0};
  std::atomic<std::uint64_t> clouds_dropped_{0};
  std::atomic<std::uint64_t> clouds_truncated_{0};
  std::atomic<std::uint64_t> fast_overflow_{0};
  runtime::LatencyHistogram scan_latency_;  // written by the publisher thread
  runtime::LatencyHistogram imu_latency_;   // written by the publisher thread
  std::atomic<StampNs> last_lidar_packet_ns_{0};
  std::atomic<StampNs> last_progress_ns_{0};
  std::atomic<StampNs> estimator_pass_ns_{0};   // end of the estimator loop's last pass
  std::atomic<bool> estimator_waiting_{false};  // the rings were empty at that point
  std::atomic<int> status_{0};
  std::atomic<bool> initialized_{false};  // Odometry::initialized(), for the publisher's STATUS
  // LiDAR socket errors (the LiDAR thread retries with a back-off; the publisher reports).
  runtime::FailureEpisodes lidar_failures_{std::chrono::milliseconds(10), std::chrono::seconds(1)};
  std::thread lidar_thread_;
  std::thread imu_thread_;
  std::thread estimator_thread_;
  std::thread publisher_thread_;
};

}  // namespace

std::expected<std::unique_ptr<Pipeline>, std::string> Pipeline::create(
    const config::LiodConfig& cfg, PipelineHooks hooks) {
  auto p = std::make_unique<LivePipeline>(cfg, std::move(hooks));
  if (auto r = p->init(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Pipeline>(std::move(p));
}

}  // namespace liod::app
