// lidar.model: auto. An Ouster is named by its metadata JSON (prod_line, pixels_per_column; the
// beams' vertical field of view where prod_line is missing); Velodyne, Hesai and Livox by their
// packets (velodyne::identify_model, hesai::identify_model, the Livox SDK2 header). Without
// metadata the stream holds the first datagrams until one identifies the sensor, then builds the
// vendor's stream and hands it everything held, in order.
#include <algorithm>
#include <cstdio>
#include <utility>

#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"
#include "streams.hpp"
#ifdef LIOD_HAVE_HESAI
#include "liod/drivers/hesai/hesai.hpp"
#endif
#ifdef LIOD_HAVE_LIVOX
#include "liod/drivers/livox/livox.hpp"
#endif

namespace liod::drivers::sensor {
namespace {

namespace vel = liod::drivers::velodyne;
using detail::count_drop;

/// Datagrams held at most while no model is identified; beyond, detection has failed.
constexpr std::size_t kMaxHeld = 256;
/// Velodyne data packets to collect for the timing evidence (the median of their steps).
constexpr std::size_t kVelodyneWindow = 8;
// Vertical field of view [deg] separating the Ouster product lines (OS0 90, OS1 45 (gen 1: 33),
// OS2 22.5 deg).
constexpr double kOs0MinFovDeg = 60.0;
constexpr double kOs2MaxFovDeg = 30.0;

std::string fixed1(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.1f", v);
  return buf;
}

/// A datagram with its own copy of the payload.
struct HeldDatagram {
  io::UdpDatagram datagram;
  std::vector<std::uint8_t> bytes;
};

/// Holds datagrams until a model is identified, then forwards everything to that model's stream.
class DetectingStream final : public LidarStream {
 public:
  explicit DetectingStream(SensorSpec spec) : spec_(std::move(spec)) {
    ports_ = detail::velodyne_ports(spec_);
    if (!spec_.calibration_path.empty()) {
      // Only a Velodyne YAML has lasers to count; another file gives 0 (no evidence).
      if (auto cal = vel::load_calibration_yaml(spec_.calibration_path)) {
        calibration_lasers_ = static_cast<int>(cal->lasers.size());
      }
    }
  }

  [[nodiscard]] const KnownModel& model() const override {
    return inner_ ? inner_->model() : kUndetected;
  }
  [[nodiscard]] const StreamPorts& ports() const override {
    return inner_ ? inner_->ports() : ports_;
  }
  [[nodiscard]] const CommonCounters& counters() const override {
    return inner_ ? inner_->counters() : counters_;
  }
  [[nodiscard]] std::string detection() const override { return detection_; }

  PushResult push(const io::UdpDatagram& datagram, Sink& sink) override {
    if (inner_) return inner_->push(datagram, sink);
    if (failed_) return count_drop(counters_, DropReason::kWrongProduct);
    HeldDatagram& h = held_.emplace_back();
    h.datagram = datagram;
    h.bytes.assign(datagram.payload.begin(), datagram.payload.end());
    h.datagram.payload = h.bytes;
    if (identify(sink)) {
      std::vector<HeldDatagram> held = std::move(held_);
      held_.clear();
      PushResult last = PushResult::kLidar;
      for (const HeldDatagram& d : held) last = inner_->push(d.datagram, sink);
      return last;
    }
    if (held_.size() >= kMaxHeld) fail(sink, "no datagram identified a sensor");
    return PushResult::kHeld;
  }

  void flush(Sink& sink) override {
    if (!inner_ && !failed_ && !held_.empty()) {
      // A recording too short for the timing evidence: decide from what there is.
      if (!identify(sink, /*final=*/true)) fail(sink, "no datagram identified a sensor");
      if (inner_) {
        for (const HeldDatagram& d : held_) inner_->push(d.datagram, sink);
        held_.clear();
      }
    }
    if (inner_) inner_->flush(sink);
  }

  [[nodiscard]] std::vector<Counter> stats() const override {
    if (inner_) return inner_->stats();
    std::vector<Counter> out;
    detail::append_common(counters_, out);
    return out;
  }

 private:
  static constexpr KnownModel kUndetected{"auto", Vendor::kVelodyne, 0, "none"};

