#include "pipeline.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <optional>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "estimator_stage.hpp"
#include "host_clock.hpp"
#include "imu_source.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry.hpp"
#include "liod/drivers/io/udp_receiver.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "liod/runtime/failure_episodes.hpp"
#include "liod/runtime/notifier.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/runtime/spsc_ring.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/runtime/thread_role.hpp"
#include "liod/setup/sensor_setup.hpp"
#include "output_stage.hpp"
#include "pipeline_parts.hpp"
#include "supervisor.hpp"

namespace liod::app {
namespace {

/// IMU samples the high-rate pose propagates through at most (seconds without a scan update at
/// any IMU rate liod supports); beyond, high-rate poses pause, counted.
constexpr std::size_t kMaxFastSamples = 4096;

/// Points a scan slot's buffer holds without growing (the largest sweeps liod reads, 128 x 1024,
/// fit); larger sweeps grow it once, to twice their size.
constexpr std::size_t kScanSlotPoints = 131072;

/// The threads and what joins them: the LiDAR thread (datagrams -> sweeps -> scan ring), the IMU
/// thread (the source -> ImuConditioner -> IMU ring, and the publisher's IMU ring), the
/// estimator thread (EstimatorStage: LiveOdometry) and the publisher thread (OutputStage onto
/// DDS; and the supervision: logs, sd_notify, /diagnostics). Each thread writes its own
/// counters struct (pipeline_parts.hpp).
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
    imu_conditioner_ = ImuConditioner(cfg_.imu.rotation);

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

    // On a prior map: map -> odom, the map pose and the /initialpose reader.
    cfg_.publish.dds.publish_map = cfg_.odometry.map.mode != MapMode::kOdometry;
    auto pub = publish::DdsPublisher::create(cfg_.publish.dds);
    if (!pub) return std::unexpected("publish (DDS): " + pub.error());
    return make_stages(std::move(*pub));
  }

