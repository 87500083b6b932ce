#include "liod-replay/inputs.hpp"

#include <cstdint>
#include <cstdio>

#include "liod-replay/arrival_queue.hpp"
#include "liod-replay/bag_input.hpp"
#include "liod-replay/external_imu.hpp"
#include "liod/bag/bag.hpp"
#include "liod/core/imu_arrival_guard.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/setup/sensor_setup.hpp"

namespace liod::tools {
namespace {

/// A liod-sim directory: every sweep, preceded by the IMU samples that arrive by the time the
/// sweep is complete (those up to its end, and one sample period more).
class RecordingSource final : public InputSource {
 public:
  RecordingSource(std::filesystem::path dir, std::vector<dataset::ScanIndexEntry> index,
                  std::vector<ImuSample> imu, StampNs offset_ns)
      : dir_(std::move(dir)),
        index_(std::move(index)),
        imu_(std::move(imu)),
        offset_ns_(offset_ns) {}

  bool next(InputEvent& out) override {
    while (true) {
      if (next_scan_ < index_.size()) {
        const dataset::ScanIndexEntry& e = index_[next_scan_];
        if (next_imu_ < imu_.size() &&
            (imu_[next_imu_].stamp_ns + offset_ns_ <= e.end_ns || !extra_sent_)) {
          if (imu_[next_imu_].stamp_ns + offset_ns_ > e.end_ns) extra_sent_ = true;
          out.kind = InputEvent::Kind::kImu;
          out.imu = imu_[next_imu_++];
          return true;
        }
        extra_sent_ = false;
        ++next_scan_;
        auto scan = dataset::read_scan(dir_, e);
        if (!scan) {
          std::fprintf(stderr, "liod-replay: %s (scan skipped)\n", scan.error().c_str());
          ++unreadable_;
          continue;
        }
        out.kind = InputEvent::Kind::kScan;
        out.scan = std::move(*scan);
        return true;
      }
      if (next_imu_ < imu_.size()) {
        out.kind = InputEvent::Kind::kImu;
        out.imu = imu_[next_imu_++];
        return true;
      }
      return false;
    }
  }
  [[nodiscard]] std::size_t scans() const override { return index_.size(); }
  [[nodiscard]] nlohmann::json stats() const override {
    return {{"kind", "liod-sim recording"}, {"unreadable_scans", unreadable_}};
  }

 private:
  std::filesystem::path dir_;
  std::vector<dataset::ScanIndexEntry> index_;
  std::vector<ImuSample> imu_;
  StampNs offset_ns_ = 0;
  std::size_t next_scan_ = 0;
  std::size_t next_imu_ = 0;
  bool extra_sent_ = false;
  std::size_t unreadable_ = 0;
};

/// A pcap recording through the sensor factory: datagrams in capture order, decoded into sweeps
/// and IMU samples stamped by the sensor's own clock, received at the capture time of the
/// datagram that completed them. As in the daemon, the built-in IMU's samples pass the
/// ImuArrivalGuard, and the two streams leave in arrival order (arrival_order.hpp) with the
/// capture time as both watermarks: the daemon fed the same datagrams sees the same sequence.
class PcapSource final : public InputSource, private drivers::sensor::Sink {
 public:
  PcapSource(drivers::io::PcapReader reader, std::unique_ptr<drivers::sensor::LidarStream> stream,
             ImuArrivalGuard guard)
      : reader_(std::move(reader)), stream_(std::move(stream)), queue_(std::move(guard)) {}

