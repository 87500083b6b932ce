#include "pipeline.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <Eigen/Geometry>
#include <array>
#include <chrono>
#include <cstring>
#include <optional>
#include <thread>
#include <vector>

#include "common/sensor_setup.hpp"
#include "imu_source.hpp"
#include "liod/core/clock_mapper.hpp"
#include "liod/core/odometry.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/drivers/io/udp_receiver.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "liod/publish/odometry_message.hpp"
#include "liod/runtime/notifier.hpp"
#include "liod/runtime/recycling_channel.hpp"
#include "liod/runtime/spsc_ring.hpp"

namespace liod::app {
namespace {

using Clock = std::chrono::steady_clock;

StampNs steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch())
      .count();
}

/// What the estimator hands to the publisher.
struct Output {
  enum class Kind : std::uint8_t { kScan, kImuRate };
  Kind kind = Kind::kScan;
  StampNs sensor_ns = 0;
  bool mapped = false;
  StampNs host_minus_sensor_ns = 0;
  NavState state;
  Mat24 covariance = Mat24::Zero();
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();
  OdometryStatus status = OdometryStatus::kInitializing;
  double min_info_pos = 0.0;
  double min_info_rot = 0.0;
  std::size_t map_points = 0;
  int valid_correspondences = 0;
  double total_ms = 0.0;
  StampNs latency_ns = 0;  ///< last packet's arrival (steady clock) to the end of the update
};

class LivePipeline final : public Pipeline {
 public:
  LivePipeline(config::LiodConfig cfg, PipelineHooks hooks)
      : cfg_(std::move(cfg)), hooks_(std::move(hooks)) {}
  ~LivePipeline() override { stop(); }

  std::expected<void, std::string> init() {
    auto notifier = runtime::Notifier::create();
    if (!notifier) return std::unexpected("runtime: " + notifier.error());
    notifier_ = std::move(*notifier);

    const drivers::sensor::SensorSpec spec = tools::sensor_spec_from(cfg_.lidar);
    auto lidar_stream = drivers::sensor::make_lidar_stream(spec);
    if (!lidar_stream)
      return std::unexpected("lidar.model / lidar.metadata: " + lidar_stream.error());
    lidar_stream_ = std::move(*lidar_stream);

    // The same extrinsic rule as liod-replay: an Ouster's from its metadata (with imu.rotation).
    if (auto ext = tools::apply_metadata_extrinsic(cfg_, *lidar_stream_); !ext) {
      return std::unexpected(ext.error());
    }
    remap_axes_ = !cfg_.imu.rotation.isIdentity(0.0);
    auto odo = Odometry::create(cfg_.odometry, &steady_ns);
    if (!odo) return std::unexpected(odo.error());
    odometry_.emplace(std::move(*odo));
    SyncConfig sc;
    sc.time_offset_s = cfg_.odometry.extrinsic.time_offset;
    sync_.emplace(sc);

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
      auto r = drivers::io::UdpReceiver::open(o);
      if (!r) {
        return std::unexpected("UDP port " + std::to_string(port) +
                               " (lidar.port / lidar.imu_port, " + "lidar.bind_address " +
                               cfg_.lidar.bind_address + "): " + r.error());
      }
      return r;
    };
    auto lidar_rx = open(lidar_stream_->ports().lidar);
    if (!lidar_rx) return std::unexpected(lidar_rx.error());
    lidar_rx_.emplace(std::move(*lidar_rx));
    auto imu_source = make_imu_source(cfg_, spec, *lidar_stream_, open);
    if (!imu_source) return std::unexpected(imu_source.error());
    imu_source_ = std::move(*imu_source);

    publish::PublisherConfig pc;
    pc.domain_id = static_cast<std::uint32_t>(cfg_.publish.domain_id);
    pc.odometry_topic = cfg_.publish.odometry_topic;
    pc.imu_rate_topic = cfg_.publish.imu_rate_topic;
    pc.tf_topic = cfg_.publish.tf_topic;
    pc.cloud_topic = cfg_.publish.cloud_topic;
    pc.diagnostics_topic = cfg_.publish.diagnostics_topic;
    pc.odom_frame = cfg_.publish.odom_frame;
    pc.base_frame = cfg_.publish.base_frame;
    pc.qos_depth = cfg_.publish.qos_depth;
    pc.publish_imu_rate = cfg_.publish.imu_rate;
    pc.publish_tf = cfg_.publish.tf;
    pc.publish_cloud = false;
    pc.publish_diagnostics = true;
    auto pub = publish::DdsPublisher::create(pc);
    if (!pub) return std::unexpected("publish (DDS): " + pub.error());
    publisher_.emplace(std::move(*pub));