  /// The rings and the estimator's and publisher's work, once the devices and DDS are open.
  std::expected<void, std::string> make_stages(publish::DdsPublisher publisher) {
    scans_ = std::make_unique<runtime::RecyclingChannel<ScanSlot>>(
        static_cast<std::size_t>(cfg_.runtime.lidar_ring_capacity),
        static_cast<std::size_t>(cfg_.runtime.lidar_ring_capacity) + 2, [] {
          ScanSlot s;
          s.scan.points.reserve(kScanSlotPoints);
          return s;
        });
    if (cfg_.publish.dds.publish_cloud || cfg_.publish.dds.publish_cloud_body) {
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
    fast_imu_ = std::make_unique<runtime::SpscRing<FastImuRecord>>(
        static_cast<std::size_t>(cfg_.runtime.imu_ring_capacity));

    // The estimator's pool and map-rebuild threads, with the estimator's role.
    executor_.emplace(runtime::ThreadExecutorConfig::for_estimator(
        cfg_.odometry.update.num_threads, cfg_.odometry.map.background_rebuild,
        runtime::ThreadRole::kEstimator));
    auto odo = Odometry::create(cfg_.odometry, &steady_ns, *executor_);
    if (!odo) return std::unexpected(odo.error());
    // A prior map (mapping.mode localization / mapping_on_prior): its tiles around the start.
    auto prior = setup::PriorMapKeeper::open(cfg_.odometry.map);
    if (!prior) return std::unexpected(prior.error());
    if (prior->has_value()) {
      if (auto ok = (*prior)->update(*odo, cfg_.odometry.map.initial_position); !ok) {
        return std::unexpected("mapping.prior_map: " + ok.error());
      }
      log(LogLevel::kInfo, "prior map " + cfg_.odometry.map.prior_map + ": " +
                               std::to_string((*prior)->loaded_tiles()) + " of " +
                               std::to_string((*prior)->tiles()) + " tiles loaded, " +
                               std::to_string(odo->map_size()) + " points");
    }
    estimator_.emplace(
        LiveOdometry(config::live_odometry_config(cfg_), std::move(*odo)),
        EstimatorLinks{*imu_, *scans_, imu_watermark_, scan_watermark_, *notifier_, *outputs_,
                       clouds_.get(), *output_notifier_, estimator_counters_},
        std::move(*prior));
    if (auto slot = publisher.pose_requests()) {
      estimator_->take_pose_requests(
          std::move(slot), {cfg_.frames.imu_in_base_rotation, cfg_.frames.imu_in_base_translation},
          cfg_.publish.dds.map_frame);
    }
    OutputOptions oo;
    oo.host_stamps = cfg_.publish.stamp_source == config::StampSource::kHost;
    oo.imu_rate = cfg_.publish.dds.publish_imu_rate;
    oo.tf = cfg_.publish.dds.publish_tf;
    oo.path = cfg_.publish.dds.publish_path;
    oo.path_max_poses = static_cast<std::size_t>(cfg_.publish.dds.path_max_poses);
    oo.path_min_distance_m = cfg_.publish.dds.path_min_distance_m;
    oo.cloud_body = cfg_.publish.dds.publish_cloud_body;
    oo.map = cfg_.publish.dds.publish_map;
    oo.T_base_imu = {cfg_.frames.imu_in_base_rotation, cfg_.frames.imu_in_base_translation};
    // After apply_metadata_extrinsic: an Ouster's metadata extrinsic when it is used.
    oo.T_imu_lidar = {cfg_.odometry.extrinsic.extrinsic_R, cfg_.odometry.extrinsic.extrinsic_T};
    oo.time_offset_ns = from_seconds(cfg_.odometry.extrinsic.time_offset);
    oo.imu_rate_poses = {.imu_gap_ns = from_seconds(cfg_.runtime.imu_gap),
                         .max_samples = kMaxFastSamples};
    oo.drift = cfg_.publish.drift;
    oo.log = [this](LogLevel level, const std::string& text) { log(level, text); };
    output_.emplace(std::move(publisher),
                    OutputLinks{*outputs_, *fast_imu_, clouds_.get(), publisher_counters_},
                    std::move(oo));
    if (auto r = output_->publish_static_frames(); !r) {
      return std::unexpected("publish (DDS): tf_static: " + r.error());
    }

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
                             output_->publisher().dds_topic(publish::Stream::kOdometry));
    const publish::DdsNetworkPlan& net = output_->publisher().network();
    for (const std::string& w : net.warnings) log(LogLevel::kWarning, "publish (DDS): " + w);
    log(LogLevel::kInfo, net.summary());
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
    estimator_thread_ = std::thread([this] {
      runtime::set_thread_role(ThreadRole::kEstimator, "liod-estimator");
      estimator_->run(stop_estimator_);
    });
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
    PipelineSnapshot s = read_counters(lidar_counters_, imu_counters_, imu_source_->counters(),
                                       estimator_counters_, publisher_counters_);
    s.lidar_receive_errors = lidar_failures_.failures();
    return s;
  }
  [[nodiscard]] LatencyBreakdown latency_breakdown() const override {
    return read_breakdown(publisher_counters_);
  }

  std::expected<std::size_t, std::string> save_map(const std::filesystem::path& path) override {
    if (estimator_thread_.joinable()) return std::unexpected("the estimator is still running");
    return estimator_->save_map(path);
  }

 private:
  void log(LogLevel level, const std::string& text) {
    if (hooks_.log) hooks_.log(level, text);
  }
  void notify(const std::string& s) {
    if (hooks_.notify) hooks_.notify(s);
  }

  /// A device thread delivered everything received up to `w`: the estimator is woken when it
  /// waits for that (needed).
  void advance_watermark(Watermark& m, StampNs w) {
    if (w <= m.delivered.load(std::memory_order_relaxed)) return;
    // seq_cst with the estimator's store of `needed` and its second look: either it sees this
    // watermark, or this sees its need.
    m.delivered.store(w, std::memory_order_seq_cst);
    if (w >= m.needed.load(std::memory_order_seq_cst)) notifier_->notify();
  }