  bool next(InputEvent& out) override {
    while (!queue_.pop(out, datagram_.capture_ns, ended_)) {
      if (ended_) return false;
      read_one();
    }
    return true;
  }
  [[nodiscard]] std::size_t scans() const override { return scans_; }
  [[nodiscard]] nlohmann::json stats() const override {
    nlohmann::json j;
    j["kind"] = "pcap";
    j["sensor"] = std::string(stream_->model().name);
    const drivers::io::PcapCounters& c = reader_.counters();
    j["pcap"] = {{"packets_read", c.packets_read},
                 {"datagrams", c.datagrams_returned},
                 {"non_udp", c.non_udp},
                 {"filtered_out", c.filtered_out},
                 {"malformed", c.malformed},
                 {"datagrams_reassembled", c.datagrams_reassembled},
                 {"incomplete_reassemblies", c.incomplete_reassemblies}};
    nlohmann::json d;
    for (const drivers::sensor::Counter& k : stream_->stats()) d[k.name] = k.value;
    j["decoder"] = d;
    j["imu_guard"] = queue_.guard_json();
    if (!file_error_.empty()) j["file_error"] = file_error_;
    return j;
  }

 private:
  /// One datagram into the decoder, or the end of the file.
  void read_one() {
    const drivers::io::ReadStatus s = reader_.next(datagram_);
    if (s == drivers::io::ReadStatus::kDatagram) {
      (void)stream_->push(datagram_, *this);
      return;
    }
    if (s == drivers::io::ReadStatus::kError) {
      std::fprintf(stderr, "liod-replay: %s (reading stops; what was read is used)\n",
                   reader_.error().c_str());
      file_error_ = reader_.error();
    }
    stream_->flush(*this);
    ended_ = true;
  }
  void on_scan(const LidarScan& scan, const drivers::sensor::SweepInfo& /*info*/) override {
    queue_.push_scan(scan, datagram_.capture_ns);
    ++scans_;
  }
  void on_imu(const ImuSample& sample) override { queue_.push_imu(sample, datagram_.capture_ns); }

  drivers::io::PcapReader reader_;
  std::unique_ptr<drivers::sensor::LidarStream> stream_;
  ArrivalQueue queue_;
  drivers::io::UdpDatagram datagram_;
  bool ended_ = false;
  std::size_t scans_ = 0;
  std::string file_error_;
};

/// Another input with its IMU replaced by an external log: the input's own IMU events are
/// dropped, and before each sweep the external samples that arrive by the time it is complete
/// (those up to its end, and one sample more) are emitted, as RecordingSource does.
class ExternalImuSource final : public InputSource {
 public:
  ExternalImuSource(std::unique_ptr<InputSource> inner, ExternalImu imu, StampNs offset_ns)
      : inner_(std::move(inner)), imu_(std::move(imu)), offset_ns_(offset_ns) {}

  bool next(InputEvent& out) override {
    while (true) {
      if (have_scan_) {
        const std::vector<ImuSample>& s = imu_.samples;
        if (next_imu_ < s.size() &&
            (s[next_imu_].stamp_ns + offset_ns_ <= scan_.scan.end_ns || !extra_sent_)) {
          if (s[next_imu_].stamp_ns + offset_ns_ > scan_.scan.end_ns) extra_sent_ = true;
          out.kind = InputEvent::Kind::kImu;
          out.imu = s[next_imu_++];
          out.received_ns = 0;  // an external log's sample: no receive time here
          return true;
        }
        extra_sent_ = false;
        have_scan_ = false;
        out = std::move(scan_);
        return true;
      }
      if (!ended_ && inner_->next(scan_)) {
        if (scan_.kind == InputEvent::Kind::kScan) have_scan_ = true;
        continue;  // the input's own IMU samples are not used
      }
      ended_ = true;
      if (next_imu_ < imu_.samples.size()) {
        out.kind = InputEvent::Kind::kImu;
        out.imu = imu_.samples[next_imu_++];
        out.received_ns = 0;
        return true;
      }
      return false;
    }
  }
  [[nodiscard]] std::size_t scans() const override { return inner_->scans(); }
  [[nodiscard]] nlohmann::json stats() const override {
    nlohmann::json j = inner_->stats();
    j["external_imu"] = imu_.stats;
    return j;
  }

