#include "liod-replay/bag_input.hpp"

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <deque>
#include <fstream>

#include "liod-replay/arrival_queue.hpp"
#include "liod/bag/bag.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/setup/sensor_setup.hpp"

namespace liod::tools {
namespace {

using bag::MessageKind;

/// `rosbag info` / `ros2 bag info`'s topic table.
std::string topic_table(const bag::BagReader& reader) {
  std::string s;
  for (const bag::TopicInfo& t : reader.topics()) {
    s += "\n  " + t.name + "  " + t.type + "  " + std::to_string(t.count) + " msgs";
  }
  return s.empty() ? "\n  (no topics)" : s;
}

/// An Ouster PacketMsg topic carrying the IMU's packets (the driver names it ".../imu_packets").
bool is_ouster_imu_topic(const bag::TopicInfo& t) {
  return bag::message_kind(t.type) == MessageKind::kOusterPacket &&
         t.name.find("imu") != std::string::npos;
}
bool is_lidar_candidate(const bag::TopicInfo& t) {
  return bag::is_lidar_kind(bag::message_kind(t.type)) && !is_ouster_imu_topic(t);
}
bool is_imu_candidate(const bag::TopicInfo& t) {
  return bag::message_kind(t.type) == MessageKind::kImu || is_ouster_imu_topic(t);
}

/// The topic named `given`, or the one candidate; an error with the topic table otherwise.
std::expected<std::size_t, std::string> choose_topic(const bag::BagReader& reader,
                                                     const std::string& given, const char* what,
                                                     const char* flag,
                                                     bool (*candidate)(const bag::TopicInfo&),
                                                     std::string& note) {
  const auto& topics = reader.topics();
  if (!given.empty()) {
    const int i = bag::find_topic(reader, given);
    if (i < 0) {
      return std::unexpected(std::string(flag) + " " + given +
                             ": no such topic in the bag; it has:" + topic_table(reader));
    }
    if (!candidate(topics[static_cast<std::size_t>(i)])) {
      return std::unexpected(
          std::string(flag) + " " + given + ": type " + topics[static_cast<std::size_t>(i)].type +
          " is no " + what +
          " type liod reads (tools/FORMATS.md); the bag has:" + topic_table(reader));
    }
    return static_cast<std::size_t>(i);
  }
  std::vector<std::size_t> c;
  for (std::size_t i = 0; i < topics.size(); ++i) {
    if (candidate(topics[i])) c.push_back(i);
  }
  if (c.size() == 1) {
    note += std::string(note.empty() ? "" : "; ") + what + " topic " + topics[c[0]].name + " (" +
            topics[c[0]].type + ", the bag's only one)";
    return c[0];
  }
  return std::unexpected(std::string(c.empty() ? "no " : "several ") + what +
                         " topics in the bag: give " + flag +
                         " TOPIC; the bag has:" + topic_table(reader));
}

/// The messages of one topic from the start, while `keep` says so (a second reader: the main
/// one stays at the start).
template <typename Keep>
std::expected<std::vector<bag::BagMessage>, std::string> first_messages(
    const std::filesystem::path& path, std::size_t topic, Keep keep) {
  auto r = bag::open_bag(path);
  if (!r) return std::unexpected(r.error());
  (*r)->select({topic});
  std::vector<bag::BagMessage> out;
  bag::BagMessage m;
  while (true) {
    auto more = (*r)->next(m);
    if (!more) return std::unexpected(more.error());
    if (!*more || !keep(out, m)) break;
    out.push_back(m);
  }
  return out;
}

/// A bag through liod's decoders, in arrival order as PcapSource does (the log time is the
/// receive time): clouds become scans directly, packets go through the sensor factory, the IMU
/// samples pass the ImuArrivalGuard.
class BagSource final : public InputSource, private drivers::sensor::Sink {
 public:
  struct Setup {
    std::unique_ptr<bag::BagReader> reader;
    std::size_t lidar_topic = 0;
    std::optional<std::size_t> imu_topic;
    std::unique_ptr<drivers::sensor::LidarStream> stream;  // packet topics
    bag::CloudOptions cloud;
    double accel_scale = 1.0;
    nlohmann::json imu_units;
    std::filesystem::path temp_metadata;  // removed with the source
  };
  BagSource(Setup s, ImuArrivalGuard guard) : s_(std::move(s)), queue_(std::move(guard)) {
    lidar_kind_ = bag::message_kind(s_.reader->topics()[s_.lidar_topic].type);
    if (s_.imu_topic) imu_kind_ = bag::message_kind(s_.reader->topics()[*s_.imu_topic].type);
    std::vector<std::size_t> sel{s_.lidar_topic};
    if (s_.imu_topic) sel.push_back(*s_.imu_topic);
    s_.reader->select(sel);
  }
  ~BagSource() override {
    if (!s_.temp_metadata.empty()) {
      std::error_code ec;
      std::filesystem::remove(s_.temp_metadata, ec);
    }
  }
  BagSource(const BagSource&) = delete;
  BagSource& operator=(const BagSource&) = delete;