  // ---- LiDAR data thread: datagrams -> sweeps -> scan channel.
  struct ScanSink final : drivers::sensor::Sink {
    LivePipeline* self = nullptr;
    void on_scan(const LidarScan& scan, const drivers::sensor::SweepInfo& /*info*/) override {
      LidarThreadCounters& c = self->lidar_counters_;
      ScanSlot slot;
      if (!self->scans_->acquire(slot)) {
        c.scans_dropped.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      slot.scan.start_ns = scan.start_ns;
      slot.scan.end_ns = scan.end_ns;
      // The slot's buffer comes back from the synchronizer (a spare of an earlier sweep's size):
      // one smaller than this sweep grows once with room to spare, instead of to each larger
      // sweep in turn (an allocation and its page faults on this thread, at the latency's start).
      if (slot.scan.points.capacity() < scan.points.size()) {
        slot.scan.points.reserve(std::max(2 * scan.points.size(), kScanSlotPoints));
      }
      slot.scan.points.assign(scan.points.begin(), scan.points.end());
      slot.received_ns = received_ns;
      slot.queued_ns = realtime_ns();
      self->scans_->publish(std::move(slot));
      c.scans_received.fetch_add(1, std::memory_order_relaxed);
      self->notifier_->notify();
    }
    void on_imu(const ImuSample& /*sample*/) override {}
    StampNs received_ns = 0;  ///< the datagram being pushed (CLOCK_REALTIME kernel stamp)
  };

  void lidar_loop() {
    ScanSink sink;
    sink.self = this;
    LidarThreadCounters& c = lidar_counters_;
    constexpr auto kRelaxed = std::memory_order_relaxed;
    while (!stop_inputs_.load(std::memory_order_acquire)) {
      // Everything received before `asked` is queued by now: once processed, the LiDAR stream's
      // watermark (arrival_order.hpp) may pass it.
      const StampNs asked = realtime_ns();
      auto batch = lidar_rx_->receive(kUdpReceiveTimeoutMs);
      if (!batch) {
        const runtime::HousekeepingScope rare_event;  // the error's text
        pause_inputs(lidar_failures_.on_failure(batch.error()));
        continue;
      }
      lidar_failures_.on_success();
      for (const drivers::io::UdpDatagram& d : *batch) {
        c.datagrams.fetch_add(1, kRelaxed);
        c.last_packet_ns.store(steady_ns(), kRelaxed);
        sink.received_ns = d.capture_ns;
        (void)lidar_stream_->push(d, sink);
      }
      advance_watermark(scan_watermark_, delivered_up_to(*batch, asked, kUdpReceiveTimeoutMs));
      // The stream's and receiver's counters are plain fields of this thread: mirrored.
      const drivers::sensor::CommonCounters& sc = lidar_stream_->counters();
      c.malformed.store(sc.malformed, kRelaxed);
      c.late.store(sc.dropped, kRelaxed);
      for (std::size_t i = 0; i < c.drops.size(); ++i)
        c.drops[i].store(sc.drops.count[i], kRelaxed);
      c.kernel_drops.store(lidar_rx_->counters().kernel_drops, kRelaxed);
      c.filtered_source.store(lidar_rx_->counters().filtered_source, kRelaxed);
    }
    // Nothing more comes from this stream.
    advance_watermark(scan_watermark_, kNoWatermarkLimit);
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
      ImuThreadCounters& c = self->imu_counters_;
      ImuRecord r = record;
      // Implausible readings dropped, imu.rotation applied (live_odometry.hpp).
      if (!self->imu_conditioner_.condition(r.sample)) {
        c.implausible.store(self->imu_conditioner_.implausible(), std::memory_order_relaxed);
        return;
      }
      if (self->cfg_.publish.dds.publish_imu_rate) {
        (void)self->fast_imu_->push_drop_oldest(FastImuRecord{r, realtime_ns()});
        self->output_notifier_->notify();
      }
      if (self->imu_->push_drop_oldest(std::move(r))) {
        c.dropped.fetch_add(1, std::memory_order_relaxed);
      }
      c.samples.fetch_add(1, std::memory_order_relaxed);
      self->notifier_->notify();
    }
    void on_delivered(StampNs received_ns) override {
      self->advance_watermark(self->imu_watermark_, received_ns);
    }
  };