  /// Tries the held datagrams; true once inner_ exists.
  bool identify(Sink& sink, bool final = false) {
    std::vector<Bytes> velodyne;
    for (const HeldDatagram& h : held_) {
      const Bytes p = h.datagram.payload;
      if (p.size() == vel::kDataPacketSize) velodyne.push_back(p);
#ifdef LIOD_HAVE_HESAI
      if (auto hs = hesai::identify_model(p)) {
        return build(sink, hesai::to_string(hs->model), "Hesai " + hs->evidence);
      }
#endif
#ifdef LIOD_HAVE_LIVOX
      livox::PacketHeader header;
      if (p.size() > 0 && p[0] == 0 && livox::parse_header(p, header) == livox::PacketStatus::kOk) {
        return build(sink, "Mid-360",
                     "Livox SDK2 header (version 0, length " + std::to_string(header.length) +
                         " = 36 + " + std::to_string(header.dot_num) + " records of data type " +
                         std::to_string(header.data_type) + ")");
      }
#endif
    }
    if (velodyne.size() >= kVelodyneWindow || (final && !velodyne.empty())) {
      auto id = vel::identify_model(velodyne, calibration_lasers_);
      if (!id) return fail(sink, "Velodyne packets: " + id.error());
      return build(sink, vel::to_string(id->model), "Velodyne " + id->evidence);
    }
    return false;
  }

  bool build(Sink& sink, std::string_view name, std::string evidence) {
    SensorSpec spec = spec_;
    spec.model = std::string(name);
    auto made = make_lidar_stream(spec);
    if (!made)
      return fail(sink, std::string(name) + " detected (" + evidence + "), but " + made.error());
    inner_ = std::move(*made);
    detection_ = std::string(name) + ": " + evidence;
    inner_->set_detection(detection_);
    sink.on_notice("lidar.model auto: " + detection_);
    return true;
  }

  bool fail(Sink& sink, const std::string& why) {
    failed_ = true;
    detection_ = "not detected: " + why;
    sink.on_notice("lidar.model auto: " + detection_ + "; set the model explicitly");
    // What was held is counted now, as no model's packets.
    for (std::size_t i = 0; i < held_.size(); ++i) count_drop(counters_, DropReason::kWrongProduct);
    held_.clear();
    return false;
  }

  SensorSpec spec_;
  StreamPorts ports_;
  int calibration_lasers_ = 0;
  std::vector<HeldDatagram> held_;
  std::unique_ptr<LidarStream> inner_;
  bool failed_ = false;
  std::string detection_;
  CommonCounters counters_;
};

}  // namespace

std::expected<Detection, std::string> detect_ouster_model(const std::string& metadata_path) {
  auto meta = ouster::load_metadata(metadata_path);
  if (!meta) return std::unexpected(meta.error());
  const std::string where = "metadata '" + metadata_path + "'";
  const int beams = meta->pixels_per_column;
  std::string line;  // "OS0", "OS1", "OS2"
  std::string evidence;
  if (!meta->prod_line.empty()) {
    const std::string p = detail::normalize_model_name(meta->prod_line);  // "OS164U02"
    if (p.size() < 3 || !p.starts_with("OS")) {
      return std::unexpected(where + ": prod_line '" + meta->prod_line + "' is no Ouster OS model");
    }
    line = p.substr(0, 3);
    evidence = "prod_line '" + meta->prod_line + "'";
  } else {
    const auto& alt = meta->beam_altitude_angles_deg;
    if (alt.empty()) {
      return std::unexpected(where +
                             ": no prod_line and no beam_altitude_angles to tell OS0 / OS1 "
                             "/ OS2 apart; set lidar.model");
    }
    const auto [lo, hi] = std::minmax_element(alt.begin(), alt.end());
    const double fov = *hi - *lo;
    line = fov > kOs0MinFovDeg ? "OS0" : (fov < kOs2MaxFovDeg ? "OS2" : "OS1");
    evidence = "no prod_line; beam altitudes span " + fixed1(fov) + " deg (" + line + ")";
  }
  const std::string name = line + "-" + std::to_string(beams);
  const KnownModel* m = find_model(name);
  if (m == nullptr || m->vendor != Vendor::kOuster) {
    return std::unexpected(where + ": " + evidence + " with pixels_per_column " +
                           std::to_string(beams) + " names " + name +
                           ", which is not a known model (" + known_model_list() + ")");
  }
  evidence += ", pixels_per_column " + std::to_string(beams) + ", columns_per_frame " +
              std::to_string(meta->columns_per_frame) + " (" + meta->lidar_mode + ")";
  return Detection{m, "metadata " + evidence};
}

namespace detail {

StreamResult make_auto_stream(const SensorSpec& spec) {
  if (!spec.metadata_path.empty()) {
    if (auto ok = require_file(spec.metadata_path, "metadata", "auto"); !ok) {
      return std::unexpected(ok.error());
    }
    auto detected = detect_ouster_model(spec.metadata_path);
    if (!detected) return std::unexpected(detected.error());
    SensorSpec named = spec;
    named.model = std::string(detected->model->name);
    auto stream = make_ouster_stream(*detected->model, named);
    if (stream)
      (*stream)->set_detection(std::string(detected->model->name) + ": " + detected->evidence);
    return stream;
  }
  return std::make_unique<DetectingStream>(spec);
}

}  // namespace detail
}  // namespace liod::drivers::sensor
