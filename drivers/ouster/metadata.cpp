#include "liod/drivers/ouster/metadata.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace liod::drivers::ouster {
namespace {

using Json = nlohmann::json;

/// Default geometry when the metadata has none (drivers/FORMATS.md §2.7, [OUS-SDK] metadata.cpp
/// L51-55).
constexpr double kDefaultLidarToSensorZ_mm = 36.18;
constexpr double kOs0BeamOrigin_mm = 27.67;
constexpr double kOs1BeamOrigin_mm = 15.806;
constexpr double kOs2BeamOrigin_mm = 13.762;
constexpr int kDefaultColumnsPerPacket = 16;
constexpr std::size_t kTransformSize = 16;

class Parser {
 public:
  explicit Parser(std::string_view source) : source_(source) {}

  std::unexpected<std::string> fail(std::string_view key, std::string_view what) const {
    return std::unexpected(std::string(source_) + ": key '" + std::string(key) +
                           "': " + std::string(what));
  }

  static const Json* child(const Json& obj, std::string_view key) {
    if (!obj.is_object()) return nullptr;
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }

  std::expected<const Json*, std::string> object(const Json& obj, std::string_view key) const {
    const Json* c = child(obj, key);
    if (c == nullptr) return fail(key, "missing");
    if (!c->is_object()) return fail(key, "not an object");
    return c;
  }

  std::expected<int, std::string> integer(const Json& obj, std::string_view key, int lo,
                                          int hi) const {
    const Json* c = child(obj, key);
    if (c == nullptr) return fail(key, "missing");
    if (!c->is_number_integer()) return fail(key, "not an integer");
    const auto v = c->get<std::int64_t>();
    if (v < lo || v > hi) {
      return fail(key, "value " + std::to_string(v) + " outside [" + std::to_string(lo) + ", " +
                           std::to_string(hi) + "]");
    }
    return static_cast<int>(v);
  }

  std::expected<std::string, std::string> string(const Json& obj, std::string_view key) const {
    const Json* c = child(obj, key);
    if (c == nullptr) return fail(key, "missing");
    if (!c->is_string()) return fail(key, "not a string");
    return c->get<std::string>();
  }

  std::expected<std::vector<double>, std::string> numbers(const Json& obj, std::string_view key,
                                                          std::size_t expected_size) const {
    const Json* c = child(obj, key);
    if (c == nullptr) return fail(key, "missing");
    if (!c->is_array()) return fail(key, "not an array");
    if (expected_size != 0 && c->size() != expected_size) {
      return fail(key, "has " + std::to_string(c->size()) + " entries, expected " +
                           std::to_string(expected_size));
    }
    std::vector<double> out;
    out.reserve(c->size());
    for (const Json& e : *c) {
      if (!e.is_number()) return fail(key, "holds a non-number");
      out.push_back(e.get<double>());
    }
    return out;
  }

  std::expected<Eigen::Matrix4d, std::string> transform(const Json& obj,
                                                        std::string_view key) const {
    auto v = numbers(obj, key, kTransformSize);
    if (!v) return std::unexpected(v.error());
    Eigen::Matrix4d m;
    for (int r = 0; r < 4; ++r) {
      for (int c = 0; c < 4; ++c) m(r, c) = (*v)[static_cast<std::size_t>(r * 4 + c)];  // row-major
    }
    return m;
  }