  void imu_loop() {
    RingSink sink;
    sink.self = this;
    while (!stop_inputs_.load(std::memory_order_acquire)) imu_source_->poll(sink);
    imu_source_->close();
    advance_watermark(imu_watermark_, kNoWatermarkLimit);
  }

  // ---- Publisher thread: DDS, diagnostics, systemd notifications.
  void publisher_loop() {
    Supervisor supervisor(
        SupervisorLinks{cfg_, hooks_, *lidar_stream_, lidar_counters_, lidar_failures_,
                        imu_counters_, *imu_source_, estimator_counters_, *output_,
                        clouds_ != nullptr, [this] { return snapshot(); }},
        steady_ns());
    for (bool last_pass = false; !last_pass;) {
      // After stop_publisher_ one more pass publishes what the estimator produced last.
      last_pass = stop_publisher_.load(std::memory_order_acquire);
      // Outputs are drained at their own pace; the estimator never waits for DDS.
      output_->drain();
      if (last_pass) break;
      {
        // Events, STATUS, diagnostics (strings; not the hot path).
        const runtime::HousekeepingScope housekeeping;
        const StampNs begin = steady_ns();
        supervisor.tick(begin);
        publisher_counters_.housekeeping.add(steady_ns() - begin);
      }
      (void)output_notifier_->wait_for([this] { return output_->has_data(); },
                                       std::chrono::milliseconds(50));
    }
    supervisor.stopping();
  }

  config::LiodConfig cfg_;
  PipelineHooks hooks_;
  std::atomic<bool> stop_inputs_{false};
  std::atomic<bool> stop_estimator_{false};
  std::atomic<bool> stop_publisher_{false};
  std::unique_ptr<runtime::Notifier> notifier_;         // the estimator waits on it
  std::unique_ptr<runtime::Notifier> output_notifier_;  // the publisher waits on it
  // The rings.
  std::unique_ptr<runtime::RecyclingChannel<ScanSlot>> scans_;  // LiDAR -> estimator
  std::unique_ptr<runtime::SpscRing<ImuRecord>> imu_;           // IMU -> estimator
  std::unique_ptr<runtime::SpscRing<FastImuRecord>> fast_imu_;  // IMU -> publisher
  std::unique_ptr<runtime::SpscRing<Output>> outputs_;          // estimator -> publisher
  // null unless publish.cloud or publish.cloud_body
  std::unique_ptr<runtime::RecyclingChannel<CloudSlot>> clouds_;
  Watermark imu_watermark_;
  Watermark scan_watermark_;
  // LiDAR thread.
  std::unique_ptr<drivers::sensor::LidarStream> lidar_stream_;
  std::optional<drivers::io::UdpReceiver> lidar_rx_;
  LidarThreadCounters lidar_counters_;
  // LiDAR socket errors (the LiDAR thread retries with a back-off; the publisher reports).
  runtime::FailureEpisodes lidar_failures_{std::chrono::milliseconds(10), std::chrono::seconds(1)};
  // IMU thread.
  std::unique_ptr<ImuSource> imu_source_;
  ImuConditioner imu_conditioner_;  // plausibility and imu.rotation
  ImuThreadCounters imu_counters_;
  // Estimator thread, and its pool and map-rebuild threads (outlive estimator_, which uses them).
  std::optional<runtime::ThreadExecutor> executor_;
  std::optional<EstimatorStage> estimator_;
  EstimatorCounters estimator_counters_;
  // Publisher thread.
  std::optional<OutputStage> output_;
  PublisherCounters publisher_counters_;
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
