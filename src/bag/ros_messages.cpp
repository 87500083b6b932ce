#include "liod/bag/ros_messages.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include "liod/bag/message_reader.hpp"

namespace liod::bag {

std::string ros1_type_name(std::string_view type) {
  std::string t(type);
  const auto p = t.find("/msg/");
  if (p != std::string::npos) t.erase(p, 4);
  return t;
}

MessageKind message_kind(std::string_view type) {
  const std::string t = ros1_type_name(type);
  if (t == "sensor_msgs/PointCloud2") return MessageKind::kPointCloud2;
  if (t == "livox_ros_driver/CustomMsg" || t == "livox_ros_driver2/CustomMsg") {
    return MessageKind::kLivoxCustom;
  }
  if (t == "sensor_msgs/Imu") return MessageKind::kImu;
  if (t == "ouster_ros/PacketMsg" || t == "ouster_sensor_msgs/PacketMsg") {
    return MessageKind::kOusterPacket;
  }
  if (t == "velodyne_msgs/VelodyneScan") return MessageKind::kVelodyneScan;
  if (t == "pandar_msgs/PandarScan") return MessageKind::kPandarScan;
  if (t == "nebula_msgs/NebulaPackets") return MessageKind::kNebulaPackets;
  if (t == "std_msgs/String") return MessageKind::kString;
  return MessageKind::kOther;
}

bool is_lidar_kind(MessageKind k) {
  return k == MessageKind::kPointCloud2 || k == MessageKind::kLivoxCustom ||
         k == MessageKind::kOusterPacket || k == MessageKind::kVelodyneScan ||
         k == MessageKind::kPandarScan || k == MessageKind::kNebulaPackets;
}

std::expected<TimeUnit, std::string> parse_time_unit(std::string_view text) {
  if (text == "auto" || text.empty()) return TimeUnit::kAuto;
  if (text == "s") return TimeUnit::kSeconds;
  if (text == "ms") return TimeUnit::kMilliseconds;
  if (text == "us") return TimeUnit::kMicroseconds;
  if (text == "ns") return TimeUnit::kNanoseconds;
  return std::unexpected("time unit '" + std::string(text) + "': allowed auto, s, ms, us, ns");
}

namespace {

// sensor_msgs/PointField datatypes.
constexpr std::array<std::size_t, 9> kTypeSize = {0, 1, 1, 2, 2, 4, 4, 4, 8};
constexpr std::array<const char*, 9> kTypeName = {"?",     "int8",   "uint8",   "int16",  "uint16",
                                                  "int32", "uint32", "float32", "float64"};
constexpr std::uint8_t kFloat32 = 7;
constexpr std::uint8_t kFloat64 = 8;

struct Field {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;
  std::uint32_t count = 0;
};

/// Reads one field value of a point as double. The bytes are assembled into an integer in the
/// message's byte order (is_bigendian), so the host's byte order does not matter.
double read_value(const std::uint8_t* p, std::uint8_t type, bool big_endian) {
  const std::size_t n = kTypeSize[type];
  std::uint64_t u = 0;
  for (std::size_t i = 0; i < n; ++i) {
    u = (u << 8U) | p[big_endian ? i : n - 1 - i];  // most significant byte first
  }
  switch (type) {
    case 1:
      return static_cast<std::int8_t>(static_cast<std::uint8_t>(u));
    case 2:
      return static_cast<std::uint8_t>(u);
    case 3:
      return static_cast<std::int16_t>(static_cast<std::uint16_t>(u));
    case 4:
      return static_cast<std::uint16_t>(u);
    case 5:
      return static_cast<std::int32_t>(static_cast<std::uint32_t>(u));
    case 6:
      return static_cast<std::uint32_t>(u);
    case 7:
      return std::bit_cast<float>(static_cast<std::uint32_t>(u));
    default:
      return std::bit_cast<double>(u);
  }
}

std::string unit_name(TimeUnit u) {
  switch (u) {
    case TimeUnit::kSeconds:
      return "s";
    case TimeUnit::kMilliseconds:
      return "ms";
    case TimeUnit::kMicroseconds:
      return "us";
    case TimeUnit::kNanoseconds:
      return "ns";
    case TimeUnit::kAuto:
      break;
  }
  return "auto";
}
double unit_to_ns(TimeUnit u) {
  switch (u) {
    case TimeUnit::kSeconds:
      return 1e9;
    case TimeUnit::kMilliseconds:
      return 1e6;
    case TimeUnit::kMicroseconds:
      return 1e3;
    default:
      return 1.0;
  }
}

const Field* find_field(const std::vector<Field>& fields,
                        std::initializer_list<const char*> names) {
  for (const char* n : names) {
    for (const Field& f : fields) {
      if (f.name == n) return &f;
    }
  }
  return nullptr;
}

std::string field_list(const std::vector<Field>& fields) {
  std::string s;
  for (const Field& f : fields) {
    if (!s.empty()) s += ", ";
    s += f.name + " (" + (f.datatype < kTypeName.size() ? kTypeName[f.datatype] : "?") + ")";
  }
  return s.empty() ? "none" : s;
}

/// Absolute epoch stamps are above this [s] (2001); relative ones are below a few seconds.
constexpr double kAbsoluteAboveS = 1e9;

/// Point times -> the scan's start / end and offsets.
std::expected<void, std::string> finish_scan(LidarScan& scan, std::vector<std::int64_t>& times) {
  if (times.empty()) return {};
  const auto [lo, hi] = std::minmax_element(times.begin(), times.end());
  const std::int64_t start = *lo;
  const std::int64_t end = *hi;
  // end >= start: the unsigned difference is exact (no signed overflow on absurd stamps).
  const std::uint64_t span = static_cast<std::uint64_t>(end) - static_cast<std::uint64_t>(start);
  if (span > std::numeric_limits<std::uint32_t>::max()) {
    return std::unexpected("point times span " + std::to_string(static_cast<double>(span) * 1e-9) +
                           " s (more than a sweep): wrong time field or unit?");
  }
  scan.start_ns = start;
  scan.end_ns = end;
  for (std::size_t i = 0; i < times.size(); ++i) {
    scan.points[i].offset_ns = static_cast<std::uint32_t>(times[i] - start);
  }
  return {};
}

/// The cloud's per-point time field: the configured one, else the first of the detection table.
std::expected<const Field*, std::string> time_field(const std::vector<Field>& fields,
                                                    const CloudOptions& options) {
  const Field* ft =
      options.time_field.empty()
          ? find_field(fields, {"t", "time", "time_stamp", "timestamp", "offset_time"})
          : find_field(fields, {options.time_field.c_str()});
  if (ft != nullptr) return ft;
  if (!options.time_field.empty()) {
    return std::unexpected("PointCloud2 has no field '" + options.time_field +
                           "' (the configured time field); it has " + field_list(fields));
  }
  return std::unexpected(
      "PointCloud2 without a per-point time field (t, time, time_stamp, timestamp or "
      "offset_time): liod deskews every point by its own time; the cloud has " +
      field_list(fields) +
      " (set the driver to publish point times, or name the field with --cloud-time-field)");
}

std::string truncated(const char* what) {
  return std::string(what) + " message truncated or malformed";
}

}  // namespace

std::expected<DecodedCloud, std::string> decode_point_cloud2(Encoding encoding,
                                                             std::span<const std::uint8_t> data,
                                                             const CloudOptions& options) {
  auto r = MessageReader::open(encoding, data);
  if (!r) return std::unexpected(r.error());
  DecodedCloud out;
  std::uint32_t height = 0;
  std::uint32_t width = 0;
  std::uint32_t nfields = 0;
  r->header(out.header);
  r->u32(height);
  r->u32(width);
  r->length(nfields, 9);
  std::vector<Field> fields(r->ok() ? nfields : 0);
  for (Field& f : fields) {
    r->string(f.name);
    r->u32(f.offset);
    r->u8(f.datatype);
    r->u32(f.count);
  }
  bool big_endian = false;
  std::uint32_t point_step = 0;
  std::uint32_t row_step = 0;
  std::span<const std::uint8_t> bytes;
  r->boolean(big_endian);
  r->u32(point_step);
  r->u32(row_step);
  r->byte_array(bytes);
  if (!r->ok()) return std::unexpected(truncated("PointCloud2"));
  for (const Field& f : fields) {
    if (f.datatype == 0 || f.datatype >= kTypeSize.size() ||
        std::uint64_t{f.offset} + kTypeSize[f.datatype] > point_step) {
      return std::unexpected("PointCloud2 field '" + f.name + "' has datatype " +
                             std::to_string(f.datatype) + " / offset " + std::to_string(f.offset) +
                             " outside the point (point_step " + std::to_string(point_step) + ")");
    }
  }
  if (width == 0) height = 0;  // no points (and no loop over empty rows: fuzz_ros_messages)
  if (std::uint64_t{width} * point_step > row_step ||
      std::uint64_t{height} * row_step > bytes.size()) {
    return std::unexpected("PointCloud2 of " + std::to_string(height) + " x " +
                           std::to_string(width) + " points (point_step " +
                           std::to_string(point_step) + ", row_step " + std::to_string(row_step) +
                           ") does not fit its " + std::to_string(bytes.size()) + " data bytes");
  }
  const Field* fx = find_field(fields, {"x"});
  const Field* fy = find_field(fields, {"y"});
  const Field* fz = find_field(fields, {"z"});
  if (fx == nullptr || fy == nullptr || fz == nullptr) {
    return std::unexpected("PointCloud2 without x y z fields; it has " + field_list(fields));
  }
  const Field* fi = find_field(fields, {"intensity", "reflectivity"});
  const Field* fr = find_field(fields, {"ring", "channel", "line"});
  auto ft_or = time_field(fields, options);
  if (!ft_or) return std::unexpected(ft_or.error());
  const Field* ft = *ft_or;
  // The unit: the option, else by datatype (floats in seconds except a large `timestamp`, which is
  // Livox's ns; integers in ns).
  TimeUnit unit = options.time_unit;
  const bool is_float = ft->datatype == kFloat32 || ft->datatype == kFloat64;
  if (unit == TimeUnit::kAuto) unit = is_float ? TimeUnit::kSeconds : TimeUnit::kNanoseconds;
  const std::size_t n = std::size_t{height} * width;
  out.scan.points.reserve(n);
  std::vector<std::int64_t> times;
  times.reserve(n);
  std::optional<bool> absolute;
  for (std::uint32_t row = 0; row < height; ++row) {
    for (std::uint32_t col = 0; col < width; ++col) {
      const std::uint8_t* p =
          bytes.data() + std::size_t{row} * row_step + std::size_t{col} * point_step;
      LidarPoint q;
      const double x = read_value(p + fx->offset, fx->datatype, big_endian);
      const double y = read_value(p + fy->offset, fy->datatype, big_endian);
      const double z = read_value(p + fz->offset, fz->datatype, big_endian);
      if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
        ++out.nan_dropped;
        continue;
      }
      q.x = static_cast<float>(x);
      q.y = static_cast<float>(y);
      q.z = static_cast<float>(z);
      if (fi != nullptr)
        q.intensity = static_cast<float>(read_value(p + fi->offset, fi->datatype, big_endian));
      if (fr != nullptr) {
        const double ring = read_value(p + fr->offset, fr->datatype, big_endian);
        q.ring = ring >= 0 && ring <= 65535 ? static_cast<std::uint16_t>(ring) : 0;
      }
      const double tv = read_value(p + ft->offset, ft->datatype, big_endian);
      if (!std::isfinite(tv)) {
        ++out.nan_dropped;
        continue;
      }
      double t_ns = tv * unit_to_ns(unit);
      if (options.time_unit == TimeUnit::kAuto && is_float && std::abs(tv) > 1e15) {
        t_ns = tv;  // Livox ROS driver 2's `timestamp`: float64 epoch nanoseconds
        unit = TimeUnit::kNanoseconds;
      }
      if (std::abs(t_ns) > 9e18) {  // beyond int64 ns
        return std::unexpected("PointCloud2 field '" + ft->name + "' holds a time beyond 2255");
      }
      if (!absolute) absolute = std::abs(t_ns) > kAbsoluteAboveS * 1e9;
      if (!absolute.value() && std::abs(t_ns) > 1e12) {
        return std::unexpected("PointCloud2 field '" + ft->name +
                               "' mixes epoch and relative times");
      }
      const std::int64_t t =
          *absolute ? std::llround(t_ns) : out.header.stamp_ns + std::llround(t_ns);
      times.push_back(t);
      out.scan.points.push_back(q);
    }
  }
  out.rule.field = ft->name;
  out.rule.unit = unit_name(unit);
  out.rule.absolute = absolute.value_or(false);
  if (out.scan.points.empty()) {
    out.scan.start_ns = out.scan.end_ns = out.header.stamp_ns;
    return out;
  }
  if (auto ok = finish_scan(out.scan, times); !ok) return std::unexpected(ok.error());
  return out;
}