 private:
  std::unique_ptr<InputSource> inner_;
  ExternalImu imu_;
  StampNs offset_ns_ = 0;
  InputEvent scan_;
  bool have_scan_ = false;
  bool extra_sent_ = false;
  bool ended_ = false;
  std::size_t next_imu_ = 0;
};

bool is_pcap(const std::filesystem::path& p) {
  const std::string ext = p.extension().string();
  return ext == ".pcap" || ext == ".pcapng" || ext == ".cap";
}

std::expected<std::unique_ptr<InputSource>, std::string> open_own_input(
    const std::filesystem::path& path, config::LiodConfig& cfg, std::string& note,
    bool external_imu, const BagInputOptions& bag_options) {
  std::error_code ec;
  if (bag::is_bag(path)) return open_bag_input(path, cfg, note, bag_options, external_imu);
  if (std::filesystem::is_regular_file(path, ec) && is_pcap(path)) {
    auto stream = drivers::sensor::make_lidar_stream(setup::sensor_spec_from(cfg.lidar));
    if (!stream) return std::unexpected("lidar.model / lidar.metadata: " + stream.error());
    if (!external_imu && cfg.imu.source != config::ImuSource::kLidar) {
      return std::unexpected("imu.source is '" + std::string(config::to_string(cfg.imu.source)) +
                             "': a pcap carries only the LiDAR's packets; give the external "
                             "IMU's log with --imu-input FILE (a candump log for can, an Xbus "
                             "log for xsens_serial / xsens_usb)");
    }
    if (!external_imu && !(*stream)->ports().imu) {
      return std::unexpected("lidar.model " + cfg.lidar.model +
                             " has no built-in IMU: give the external IMU's log with --imu-input "
                             "FILE and imu.source can / xsens_serial / xsens_usb");
    }
    auto ext = setup::apply_metadata_extrinsic(cfg, **stream);
    if (!ext) return std::unexpected(ext.error());
    note = *ext;
    drivers::io::PcapFilter filter;
    filter.destination_ports = (*stream)->ports().all();
    if (!cfg.lidar.source_address.empty()) {
      auto ip = drivers::io::IpAddress::parse(cfg.lidar.source_address);
      if (!ip) return std::unexpected("lidar.source_address: " + ip.error());
      filter.source = *ip;
    }
    auto reader = drivers::io::PcapReader::open(path.string(), filter);
    if (!reader) return std::unexpected(reader.error());
    auto guard = ImuArrivalGuard::create();
    if (!guard) return std::unexpected(guard.error());
    return std::make_unique<PcapSource>(std::move(*reader), std::move(*stream), std::move(*guard));
  }
  if (!std::filesystem::is_directory(path, ec)) {
    return std::unexpected(
        path.string() +
        ": neither a liod-sim recording directory, a .pcap / .pcapng file nor a ROS bag");
  }
  auto index = dataset::read_scan_index(path);
  if (!index) return std::unexpected(index.error());
  std::vector<ImuSample> own_imu;
  if (!external_imu) {
    auto imu = dataset::read_imu_csv(path / "imu.csv");
    if (!imu) return std::unexpected(imu.error());
    own_imu = std::move(*imu);
  }
  return std::make_unique<RecordingSource>(path, std::move(*index), std::move(own_imu),
                                           from_seconds(cfg.odometry.extrinsic.time_offset));
}

}  // namespace

std::expected<std::unique_ptr<InputSource>, std::string> open_input(
    const std::filesystem::path& path, config::LiodConfig& cfg, std::string& note,
    const std::filesystem::path& imu_input, const BagInputOptions& bag_options) {
  auto inner = open_own_input(path, cfg, note, !imu_input.empty(), bag_options);
  if (!inner || imu_input.empty()) return inner;
  auto imu = read_external_imu(imu_input, cfg);
  if (!imu) return std::unexpected(imu.error());
  return std::make_unique<ExternalImuSource>(std::move(*inner), std::move(*imu),
                                             from_seconds(cfg.odometry.extrinsic.time_offset));
}

}  // namespace liod::tools