 private:
  std::string_view source_;
};

/// Parses "1024x10" into columns and fps.
bool parse_lidar_mode(const std::string& mode, int& columns, double& fps) {
  const auto x = mode.find('x');
  if (x == std::string::npos) return false;
  int c = 0;
  int f = 0;
  const char* b = mode.data();
  if (std::from_chars(b, b + x, c).ec != std::errc{}) return false;
  if (std::from_chars(b + x + 1, b + mode.size(), f).ec != std::errc{}) return false;
  if (c <= 0 || f <= 0) return false;
  columns = c;
  fps = f;
  return true;
}

double default_beam_origin_mm(const std::string& prod_line) {
  if (prod_line.starts_with("OS-0")) return kOs0BeamOrigin_mm;
  if (prod_line.starts_with("OS-2")) return kOs2BeamOrigin_mm;
  return kOs1BeamOrigin_mm;
}

Eigen::Matrix4d default_lidar_to_sensor() {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m(0, 0) = -1.0;
  m(1, 1) = -1.0;
  m(2, 3) = kDefaultLidarToSensorZ_mm;
  return m;
}

/// The data-format block (nested lidar_data_format or flat data_format) when it is an object.
std::expected<void, std::string> parse_data_format(const Parser& p, const Json& df,
                                                   std::string_view name, Metadata& m) {
  const std::string prefix = std::string(name) + ".";
  auto cpf = p.integer(df, "columns_per_frame", 1, 1 << 16);
  if (!cpf) return p.fail(prefix + "columns_per_frame", cpf.error());
  auto cpp = p.integer(df, "columns_per_packet", 1, 1 << 10);
  if (!cpp) return p.fail(prefix + "columns_per_packet", cpp.error());
  auto ppc = p.integer(df, "pixels_per_column", 1, 1 << 10);
  if (!ppc) return p.fail(prefix + "pixels_per_column", ppc.error());
  m.columns_per_frame = *cpf;
  m.columns_per_packet = *cpp;
  m.pixels_per_column = *ppc;
  auto shifts = p.numbers(df, "pixel_shift_by_row", static_cast<std::size_t>(*ppc));
  if (!shifts) return p.fail(prefix + "pixel_shift_by_row", shifts.error());
  m.pixel_shift_by_row.clear();
  for (double s : *shifts) {
    // A shift is a column count: anything outside +-columns_per_frame is not a calibration.
    if (!std::isfinite(s) || std::abs(s) > static_cast<double>(*cpf)) {
      return p.fail(
          prefix + "pixel_shift_by_row",
          "entry " + std::to_string(s) + " outside [-columns_per_frame, columns_per_frame]");
    }
    m.pixel_shift_by_row.push_back(static_cast<int>(s));
  }
  m.column_window = {0, *cpf - 1};
  if (Parser::child(df, "column_window") != nullptr) {
    auto w = p.numbers(df, "column_window", 2);
    if (!w) return p.fail(prefix + "column_window", w.error());
    for (std::size_t i = 0; i < 2; ++i) {
      if ((*w)[i] < 0 || (*w)[i] >= *cpf) {
        return p.fail(prefix + "column_window", "entry outside [0, columns_per_frame)");
      }
      m.column_window[i] = static_cast<int>((*w)[i]);
    }
  }
  if (const Json* c = Parser::child(df, "udp_profile_lidar"); c != nullptr && c->is_string()) {
    m.udp_profile_lidar = c->get<std::string>();
  }
  if (const Json* c = Parser::child(df, "udp_profile_imu"); c != nullptr && c->is_string()) {
    m.udp_profile_imu = c->get<std::string>();
  }
  if (const Json* c = Parser::child(df, "header_type"); c != nullptr && c->is_string()) {
    m.header_type = c->get<std::string>();
  }
  if (const Json* c = Parser::child(df, "fps"); c != nullptr && c->is_number()) {
    m.fps = c->get<double>();
  }
  return {};
}

std::uint64_t parse_serial(const Json* c) {
  if (c == nullptr) return 0;
  if (c->is_number_unsigned()) return c->get<std::uint64_t>();
  if (!c->is_string()) return 0;
  const auto s = c->get<std::string>();
  std::uint64_t v = 0;
  if (std::from_chars(s.data(), s.data() + s.size(), v).ec != std::errc{}) return 0;
  return v;
}

std::uint32_t parse_init_id(const Json* c) {
  if (c == nullptr || !c->is_number_unsigned()) return 0;
  return static_cast<std::uint32_t>(c->get<std::uint64_t>());
}

/// First "vMAJOR.MINOR" in `text` (image_rev "ousteros-image-prod-aries-v2.3.0+...", build_rev).
bool parse_version(const Json* c, int& major, int& minor) {
  if (c == nullptr || !c->is_string()) return false;
  const auto s = c->get<std::string>();
  for (std::size_t i = 0; i + 1 < s.size(); ++i) {
    if (s[i] != 'v' || (i > 0 && s[i - 1] != '-') || s[i + 1] < '0' || s[i + 1] > '9') continue;
    const char* b = s.data() + i + 1;
    const char* e = s.data() + s.size();
    int ma = 0;
    int mi = 0;
    const auto r1 = std::from_chars(b, e, ma);
    if (r1.ec != std::errc{} || r1.ptr == e || *r1.ptr != '.') continue;
    if (std::from_chars(r1.ptr + 1, e, mi).ec != std::errc{}) continue;
    major = ma;
    minor = mi;
    return true;
  }
  return false;
}

void parse_firmware(const Json& info, Metadata& m) {
  if (!parse_version(Parser::child(info, "image_rev"), m.firmware_major, m.firmware_minor)) {
    (void)parse_version(Parser::child(info, "build_rev"), m.firmware_major, m.firmware_minor);
  }
}

int optional_port(const Json& obj, std::string_view key, int fallback) {
  const Json* c = Parser::child(obj, key);
  if (c == nullptr || !c->is_number_integer()) return fallback;
  return c->get<int>();
}

std::expected<void, std::string> finish(const Parser& p, const Json& angles_obj,
                                        std::string_view angles_prefix, Metadata& m) {
  auto alt = p.numbers(angles_obj, "beam_altitude_angles", 0);
  if (!alt) return p.fail(std::string(angles_prefix) + "beam_altitude_angles", alt.error());
  auto az = p.numbers(angles_obj, "beam_azimuth_angles", 0);
  if (!az) return p.fail(std::string(angles_prefix) + "beam_azimuth_angles", az.error());
  if (alt->empty() || alt->size() != az->size()) {
    return p.fail(std::string(angles_prefix) + "beam_altitude_angles",
                  std::to_string(alt->size()) + " altitude angles but " +
                      std::to_string(az->size()) + " azimuth angles");
  }
  if (std::all_of(alt->begin(), alt->end(), [](double a) { return a == 0.0; })) {
    return p.fail(std::string(angles_prefix) + "beam_altitude_angles",
                  "all zero (uncalibrated sensor)");
  }
  m.beam_altitude_angles_deg = std::move(*alt);
  m.beam_azimuth_angles_deg = std::move(*az);
  const int beams = static_cast<int>(m.beam_altitude_angles_deg.size());
  if (m.pixels_per_column == 0) {
    m.pixels_per_column = beams;
    m.pixel_shift_by_row.assign(static_cast<std::size_t>(beams), 0);
  } else if (m.pixels_per_column != beams) {
    return p.fail(std::string(angles_prefix) + "beam_altitude_angles",
                  std::to_string(beams) + " beams but pixels_per_column is " +
                      std::to_string(m.pixels_per_column));
  }
  double mode_fps = 0;
  int mode_cols = 0;
  if (!parse_lidar_mode(m.lidar_mode, mode_cols, mode_fps)) {
    return p.fail("lidar_mode", "unparsable value '" + m.lidar_mode + "'");
  }
  if (m.fps == 0.0) m.fps = mode_fps;
  if (m.columns_per_frame == 0) {
    m.columns_per_frame = mode_cols;
    m.columns_per_packet = kDefaultColumnsPerPacket;
    m.column_window = {0, mode_cols - 1};
  }
  if (m.lidar_origin_to_beam_origin_mm == 0.0 && m.beam_to_lidar_transform(0, 3) == 0.0) {
    m.lidar_origin_to_beam_origin_mm = default_beam_origin_mm(m.prod_line);
  }
  if (m.beam_to_lidar_transform(0, 3) == 0.0) {
    m.beam_to_lidar_transform(0, 3) = m.lidar_origin_to_beam_origin_mm;
  }
  if (m.udp_profile_lidar.starts_with("FUSA")) m.header_type = "FUSA";
  return {};
}

std::expected<Metadata, std::string> parse_nested(const Parser& p, const Json& root) {
  Metadata m;
  auto si = p.object(root, "sensor_info");
  if (!si) return std::unexpected(si.error());
  if (const Json* c = Parser::child(**si, "prod_line"); c != nullptr && c->is_string()) {
    m.prod_line = c->get<std::string>();
  }
  m.serial = parse_serial(Parser::child(**si, "prod_sn"));
  m.init_id = parse_init_id(Parser::child(**si, "initialization_id"));
  parse_firmware(**si, m);
  auto cp = p.object(root, "config_params");
  if (!cp) return std::unexpected(cp.error());
  auto mode = p.string(**cp, "lidar_mode");
  if (!mode) return p.fail("config_params.lidar_mode", mode.error());
  m.lidar_mode = *mode;
  m.udp_port_lidar = optional_port(**cp, "udp_port_lidar", m.udp_port_lidar);
  m.udp_port_imu = optional_port(**cp, "udp_port_imu", m.udp_port_imu);
  if (const Json* df = Parser::child(root, "lidar_data_format"); df != nullptr && df->is_object()) {
    if (auto r = parse_data_format(p, *df, "lidar_data_format", m); !r) {
      return std::unexpected(r.error());
    }
  }
  if (const Json* idf = Parser::child(root, "imu_data_format"); idf != nullptr) {
    auto n = p.integer(*idf, "imu_measurements_per_packet", 1, 1 << 10);
    if (!n) return p.fail("imu_data_format.imu_measurements_per_packet", n.error());
    m.imu_measurements_per_packet = *n;
  }
  auto bi = p.object(root, "beam_intrinsics");
  if (!bi) return std::unexpected(bi.error());
  if (const Json* c = Parser::child(**bi, "lidar_origin_to_beam_origin_mm"); c != nullptr) {
    if (!c->is_number())
      return p.fail("beam_intrinsics.lidar_origin_to_beam_origin_mm", "not a number");
    m.lidar_origin_to_beam_origin_mm = c->get<double>();
  }
  if (Parser::child(**bi, "beam_to_lidar_transform") != nullptr) {
    auto t = p.transform(**bi, "beam_to_lidar_transform");
    if (!t) return p.fail("beam_intrinsics.beam_to_lidar_transform", t.error());
    m.beam_to_lidar_transform = *t;
  }
  m.lidar_to_sensor_transform = default_lidar_to_sensor();
  if (const Json* li = Parser::child(root, "lidar_intrinsics"); li != nullptr) {
    auto t = p.transform(*li, "lidar_to_sensor_transform");
    if (!t) return p.fail("lidar_intrinsics.lidar_to_sensor_transform", t.error());
    m.lidar_to_sensor_transform = *t;
  }
  if (const Json* ii = Parser::child(root, "imu_intrinsics"); ii != nullptr) {
    auto t = p.transform(*ii, "imu_to_sensor_transform");
    if (!t) return p.fail("imu_intrinsics.imu_to_sensor_transform", t.error());
    m.imu_to_sensor_transform = *t;
  }
  if (auto r = finish(p, **bi, "beam_intrinsics.", m); !r) return std::unexpected(r.error());
  return m;
}

std::expected<Metadata, std::string> parse_flat(const Parser& p, const Json& root) {
  Metadata m;
  m.legacy_layout = true;
  if (const Json* c = Parser::child(root, "prod_line"); c != nullptr && c->is_string()) {
    m.prod_line = c->get<std::string>();
  }
  m.serial = parse_serial(Parser::child(root, "prod_sn"));
  m.init_id = parse_init_id(Parser::child(root, "initialization_id"));
  parse_firmware(root, m);
  auto mode = p.string(root, "lidar_mode");
  if (!mode) return std::unexpected(mode.error());
  m.lidar_mode = *mode;
  m.udp_port_lidar = optional_port(root, "udp_port_lidar", m.udp_port_lidar);
  m.udp_port_imu = optional_port(root, "udp_port_imu", m.udp_port_imu);
  if (const Json* df = Parser::child(root, "data_format"); df != nullptr) {
    if (!df->is_object()) return p.fail("data_format", "not an object");
    if (auto r = parse_data_format(p, *df, "data_format", m); !r) return std::unexpected(r.error());
  }
  if (const Json* c = Parser::child(root, "lidar_origin_to_beam_origin_mm"); c != nullptr) {
    if (!c->is_number()) return p.fail("lidar_origin_to_beam_origin_mm", "not a number");
    m.lidar_origin_to_beam_origin_mm = c->get<double>();
  }
  if (Parser::child(root, "beam_to_lidar_transform") != nullptr) {
    auto t = p.transform(root, "beam_to_lidar_transform");
    if (!t) return std::unexpected(t.error());
    m.beam_to_lidar_transform = *t;
  }
  m.lidar_to_sensor_transform = default_lidar_to_sensor();
  if (Parser::child(root, "lidar_to_sensor_transform") != nullptr) {
    auto t = p.transform(root, "lidar_to_sensor_transform");
    if (!t) return std::unexpected(t.error());
    m.lidar_to_sensor_transform = *t;
  }
  if (Parser::child(root, "imu_to_sensor_transform") != nullptr) {
    auto t = p.transform(root, "imu_to_sensor_transform");
    if (!t) return std::unexpected(t.error());
    m.imu_to_sensor_transform = *t;
  }
  if (auto r = finish(p, root, "", m); !r) return std::unexpected(r.error());
  return m;
}

}  // namespace

std::expected<Metadata, std::string> parse_metadata(std::string_view json_text,
                                                    std::string_view source) {
  const Parser p(source);
  const Json root = Json::parse(json_text, nullptr, /*allow_exceptions=*/false);
  if (root.is_discarded()) return std::unexpected(std::string(source) + ": not valid JSON");
  if (!root.is_object())
    return std::unexpected(std::string(source) + ": top level is not an object");
  try {
    const bool nested = Parser::child(root, "sensor_info") != nullptr ||
                        Parser::child(root, "beam_intrinsics") != nullptr ||
                        Parser::child(root, "lidar_data_format") != nullptr;
    return nested ? parse_nested(p, root) : parse_flat(p, root);
  } catch (const nlohmann::json::exception& e) {
    return std::unexpected(std::string(source) + ": " + e.what());
  }
}

std::expected<Metadata, std::string> load_metadata(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::unexpected(path + ": cannot open");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_metadata(ss.str(), path);
}

}  // namespace liod::drivers::ouster