std::expected<DecodedCloud, std::string> decode_livox_custom(Encoding encoding,
                                                             std::span<const std::uint8_t> data) {
  auto r = MessageReader::open(encoding, data);
  if (!r) return std::unexpected(r.error());
  DecodedCloud out;
  std::uint64_t timebase = 0;
  std::uint32_t point_num = 0;
  std::uint8_t lidar_id = 0;
  std::array<std::uint8_t, 3> rsvd{};
  std::uint32_t n = 0;
  r->header(out.header);
  r->u64(timebase);
  r->u32(point_num);
  r->u8(lidar_id);
  for (std::uint8_t& b : rsvd) r->u8(b);
  r->length(n, 19);
  if (!r->ok()) return std::unexpected(truncated("Livox CustomMsg"));
  if (timebase >
      static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()) - (1ULL << 32)) {
    return std::unexpected("Livox CustomMsg timebase " + std::to_string(timebase) +
                           " beyond int64 ns");
  }
  std::vector<std::int64_t> times;
  times.reserve(n);
  out.scan.points.reserve(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    std::uint32_t offset = 0;
    float x = 0;
    float y = 0;
    float z = 0;
    std::uint8_t refl = 0;
    std::uint8_t tag = 0;
    std::uint8_t line = 0;
    r->u32(offset);
    r->f32(x);
    r->f32(y);
    r->f32(z);
    r->u8(refl);
    r->u8(tag);
    r->u8(line);
    if (!r->ok()) return std::unexpected(truncated("Livox CustomMsg"));
    if (!std::isfinite(x) || !std::isfinite(y) || !std::isfinite(z)) {
      ++out.nan_dropped;
      continue;
    }
    LidarPoint q;
    q.x = x;
    q.y = y;
    q.z = z;
    q.intensity = refl;
    q.ring = line;
    out.scan.points.push_back(q);
    times.push_back(static_cast<std::int64_t>(timebase) + offset);
  }
  out.rule = {"offset_time", "ns", true};
  if (out.scan.points.empty()) {
    out.scan.start_ns = out.scan.end_ns = static_cast<std::int64_t>(timebase);
    return out;
  }
  if (auto ok = finish_scan(out.scan, times); !ok) return std::unexpected(ok.error());
  return out;
}