  bool next(InputEvent& out) override {
    while (!queue_.pop(out, now_, ended_)) {
      if (ended_) return false;
      read_one();
    }
    return true;
  }
  [[nodiscard]] std::size_t scans() const override { return scans_; }
  [[nodiscard]] nlohmann::json stats() const override {
    nlohmann::json j;
    const auto& topics = s_.reader->topics();
    j["kind"] = "ros bag";
    j["format"] = s_.reader->format();
    j["lidar_topic"] = {{"name", topics[s_.lidar_topic].name},
                        {"type", topics[s_.lidar_topic].type}};
    if (s_.imu_topic) {
      j["imu_topic"] = {{"name", topics[*s_.imu_topic].name}, {"type", topics[*s_.imu_topic].type}};
    }
    const bag::BagCounters c = s_.reader->counters();
    j["bag"] = {{"messages", c.messages},
                {"chunks", c.chunks},
                {"skipped_topics", c.skipped_topics},
                {"undecodable_messages", undecodable_},
                {"nan_points_dropped", nan_dropped_}};
    if (!first_decode_error_.empty()) j["bag"]["first_decode_error"] = first_decode_error_;
    if (!rule_.field.empty()) {
      j["cloud_time"] = {
          {"field", rule_.field}, {"unit", rule_.unit}, {"absolute", rule_.absolute}};
    }
    if (s_.stream) {
      j["sensor"] = std::string(s_.stream->model().name);
      nlohmann::json d;
      for (const drivers::sensor::Counter& k : s_.stream->stats()) d[k.name] = k.value;
      j["decoder"] = d;
    }
    if (!s_.imu_units.is_null()) j["imu_units"] = s_.imu_units;
    j["imu_guard"] = queue_.guard_json();
    if (!file_error_.empty()) j["file_error"] = file_error_;
    return j;
  }