    scans_ = std::make_unique<runtime::RecyclingChannel<LidarScan>>(
        static_cast<std::size_t>(cfg_.runtime.lidar_ring_capacity),
        static_cast<std::size_t>(cfg_.runtime.lidar_ring_capacity) + 2, [] {
          LidarScan s;
          s.points.reserve(131072);
          return s;
        });
    imu_ = std::make_unique<runtime::SpscRing<ImuRecord>>(
        static_cast<std::size_t>(cfg_.runtime.imu_ring_capacity));
    outputs_ = std::make_unique<runtime::SpscRing<Output>>(
        static_cast<std::size_t>(cfg_.runtime.result_ring_capacity));
    pending_imu_.reserve(4096);
    log(LogLevel::kInfo, "lidar " + std::string(lidar_stream_->model().name) + " on UDP " +
                             std::to_string(lidar_stream_->ports().lidar) + ", IMU " +
                             cfg_.imu.source + " on " + imu_source_->describe() + ", publishing " +
                             publisher_->dds_topic(publish::Stream::kOdometry) + " on domain " +
                             std::to_string(cfg_.publish.domain_id));
    return {};
  }

  std::expected<void, std::string> start() override {
    if (cfg_.runtime.mlockall && ::mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
      log(LogLevel::kWarning, std::string("runtime.mlockall: mlockall failed: ") +
                                  std::strerror(errno) + " (needs CAP_IPC_LOCK or LimitMEMLOCK)");
    }
    lidar_thread_ = std::thread([this] { lidar_loop(); });
    imu_thread_ = std::thread([this] { imu_loop(); });
    estimator_thread_ = std::thread([this] { estimator_loop(); });
    publisher_thread_ = std::thread([this] { publisher_loop(); });
    return {};
  }

  void stop() override {
    stop_.store(true, std::memory_order_release);
    if (notifier_) notifier_->request_stop();
    for (std::thread* t : {&lidar_thread_, &imu_thread_, &estimator_thread_, &publisher_thread_}) {
      if (t->joinable()) t->join();
    }
  }

  [[nodiscard]] PipelineSnapshot snapshot() const override {
    PipelineSnapshot s;
    s.lidar_datagrams = lidar_datagrams_.load(std::memory_order_relaxed);
    s.imu_datagrams = imu_source_->counters().packets.load(std::memory_order_relaxed);
    s.scans_received = scans_received_.load(std::memory_order_relaxed);
    s.scans_dropped = scans_dropped_.load(std::memory_order_relaxed);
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
    return s;
  }

 private:
  void log(LogLevel level, const std::string& text) {
    if (hooks_.log) hooks_.log(level, text);
  }

  // ---- LiDAR data thread: datagrams -> sweeps -> scan channel.
  struct ScanSink final : drivers::sensor::Sink {
    LivePipeline* self = nullptr;
    void on_scan(const LidarScan& scan, const drivers::sensor::SweepInfo& /*info*/) override {
      LidarScan slot;
      if (!self->scans_->acquire(slot)) {
        self->scans_dropped_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      slot.start_ns = scan.start_ns;
      slot.end_ns = scan.end_ns;
      slot.points.assign(scan.points.begin(), scan.points.end());
      self->scans_->publish(std::move(slot));
      self->scans_received_.fetch_add(1, std::memory_order_relaxed);
      self->last_scan_arrival_ns_.store(steady_ns(), std::memory_order_relaxed);
      self->notifier_->notify();
    }
    void on_imu(const ImuSample& /*sample*/) override {}
  };

  void lidar_loop() {
    ScanSink sink;
    sink.self = this;
    while (!stop_.load(std::memory_order_acquire)) {
      auto batch = lidar_rx_->receive(100);
      if (!batch) {
        lidar_error_.store(true, std::memory_order_relaxed);
        continue;
      }
      for (const drivers::io::UdpDatagram& d : *batch) {
        lidar_datagrams_.fetch_add(1, std::memory_order_relaxed);
        last_lidar_packet_ns_.store(steady_ns(), std::memory_order_relaxed);
        (void)lidar_stream_->push(d, sink);
      }
    }
  }

  // ---- IMU thread: the configured source -> IMU ring (records on the estimator's clock).
  struct RingSink final : ImuRecordSink {
    LivePipeline* self = nullptr;
    void on_record(const ImuRecord& record) override {
      if (self->imu_->push_drop_oldest(ImuRecord(record))) {
        self->imu_dropped_.fetch_add(1, std::memory_order_relaxed);
      }
      self->imu_samples_.fetch_add(1, std::memory_order_relaxed);
      self->notifier_->notify();
    }
  };

  void imu_loop() {
    RingSink sink;
    sink.self = this;
    while (!stop_.load(std::memory_order_acquire)) imu_source_->poll(sink);
    imu_source_->close();
  }

  // ---- Estimator thread.
  void configure_estimator_thread() {
    if (cfg_.runtime.estimator_cpu >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<unsigned>(cfg_.runtime.estimator_cpu), &set);
      if (const int e = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); e != 0) {
        affinity_error_ = std::strerror(e);
      }
    }
    if (cfg_.runtime.realtime_priority > 0) {
      sched_param p{};
      p.sched_priority = cfg_.runtime.realtime_priority;
      if (const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p); e != 0) {
        priority_error_ = std::strerror(e);
      }
    }
  }

  void push_output(Output&& o) {
    (void)outputs_->push_drop_oldest(std::move(o));
    notifier_->notify();
  }

  void estimator_loop() {
    configure_estimator_thread();
    ScanBundle bundle;
    ImuRecord rec;
    LidarScan scan;
    StampNs last_scan_end_ns = 0;
    while (!stop_.load(std::memory_order_acquire)) {
      (void)notifier_->wait_for([this] { return imu_->has_data() || scans_->has_data(); },
                                std::chrono::milliseconds(100));
      while (imu_->try_pop(rec)) {
        // imu.rotation: the device's axes into liod's IMU frame (identity: nothing to do).
        if (remap_axes_) tools::remap_imu_axes(cfg_.imu, rec.sample);
        last_imu_ = rec;
        have_imu_ = true;
        sync_->push_imu(rec.sample);
        if (pending_imu_.size() < pending_imu_.capacity()) pending_imu_.push_back(rec.sample);
        if (odometry_->initialized() && cfg_.publish.imu_rate) {
          Output o;
          if (odometry_->predict(pending_imu_, rec.sample.stamp_ns, o.state)) {
            o.kind = Output::Kind::kImuRate;
            o.sensor_ns = rec.sample.stamp_ns + from_seconds(cfg_.odometry.extrinsic.time_offset);
            o.mapped = rec.mapped;
            o.host_minus_sensor_ns = rec.host_minus_sensor_ns;
            o.covariance = last_covariance_;
            o.gyro_radps = rec.sample.gyro_radps - o.state.bg;
            push_output(std::move(o));
          }
        }
      }
      while (scans_->receive(scan)) {
        // A sensor clock that runs backwards by more than a second (reboot, PTP step): the
        // state cannot be trusted across it; start again.
        if (last_scan_end_ns != 0 && scan.end_ns + kNsPerSecond < last_scan_end_ns) {
          odometry_->reset();
          sync_->reset();
          pending_imu_.clear();
          resets_.fetch_add(1, std::memory_order_relaxed);
        }
        last_scan_end_ns = scan.end_ns;
        // The filled points go to the synchronizer; the channel object goes back to the LiDAR
        // thread with a buffer the synchronizer no longer needs (capacity kept), so the LiDAR
        // thread fills the next sweep without allocating.
        LidarScan filled;
        filled.points.swap(scan.points);
        filled.start_ns = scan.start_ns;
        filled.end_ns = scan.end_ns;
        sync_->push_scan(std::move(filled));
        (void)sync_->recycle(scan.points);
        scans_->release(std::move(scan));
        scan = LidarScan{};
        while (sync_->pop(bundle)) process(bundle);
      }
    }
  }

  void process(const ScanBundle& bundle) {
    const OdometryResult r = odometry_->process(bundle);
    scans_processed_.fetch_add(1, std::memory_order_relaxed);
    status_counts_[static_cast<std::size_t>(r.health.status) % status_counts_.size()].fetch_add(
        1, std::memory_order_relaxed);
    if (r.health.status == OdometryStatus::kSkipped) last_skip_reason_.store(r.health.skip_reason);
    last_progress_ns_.store(steady_ns(), std::memory_order_relaxed);
    // IMU samples after the scan's end are what the next high-rate predictions start from.
    const StampNs end_imu = r.state.stamp_ns;
    std::size_t keep = 0;
    for (const ImuSample& s : pending_imu_) {
      if (s.stamp_ns > end_imu) pending_imu_[keep++] = s;
    }
    pending_imu_.resize(keep);
    if (!r.has_pose || r.health.status == OdometryStatus::kSkipped) {
      status_.store(static_cast<int>(r.health.status), std::memory_order_relaxed);
      return;
    }
    last_covariance_ = r.covariance;
    Output o;
    o.kind = Output::Kind::kScan;
    o.sensor_ns = r.stamp_ns;
    o.mapped = have_imu_ && last_imu_.mapped;
    o.host_minus_sensor_ns = last_imu_.host_minus_sensor_ns;
    o.state = r.state;
    o.covariance = r.covariance;
    o.gyro_radps = (have_imu_ ? last_imu_.sample.gyro_radps : Eigen::Vector3d::Zero()) - r.state.bg;
    o.status = r.health.status;
    o.min_info_pos = r.health.min_info_pos;
    o.min_info_rot = r.health.min_info_rot;
    o.map_points = r.health.map_points;
    o.valid_correspondences = r.health.valid_correspondences;
    o.total_ms = r.timing.total_ms;
    o.latency_ns = steady_ns() - last_scan_arrival_ns_.load(std::memory_order_relaxed);
    status_.store(static_cast<int>(r.health.status), std::memory_order_relaxed);
    push_output(std::move(o));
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
    if (!affinity_error_.empty())
      log(LogLevel::kWarning, "runtime.estimator_cpu: " + affinity_error_);
    if (!priority_error_.empty()) {
      log(LogLevel::kWarning, "runtime.realtime_priority: SCHED_FIFO refused: " + priority_error_ +
                                  " (needs CAP_SYS_NICE)");
    }
    while (!stop_.load(std::memory_order_acquire)) {
      // Outputs are drained at their own pace; the estimator never waits for DDS.
      while (outputs_->try_pop(o)) publish(o);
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
      // The watchdog is fed only while the estimator makes progress (or is legitimately idle
      // because no data arrives yet, which STATUS says).
      const StampNs progress = last_progress_ns_.load(std::memory_order_relaxed);
      const bool progressing = progress != 0 && now - progress < stall_ns;
      if (hooks_.watchdog_interval_ns > 0 && now >= next_watchdog_ns &&
          (progressing || (!ready && now - started_ns < stall_ns))) {
        next_watchdog_ns = now + hooks_.watchdog_interval_ns;
        notify("WATCHDOG=1");
      }
      if (now >= next_status_ns) {
        next_status_ns = now + kNsPerSecond;
        const PipelineSnapshot s = snapshot();
        const char* state = !ready                      ? "waiting for data"
                            : !odometry_->initialized() ? "initialising"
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
      (void)notifier_->wait_for([this] { return outputs_->has_data(); },
                                std::chrono::milliseconds(50));
    }
    notify("STOPPING=1");
  }

  void notify(const std::string& s) {
    if (hooks_.notify) hooks_.notify(s);
  }

  void publish(const Output& o) {
    const bool host = cfg_.publish.stamp_source == "host";
    if (host && !o.mapped) {
      ++unmapped_;
      unmapped_published_.fetch_add(1, std::memory_order_relaxed);
      return;  // never publish a stamp we cannot place on the host clock
    }
    const StampNs stamp = host ? o.sensor_ns + o.host_minus_sensor_ns : o.sensor_ns;
    const publish::OdometryMessage m =
        publish::make_odometry_message(stamp, o.state, o.covariance, o.gyro_radps);
    if (o.kind == Output::Kind::kScan) {
      if (auto r = publisher_->publish_odometry(m); !r) {
        log(LogLevel::kError, "publish odometry: " + r.error());
        return;
      }
      if (cfg_.publish.tf) (void)publisher_->publish_tf(m);
      odometry_published_.fetch_add(1, std::memory_order_relaxed);
      last_out_ = o;
      have_out_ = true;
    } else {
      if (auto r = publisher_->publish_imu_rate_odometry(m); r) {
        imu_rate_published_.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }

  void publish_diagnostics(bool ready, bool lidar_stale, bool imu_stale) {
    using Level = publish::DiagnosticEntry::Level;
    const PipelineSnapshot s = snapshot();
    std::vector<publish::DiagnosticEntry> entries(2);
    publish::DiagnosticEntry& in = entries[0];
    in.name = "liod: inputs";
    in.hardware_id = std::string(lidar_stream_->model().name);
    in.level = (lidar_stale || imu_stale) ? Level::kError : Level::kOk;
    in.message = !ready ? "waiting for data" : (lidar_stale || imu_stale) ? "input stalled" : "ok";
    const auto& lc = lidar_rx_->counters();
    in.values = {{"lidar_datagrams", std::to_string(s.lidar_datagrams)},
                 {"imu_datagrams", std::to_string(s.imu_datagrams)},
                 {"lidar_kernel_drops", std::to_string(lc.kernel_drops)},
                 {"lidar_filtered_source", std::to_string(lc.filtered_source)},
                 {"scans_received", std::to_string(s.scans_received)},
                 {"scans_dropped", std::to_string(s.scans_dropped)},
                 {"imu_samples", std::to_string(s.imu_samples)},
                 {"imu_dropped", std::to_string(s.imu_dropped)},
                 {"stamps_unmapped", std::to_string(unmapped_)},
                 {"imu_source", cfg_.imu.source + " " + imu_source_->describe()},
                 {"imu_clock_placed", std::to_string(s.clock_placed)},
                 {"imu_clock_unplaced", std::to_string(s.clock_unplaced)}};
    for (auto& kv : imu_source_->diagnostics()) in.values.push_back(std::move(kv));
    for (const drivers::sensor::Counter& c : lidar_stream_->stats()) {
      if (c.name == "malformed" || c.name == "dropped")
        in.values.emplace_back("lidar_" + c.name, std::to_string(c.value));
    }
    publish::DiagnosticEntry& est = entries[1];
    est.name = "liod: estimator";
    const auto status = static_cast<OdometryStatus>(status_.load(std::memory_order_relaxed));
    est.level = status == OdometryStatus::kDegenerate ? Level::kWarn
                : status == OdometryStatus::kSkipped  ? Level::kWarn
                                                      : Level::kOk;
    est.message = to_string(status);
    est.values = {{"scans_processed", std::to_string(s.scans_processed)},
                  {"odometry_published", std::to_string(s.odometry_published)},
                  {"resets", std::to_string(s.resets)}};
    if (have_out_) {
      est.values.emplace_back("map_points", std::to_string(last_out_.map_points));
      est.values.emplace_back("min_info_pos", std::to_string(last_out_.min_info_pos));
      est.values.emplace_back("min_info_rot", std::to_string(last_out_.min_info_rot));
      est.values.emplace_back("correspondences", std::to_string(last_out_.valid_correspondences));
      est.values.emplace_back("scan_time_ms", std::to_string(last_out_.total_ms));
      est.values.emplace_back("latency_ms",
                              std::to_string(static_cast<double>(last_out_.latency_ns) * 1e-6));
    }
    const StampNs stamp =
        have_out_ ? last_out_.sensor_ns +
                        (cfg_.publish.stamp_source == "host" ? last_out_.host_minus_sensor_ns : 0)
                  : 0;
    (void)publisher_->publish_diagnostics(stamp, entries);
  }

  config::LiodConfig cfg_;
  PipelineHooks hooks_;
  std::atomic<bool> stop_{false};
  std::unique_ptr<runtime::Notifier> notifier_;
  std::unique_ptr<drivers::sensor::LidarStream> lidar_stream_;
  std::optional<drivers::io::UdpReceiver> lidar_rx_;
  std::unique_ptr<ImuSource> imu_source_;  // polled by the IMU thread only
  std::optional<Odometry> odometry_;  // estimator thread only (initialized() read by publisher)
  std::optional<ScanImuSynchronizer> sync_;
  std::optional<publish::DdsPublisher> publisher_;  // publisher thread only
  std::unique_ptr<runtime::RecyclingChannel<LidarScan>> scans_;
  std::unique_ptr<runtime::SpscRing<ImuRecord>> imu_;
  std::unique_ptr<runtime::SpscRing<Output>> outputs_;
  // Estimator-thread state.
  std::vector<ImuSample> pending_imu_;
  bool remap_axes_ = false;
  ImuRecord last_imu_;
  bool have_imu_ = false;
  Mat24 last_covariance_ = Mat24::Zero();
  std::string affinity_error_;
  std::string priority_error_;
  // Publisher-thread state.
  Output last_out_;
  bool have_out_ = false;
  std::uint64_t unmapped_ = 0;
  std::uint64_t imu_errors_seen_ = 0;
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
  std::array<std::atomic<std::uint64_t>, 5> status_counts_{};
  std::atomic<const char*> last_skip_reason_{""};
  std::atomic<std::uint64_t> unmapped_published_{0};
  std::atomic<StampNs> last_lidar_packet_ns_{0};
  std::atomic<StampNs> last_scan_arrival_ns_{0};
  std::atomic<StampNs> last_progress_ns_{0};
  std::atomic<int> status_{0};
  std::atomic<bool> lidar_error_{false};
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