std::expected<DecodedImu, std::string> decode_imu(Encoding encoding,
                                                  std::span<const std::uint8_t> data) {
  auto r = MessageReader::open(encoding, data);
  if (!r) return std::unexpected(r.error());
  RosHeader h;
  r->header(h);
  double skip = 0;
  for (int i = 0; i < 4 + 9; ++i) r->f64(skip);  // orientation, its covariance
  DecodedImu out;
  for (int i = 0; i < 3; ++i) r->f64(out.sample.gyro_radps[i]);
  for (int i = 0; i < 9; ++i) r->f64(skip);
  for (int i = 0; i < 3; ++i) r->f64(out.sample.accel_mps2[i]);
  for (int i = 0; i < 9; ++i) r->f64(skip);
  if (!r->ok()) return std::unexpected(truncated("Imu"));
  out.sample.stamp_ns = h.stamp_ns;
  out.frame_id = std::move(h.frame_id);
  return out;
}

std::expected<ImuUnits, std::string> check_imu_units(std::span<const ImuSample> first_second) {
  if (first_second.empty()) return std::unexpected("no IMU samples to check the units with");
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const ImuSample& s : first_second) mean += s.accel_mps2;
  mean /= static_cast<double>(first_second.size());
  ImuUnits u;
  u.mean_norm = mean.norm();
  constexpr double kG = 9.80665;
  char buf[200];
  if (std::abs(u.mean_norm - kG) < 1.5) {
    u.accel_scale = 1.0;
  } else if (std::abs(u.mean_norm - 1.0) < 0.15) {
    u.accel_scale = kG;
  } else {
    std::snprintf(buf, sizeof buf,
                  "IMU linear_acceleration averages |%.3f| over the first %zu samples: neither "
                  "m/s^2 (~9.81) nor g (~1)",
                  u.mean_norm, first_second.size());
    return std::unexpected(buf);
  }
  const Eigen::Vector3d m = mean * u.accel_scale;
  u.z_up = m.z() > 0.8 * m.norm();
  std::snprintf(buf, sizeof buf, "IMU |mean accel| %.3f over %zu samples: %s; gravity %s",
                u.mean_norm, first_second.size(),
                u.accel_scale == 1.0 ? "m/s^2" : "g units, scaled by 9.80665",
                u.z_up ? "reads +z (z up)" : "does not read +z (imu.rotation may be needed)");
  u.summary = buf;
  return u;
}