 private:
  void undecodable(const std::string& e) {
    if (undecodable_++ == 0) {
      first_decode_error_ = e;
      std::fprintf(stderr, "liod-replay: %s (message skipped; further ones counted)\n", e.c_str());
    }
  }
  void read_one() {
    auto more = s_.reader->next(msg_);
    if (!more || !*more) {
      if (!more) {
        std::fprintf(stderr, "liod-replay: %s (reading stops; what was read is used)\n",
                     more.error().c_str());
        file_error_ = more.error();
      }
      if (s_.stream) s_.stream->flush(*this);
      ended_ = true;
      return;
    }
    now_ = msg_.log_time_ns;
    const bool lidar = msg_.topic == s_.lidar_topic;
    const MessageKind kind = lidar ? lidar_kind_ : imu_kind_;
    const bag::Encoding enc = s_.reader->topics()[msg_.topic].encoding;
    switch (kind) {
      case MessageKind::kPointCloud2:
      case MessageKind::kLivoxCustom: {
        auto c = kind == MessageKind::kPointCloud2
                     ? bag::decode_point_cloud2(enc, msg_.data, s_.cloud)
                     : bag::decode_livox_custom(enc, msg_.data);
        if (!c) return undecodable(c.error());
        nan_dropped_ += c->nan_dropped;
        if (rule_.field.empty()) rule_ = c->rule;
        queue_.push_scan(std::move(c->scan), now_);
        ++scans_;
        return;
      }
      case MessageKind::kImu: {
        auto m = bag::decode_imu(enc, msg_.data);
        if (!m) return undecodable(m.error());
        m->sample.accel_mps2 *= s_.accel_scale;
        on_imu(m->sample);
        return;
      }
      default: {
        auto p = bag::decode_packets(kind, enc, msg_.data);
        if (!p) return undecodable(p.error());
        const drivers::sensor::StreamPorts ports = s_.stream->ports();
        drivers::io::UdpDatagram d;
        d.capture_ns = now_;
        d.destination_port = lidar ? ports.lidar : ports.imu.value_or(0);
        for (const bag::PacketPayload& q : *p) {
          d.payload = q.bytes;
          (void)s_.stream->push(d, *this);
        }
        return;
      }
    }
  }
  void on_scan(const LidarScan& scan, const drivers::sensor::SweepInfo& /*info*/) override {
    queue_.push_scan(scan, now_);
    ++scans_;
  }
  void on_imu(const ImuSample& sample) override { queue_.push_imu(sample, now_); }

