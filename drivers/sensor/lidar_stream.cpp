#include "liod/drivers/sensor/lidar_stream.hpp"

#include <cctype>
#include <filesystem>
#include <system_error>

#include "streams.hpp"

namespace liod::drivers::sensor {
namespace {

constexpr std::string_view kMetadata = "metadata";
constexpr std::string_view kCalibration = "calibration";
[[maybe_unused]] constexpr std::string_view kNone = "none";

// Vendor decoders built without the optional ones (Hesai, Livox) still list the others.
constexpr KnownModel kModels[] = {
    {"OS0-32", Vendor::kOuster, 32, kMetadata},
    {"OS0-64", Vendor::kOuster, 64, kMetadata},
    {"OS0-128", Vendor::kOuster, 128, kMetadata},
    {"OS1-16", Vendor::kOuster, 16, kMetadata},
    {"OS1-32", Vendor::kOuster, 32, kMetadata},
    {"OS1-64", Vendor::kOuster, 64, kMetadata},
    {"OS1-128", Vendor::kOuster, 128, kMetadata},
    {"OS2-32", Vendor::kOuster, 32, kMetadata},
    {"OS2-64", Vendor::kOuster, 64, kMetadata},
    {"OS2-128", Vendor::kOuster, 128, kMetadata},
    {"VLP-16", Vendor::kVelodyne, 16, kCalibration},
    {"VLP-32C", Vendor::kVelodyne, 32, kCalibration},
    {"HDL-32E", Vendor::kVelodyne, 32, kCalibration},
#ifdef LIOD_HAVE_HESAI
    {"PandarXT32", Vendor::kHesai, 32, kCalibration},
    {"PandarXT16", Vendor::kHesai, 16, kCalibration},
    {"Pandar64", Vendor::kHesai, 64, kCalibration},
    {"Pandar40P", Vendor::kHesai, 40, kCalibration},
    {"PandarQT64", Vendor::kHesai, 64, kCalibration},
#endif
#ifdef LIOD_HAVE_LIVOX
    {"Mid-360", Vendor::kLivox, 4, kNone},
#endif
};

struct DropReasonRow {
  DropReason reason;
  std::string_view name;
  PushResult result;
};

// One row per DropReason, in enum order (checked below).
constexpr DropReasonRow kDropReasons[] = {
    {DropReason::kWrongSize, "wrong_size", PushResult::kMalformed},
    {DropReason::kWrongProduct, "wrong_product", PushResult::kMalformed},
    {DropReason::kWrongSensor, "wrong_sensor", PushResult::kMalformed},
    {DropReason::kBadHeader, "bad_header", PushResult::kMalformed},
    {DropReason::kBadBlockId, "bad_block_id", PushResult::kMalformed},
    {DropReason::kBadCrc, "bad_crc", PushResult::kMalformed},
    {DropReason::kBadAzimuth, "bad_azimuth", PushResult::kMalformed},
    {DropReason::kBadTimestamp, "bad_timestamp", PushResult::kMalformed},
    {DropReason::kUnknownReturnMode, "unknown_return_mode", PushResult::kMalformed},
    {DropReason::kWrongDataType, "wrong_data_type", PushResult::kMalformed},
    {DropReason::kInconsistent, "inconsistent", PushResult::kMalformed},
    {DropReason::kNoValidData, "no_valid_data", PushResult::kMalformed},
    {DropReason::kCalibrationMismatch, "calibration_mismatch", PushResult::kMalformed},
    {DropReason::kDuplicate, "duplicate", PushResult::kDropped},
    {DropReason::kReordered, "reordered", PushResult::kDropped},
    {DropReason::kStale, "stale", PushResult::kDropped},
};
static_assert(std::size(kDropReasons) == kDropReasonCount);
constexpr bool drop_table_in_order() {
  for (std::size_t i = 0; i < kDropReasonCount; ++i) {
    if (static_cast<std::size_t>(kDropReasons[i].reason) != i) return false;
  }
  return true;
}
static_assert(drop_table_in_order());

}  // namespace

std::string_view to_string(DropReason reason) {
  return kDropReasons[static_cast<std::size_t>(reason)].name;
}

PushResult push_result_of(DropReason reason) {
  return kDropReasons[static_cast<std::size_t>(reason)].result;
}

std::uint64_t DropCounts::total() const {
  std::uint64_t n = 0;
  for (const std::uint64_t c : count) n += c;
  return n;
}

std::optional<DropReason> DropCounts::dominant() const {
  std::size_t best = 0;
  for (std::size_t i = 1; i < kDropReasonCount; ++i) {
    if (count[i] > count[best]) best = i;
  }
  if (count[best] == 0) return std::nullopt;
  return static_cast<DropReason>(best);
}

std::string to_string(const DropCounts& drops) {
  std::string out;
  for (std::size_t i = 0; i < kDropReasonCount; ++i) {
    if (drops.count[i] == 0) continue;
    if (!out.empty()) out += ", ";
    out += kDropReasons[i].name;
    out += ' ';
    out += std::to_string(drops.count[i]);
  }
  return out.empty() ? "none" : out;
}

std::string_view to_string(Vendor vendor) {
  switch (vendor) {
    case Vendor::kOuster:
      return "Ouster";
    case Vendor::kVelodyne:
      return "Velodyne";
    case Vendor::kHesai:
      return "Hesai";
    case Vendor::kLivox:
      return "Livox";
  }
  return "unknown";
}

std::string_view to_string(PushResult r) {
  switch (r) {
    case PushResult::kLidar:
      return "lidar";
    case PushResult::kImu:
      return "imu";
    case PushResult::kAuxiliary:
      return "auxiliary";
    case PushResult::kMalformed:
      return "malformed";
    case PushResult::kDropped:
      return "dropped";
    case PushResult::kOtherPort:
      return "other_port";
    case PushResult::kHeld:
      return "held";
  }
  return "unknown";
}

std::span<const KnownModel> known_models() {
  return kModels;
}

std::string known_model_list() {
  std::string out;
  for (const KnownModel& m : known_models()) {
    if (!out.empty()) out += ", ";
    out += m.name;
  }
  return out;
}

const KnownModel* find_model(std::string_view name) {
  const std::string wanted = detail::normalize_model_name(name);
  for (const KnownModel& m : known_models()) {
    if (detail::normalize_model_name(m.name) == wanted) return &m;
  }
  return nullptr;
}

std::vector<std::uint16_t> StreamPorts::all() const {
  std::vector<std::uint16_t> out{lidar};
  if (imu && *imu != lidar) out.push_back(*imu);
  if (position && *position != lidar) out.push_back(*position);
  return out;
}

std::expected<std::unique_ptr<LidarStream>, std::string> make_lidar_stream(const SensorSpec& spec) {
  if (detail::normalize_model_name(spec.model) == detail::normalize_model_name(kAutoModel)) {
    return detail::make_auto_stream(spec);
  }
  const KnownModel* found = find_model(spec.model);
  if (found != nullptr) {
    const KnownModel& m = *found;
    switch (m.vendor) {
      case Vendor::kOuster:
        return detail::make_ouster_stream(m, spec);
      case Vendor::kVelodyne:
        return detail::make_velodyne_stream(m, spec);
      case Vendor::kHesai:
#ifdef LIOD_HAVE_HESAI
        return detail::make_hesai_stream(m, spec);
#else
        break;
#endif
      case Vendor::kLivox:
#ifdef LIOD_HAVE_LIVOX
        return detail::make_livox_stream(m, spec);
#else
        break;
#endif
    }
    return std::unexpected("sensor '" + spec.model + "': its decoder is not in this build");
  }
  return std::unexpected("unknown sensor model '" + spec.model +
                         "'; known models: " + known_model_list());
}

namespace detail {

std::string normalize_model_name(std::string_view name) {
  std::string out;
  out.reserve(name.size());
  for (const char c : name) {
    if (c == '-' || c == '_' || c == ' ') continue;
    out.push_back(static_cast<char>(std::toupper(static_cast<unsigned char>(c))));
  }
  return out;
}

void append_common(const CommonCounters& c, std::vector<Counter>& out) {
  out.push_back({"datagrams", c.datagrams});
  out.push_back({"lidar_packets", c.lidar_packets});
  out.push_back({"imu_packets", c.imu_packets});
  out.push_back({"auxiliary_packets", c.auxiliary_packets});
  out.push_back({"malformed", c.malformed});
  out.push_back({"dropped", c.dropped});
  out.push_back({"other_port", c.other_port});
  out.push_back({"sweeps", c.sweeps});
  out.push_back({"complete_sweeps", c.complete_sweeps});
  out.push_back({"points", c.points});
  out.push_back({"imu_samples", c.imu_samples});
}

void count_sweep(CommonCounters& c, const LidarScan& scan, const SweepInfo& info) {
  ++c.sweeps;
  if (info.complete) ++c.complete_sweeps;
  c.points += scan.points.size();
}

void SweepEmitter::emit(bool complete, std::optional<std::uint32_t> frame_id) {
  SweepInfo info;
  info.index = counters_.sweeps;
  info.complete = complete;
  info.frame_id = frame_id;
  count_sweep(counters_, scan_, info);
  sink_.on_scan(scan_, info);
}

PushResult count_push(CommonCounters& c, PushResult r) {
  if (r == PushResult::kHeld) return r;  // counted once released
  ++c.datagrams;
  switch (r) {
    case PushResult::kLidar:
      ++c.lidar_packets;
      break;
    case PushResult::kImu:
      ++c.imu_packets;
      break;
    case PushResult::kAuxiliary:
      ++c.auxiliary_packets;
      break;
    case PushResult::kMalformed:
      ++c.malformed;
      break;
    case PushResult::kDropped:
      ++c.dropped;
      break;
    case PushResult::kOtherPort:
      ++c.other_port;
      break;
    case PushResult::kHeld:
      break;
  }
  return r;
}

PushResult count_drop(CommonCounters& c, DropReason reason) {
  ++c.drops.count[static_cast<std::size_t>(reason)];
  return count_push(c, push_result_of(reason));
}

std::expected<void, std::string> require_file(const std::string& path, std::string_view what,
                                              std::string_view model) {
  if (path.empty()) {
    return std::unexpected("sensor " + std::string(model) + " needs a " + std::string(what) +
                           " file");
  }
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return std::unexpected(std::string(what) + " file '" + path +
                           "' does not exist or is not a file");
  }
  return {};
}

}  // namespace detail
}  // namespace liod::drivers::sensor