std::expected<std::vector<PacketPayload>, std::string> decode_packets(
    MessageKind kind, Encoding encoding, std::span<const std::uint8_t> data) {
  auto r = MessageReader::open(encoding, data);
  if (!r) return std::unexpected(r.error());
  if (kind == MessageKind::kOusterPacket) {  // uint8[] buf
    PacketPayload p;
    if (!r->byte_array(p.bytes)) return std::unexpected(truncated("Ouster PacketMsg"));
    return std::vector<PacketPayload>{p};
  }
  // Header, then a sequence of (stamp, payload[, uint32 size]); the payload's layout by kind.
  // pandar_msgs/PandarPacket: nebula's (ROS 2) is uint8[1500] data + uint32 size (measured on its
  // bags: 1512 bytes a packet in CDR); others write uint8[] data + uint32 size: both are tried.
  const auto parse =
      [&](bool fixed_pandar) -> std::expected<std::vector<PacketPayload>, std::string> {
    auto rr = MessageReader::open(encoding, data);
    if (!rr) return std::unexpected(rr.error());
    RosHeader h;
    std::uint32_t n = 0;
    rr->header(h);
    rr->length(n, 8);
    if (!rr->ok()) return std::unexpected(truncated("packet scan"));
    std::vector<PacketPayload> v;
    v.reserve(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      PacketPayload p;
      rr->stamp(p.stamp_ns);
      if (kind == MessageKind::kVelodyneScan) {
        rr->bytes(p.bytes, 1206);  // uint8[1206] data: fixed size, no length
      } else if (kind == MessageKind::kPandarScan && fixed_pandar) {
        rr->bytes(p.bytes, 1500);
      } else {
        rr->byte_array(p.bytes);
      }
      if (kind == MessageKind::kPandarScan) {  // uint32 size: the bytes of data in use
        std::uint32_t size = 0;
        rr->u32(size);
        if (rr->ok() && size > p.bytes.size()) {
          return std::unexpected("PandarPacket size " + std::to_string(size) + " beyond its " +
                                 std::to_string(p.bytes.size()) + " data bytes");
        }
        if (rr->ok()) p.bytes = p.bytes.first(size);
      }
      if (!rr->ok()) return std::unexpected(truncated("packet scan"));
      v.push_back(p);
    }
    if (rr->remaining() > 7)
      return std::unexpected("packet scan with " + std::to_string(rr->remaining()) +
                             " bytes after its packets");
    return v;
  };
  if (kind == MessageKind::kPandarScan) {
    auto fixed = parse(true);
    if (fixed) return fixed;
    auto variable = parse(false);
    if (variable) return variable;
    return std::unexpected(fixed.error() + " (as uint8[1500] data); " + variable.error() +
                           " (as uint8[] data)");
  }
  return parse(false);
}

std::expected<std::string, std::string> decode_string(Encoding encoding,
                                                      std::span<const std::uint8_t> data) {
  auto r = MessageReader::open(encoding, data);
  if (!r) return std::unexpected(r.error());
  std::string s;
  if (!r->string(s)) return std::unexpected(truncated("String"));
  return s;
}

}  // namespace liod::bag