  Setup s_;
  ArrivalQueue queue_;
  MessageKind lidar_kind_ = MessageKind::kOther;
  MessageKind imu_kind_ = MessageKind::kOther;
  bag::BagMessage msg_;
  StampNs now_ = 0;
  bool ended_ = false;
  std::size_t scans_ = 0;
  std::size_t undecodable_ = 0;
  std::size_t nan_dropped_ = 0;
  std::string first_decode_error_;
  bag::CloudTimeRule rule_;
  std::string file_error_;
};

/// An Ouster's metadata from the bag's metadata topic (std_msgs/String JSON) into a temporary
/// file for lidar.metadata; "" when the bag has none.
std::expected<std::filesystem::path, std::string> metadata_from_bag(
    const std::filesystem::path& path, const bag::BagReader& reader) {
  const auto& topics = reader.topics();
  for (std::size_t i = 0; i < topics.size(); ++i) {
    if (bag::message_kind(topics[i].type) != MessageKind::kString ||
        topics[i].name.find("metadata") == std::string::npos) {
      continue;
    }
    auto m = first_messages(path, i, [](const auto& got, const auto&) { return got.empty(); });
    if (!m) return std::unexpected(m.error());
    if (m->empty()) continue;
    auto text = bag::decode_string(topics[i].encoding, m->front().data);
    if (!text) return std::unexpected(topics[i].name + ": " + text.error());
    const std::filesystem::path out =
        std::filesystem::temp_directory_path() /
        ("liod-replay-metadata-" + std::to_string(::getpid()) + ".json");
    std::ofstream f(out);
    f << *text;
    if (!f) return std::unexpected(out.string() + ": write failed");
    return out;
  }
  return std::filesystem::path{};
}

}  // namespace

std::expected<std::unique_ptr<InputSource>, std::string> open_bag_input(
    const std::filesystem::path& path, config::LiodConfig& cfg, std::string& note,
    const BagInputOptions& options, bool external_imu) {
  auto reader = bag::open_bag(path);
  if (!reader) return std::unexpected(reader.error());
  BagSource::Setup s;
  s.reader = std::move(*reader);
  s.cloud = options.cloud;
  const bag::BagReader& r = *s.reader;
  std::string chosen;
  auto lidar =
      choose_topic(r, options.lidar_topic, "LiDAR", "--lidar-topic", is_lidar_candidate, chosen);
  if (!lidar) return std::unexpected(lidar.error());
  s.lidar_topic = *lidar;
  if (!external_imu) {
    auto imu = choose_topic(r, options.imu_topic, "IMU", "--imu-topic", is_imu_candidate, chosen);
    if (!imu) return std::unexpected(imu.error());
    s.imu_topic = *imu;
  }
  const auto& topics = r.topics();
  const MessageKind lk = bag::message_kind(topics[s.lidar_topic].type);
  const bool imu_packets = s.imu_topic && is_ouster_imu_topic(topics[*s.imu_topic]);
  if (lk == MessageKind::kPointCloud2 || lk == MessageKind::kLivoxCustom) {
    // The first cloud is decoded here: a cloud liod cannot read (no point times) fails at once.
    auto first = first_messages(path, s.lidar_topic,
                                [](const auto& got, const auto&) { return got.empty(); });
    if (!first) return std::unexpected(first.error());
    if (!first->empty()) {
      const bag::Encoding enc = topics[s.lidar_topic].encoding;
      auto c = lk == MessageKind::kPointCloud2
                   ? bag::decode_point_cloud2(enc, first->front().data, s.cloud)
                   : bag::decode_livox_custom(enc, first->front().data);
      if (!c) return std::unexpected(topics[s.lidar_topic].name + ": " + c.error());
      chosen += "; point times from '" + c->rule.field + "' [" + c->rule.unit + ", " +
                (c->rule.absolute ? "epoch" : "relative to the header stamp") + "]";
    }
  } else {
    if (bag::message_kind(topics[s.lidar_topic].type) == MessageKind::kOusterPacket &&
        cfg.lidar.metadata.empty()) {
      auto meta = metadata_from_bag(path, r);
      if (!meta) return std::unexpected(meta.error());
      if (!meta->empty()) {
        s.temp_metadata = *meta;
        cfg.lidar.metadata = meta->string();
        chosen += "; lidar.metadata from the bag's metadata topic";
      }
    }
    auto stream = drivers::sensor::make_lidar_stream(setup::sensor_spec_from(cfg.lidar));
    if (!stream) return std::unexpected("lidar.model / lidar.metadata: " + stream.error());
    if (imu_packets && !(*stream)->ports().imu) {
      return std::unexpected("lidar.model " + cfg.lidar.model + " has no built-in IMU for " +
                             topics[*s.imu_topic].name);
    }
    auto ext = setup::apply_metadata_extrinsic(cfg, **stream);
    if (!ext) return std::unexpected(ext.error());
    if (!ext->empty()) chosen += "; " + *ext;
    s.stream = std::move(*stream);
  }
  if (s.imu_topic && !imu_packets) {
    // Units and gravity over the first second of samples.
    const bag::Encoding enc = topics[*s.imu_topic].encoding;
    auto first = first_messages(path, *s.imu_topic, [](const auto& got, const auto& m) {
      return got.empty() || m.log_time_ns - got.front().log_time_ns <= 1'000'000'000;
    });
    if (!first) return std::unexpected(first.error());
    std::vector<ImuSample> samples;
    for (const bag::BagMessage& m : *first) {
      if (auto d = bag::decode_imu(enc, m.data)) samples.push_back(d->sample);
    }
    auto units = bag::check_imu_units(samples);
    if (!units) return std::unexpected(topics[*s.imu_topic].name + ": " + units.error());
    s.accel_scale = units->accel_scale;
    s.imu_units = {{"accel_scale", units->accel_scale},
                   {"mean_norm", units->mean_norm},
                   {"z_up", units->z_up}};
    chosen += "; " + units->summary;
  }
  auto guard = ImuArrivalGuard::create();
  if (!guard) return std::unexpected(guard.error());
  note = r.format() + " " + path.filename().string() + ": " + chosen;
  return std::make_unique<BagSource>(std::move(s), std::move(*guard));
}

}  // namespace liod::tools
