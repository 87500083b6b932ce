/// @file fastlio.cpp
/// FAST-LIO2 configuration files read into LiodConfig (fastlio.hpp, config/FASTLIO.md).
///
/// Facts from FAST-LIO2 (hku-mars/FAST_LIO, src/laserMapping.cpp and src/preprocess.*) behind the
/// table: lidar_type 1 Livox (CustomMsg), 2 Velodyne, 3 Ouster, 4 MARSIM (simulator clouds);
/// timestamp_unit 0 s, 1 ms, 2 us, 3 ns (of the ROS driver's per-point time field); blind is a
/// distance (compared squared with the squared range); every IMU message stamp has
/// time_offset_lidar_to_imu subtracted (so it is IMU clock minus LiDAR clock, liod's
/// mapping.time_offset is LiDAR minus IMU); extrinsic_T / extrinsic_R are Lidar_T_wrt_IMU /
/// Lidar_R_wrt_IMU (p_imu = R p_lidar + T), liod's t_imu_lidar / R_imu_lidar; fov_degree only
/// feeds a cosine nothing reads; the IMU noise enters as Q dt^2 per step, as in liod.

#include "liod/config/fastlio.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "liod/config/registry.hpp"
#include "yaml_apply.hpp"

namespace liod::config {
namespace {

using detail::Applier;
using detail::Diagnostics;
using detail::line_of;
using detail::node_text;

/// What a FAST-LIO2 key does in liod.
enum class Kind : std::uint8_t {
  kMapped,       ///< the value sets `target` as it is
  kNegated,      ///< the value's negative sets `target` (the time offset's sign convention)
  kLidarType,    ///< with preprocess.scan_line: lidar.model
  kScanLine,     ///< read with preprocess.lidar_type
  kExtrinsic,    ///< sets `target`; with an Ouster also decides lidar.extrinsic_from_metadata
  kWarn,         ///< no meaning in liod: always a warning (`note`)
  kWarnIfTrue,   ///< a bool: true asks for what liod lacks (warning), false for nothing
  kIgnored,      ///< checked, then ignored silently (its meaning goes with another key)
  kMappedOrWarn  ///< kMapped when liod has `target`, else kWarnIfTrue (a newer liod output)
};

struct Rule {
  std::string_view key;
  Kind kind;
  std::string_view target;  ///< the liod key (kMapped, kNegated, kLidarType, kExtrinsic)
  ValueType type = ValueType::kDouble;  ///< the check of kWarn / kWarnIfTrue / kIgnored values
  std::optional<Bound> lower{};
  std::optional<Bound> upper{};
  std::string_view note{};  ///< the warning
};

constexpr std::string_view kTopicNote =
    "liod reads the LiDAR's UDP packets itself, not a ROS topic: set lidar.port (0: the vendor's "
    "default port) and, to take one sensor's datagrams only, lidar.source_address";
constexpr std::string_view kImuTopicNote =
    "liod reads the IMU itself, not a ROS topic: imu.source lidar (the default) is the LiDAR's "
    "built-in IMU (Ouster, Livox); an external IMU is imu.source xsens_usb, xsens_serial or can";
constexpr std::string_view kPcdNote =
    "liod saves no PCD map (pcd_save.interval and map_file_path go with it): publish the "
    "registered scans (publish.cloud: true, on publish.cloud_topic) and record them, e.g. with "
    "ros2 bag record";

// Every FAST-LIO2 key, in the order of its files and launch parameters.
const std::array<Rule, 35> kRules{{
    {"common.lid_topic", Kind::kWarn, "", ValueType::kString, {}, {}, kTopicNote},
    {"common.imu_topic", Kind::kWarn, "", ValueType::kString, {}, {}, kImuTopicNote},
    {"common.time_sync_en",
     Kind::kWarnIfTrue,
     "",
     ValueType::kBool,
     {},
     {},
     "liod places an external IMU's samples on the LiDAR's clock itself (its clock mapper) and a "
     "built-in IMU shares the LiDAR's clock: nothing to set (mapping.time_offset_est_en "
     "estimates a residual offset online)"},
    {"common.time_offset_lidar_to_imu", Kind::kNegated, "mapping.time_offset"},
    {"preprocess.lidar_type", Kind::kLidarType, "lidar.model", ValueType::kInt},
    {"preprocess.scan_line", Kind::kScanLine, "", ValueType::kInt, ge(1), le(1024)},
    {"preprocess.scan_rate", Kind::kWarn, "", ValueType::kInt, ge(1), le(100),
     "ignored: liod cuts a Velodyne's sweeps by azimuth and times every point from its firing; "
     "the rotation rate is the sensor's own setting"},
    {"preprocess.timestamp_unit", Kind::kWarn, "", ValueType::kInt, ge(0), le(3),
     "ignored: it is the unit of the ROS driver's per-point time field (0 s, 1 ms, 2 us, 3 ns); "
     "liod times every point from the sensor's packets itself"},
    {"preprocess.blind", Kind::kMapped, "preprocess.blind"},
    {"mapping.acc_cov", Kind::kMapped, "mapping.acc_cov"},
    {"mapping.gyr_cov", Kind::kMapped, "mapping.gyr_cov"},
    {"mapping.b_acc_cov", Kind::kMapped, "mapping.b_acc_cov"},
    {"mapping.b_gyr_cov", Kind::kMapped, "mapping.b_gyr_cov"},
    {"mapping.fov_degree", Kind::kWarn, "", ValueType::kDouble, gt(0.0), le(360.0),
     "ignored (FAST-LIO2 derives a cosine from it that nothing reads): liod keeps every point "
     "between preprocess.blind and preprocess.max_range"},
    {"mapping.det_range", Kind::kMapped, "mapping.det_range"},
    {"mapping.extrinsic_est_en", Kind::kMapped, "mapping.extrinsic_est_en"},
    {"mapping.extrinsic_T", Kind::kExtrinsic, "mapping.extrinsic_T"},
    {"mapping.extrinsic_R", Kind::kExtrinsic, "mapping.extrinsic_R"},
    {"publish.path_en",
     Kind::kMappedOrWarn,
     "publish.path",
     ValueType::kBool,
     {},
     {},
     "liod publishes no nav_msgs/Path: its trajectory is the nav_msgs/Odometry on "
     "publish.odometry_topic"},
    {"publish.scan_publish_en", Kind::kMapped, "publish.cloud"},
    {"publish.dense_publish_en",
     Kind::kWarnIfTrue,
     "",
     ValueType::kBool,
     {},
     {},
     "liod publishes the deskewed scan downsampled by preprocess.filter_size_surf (FAST-LIO2's "
     "dense_publish_en: false)"},
    {"publish.scan_bodyframe_pub_en", Kind::kMapped, "publish.cloud_body"},
    {"publish.effect_map_en",
     Kind::kWarnIfTrue,
     "",
     ValueType::kBool,
     {},
     {},
     "liod publishes no cloud of the matched points"},
    {"publish.map_en",
     Kind::kWarnIfTrue,
     "",
     ValueType::kBool,
     {},
     {},
     "liod publishes no map cloud: accumulate the registered scans (publish.cloud: true)"},
    {"pcd_save.pcd_save_en", Kind::kWarnIfTrue, "", ValueType::kBool, {}, {}, kPcdNote},
    {"pcd_save.interval", Kind::kIgnored, "", ValueType::kInt, ge(-1), {}},
    {"map_file_path", Kind::kIgnored, "", ValueType::kString},
    {"feature_extract_enable",
     Kind::kWarnIfTrue,
     "",
     ValueType::kBool,
     {},
     {},
     "liod extracts no features: it matches every downsampled point (FAST-LIO2's "
     "feature_extract_enable: false)"},
    {"point_filter_num", Kind::kMapped, "preprocess.point_filter_num"},
    {"max_iteration", Kind::kMapped, "update.max_iteration"},
    {"filter_size_surf", Kind::kMapped, "preprocess.filter_size_surf"},
    {"filter_size_corner", Kind::kIgnored, "", ValueType::kDouble, gt(0.0), {}},
    {"filter_size_map", Kind::kMapped, "mapping.filter_size_map"},
    {"cube_side_length", Kind::kMapped, "mapping.cube_side_length"},
    {"runtime_pos_log_enable",
     Kind::kWarnIfTrue,
     "",
     ValueType::kBool,
     {},
     {},
     "liod writes no Log/pos_log.txt: per-scan timing and health are on /diagnostics "
     "(publish.diagnostics_topic), and liod-replay --stats writes them for a recording"},
}};

const Rule* find_rule(std::string_view key) {
  for (const Rule& rule : kRules) {
    if (rule.key == key) return &rule;
  }
  return nullptr;
}

/// One leaf of the document: its dotted path, the line of its key, its value.
struct Entry {
  std::string path;
  int line = detail::kNoLine;
  YAML::Node value;
};

/// The mapping of FAST-LIO2's keys: the document itself, or the single entry of a ROS 2
/// parameter file (`/**:` or a node name) holding `ros__parameters:`.
YAML::Node parameters_of(const YAML::Node& root) {
  if (root.IsMap() && root.size() == 1) {
    const YAML::Node inner = root.begin()->second;
    if (inner.IsMap() && inner["ros__parameters"]) return inner["ros__parameters"];
  }
  return root;
}

/// The leaves under `node` (a mapping), depth first in document order. Bad keys and duplicates
/// are reported on the applier's diagnostics.
void flatten(const YAML::Node& node, const std::string& prefix, Applier& applier,
             Diagnostics& errors, std::vector<Entry>& out) {
  for (auto it = node.begin(); it != node.end(); ++it) {
    const YAML::Node key = it->first;
    const YAML::Node value = it->second;
    const int line = line_of(key);
    if (!key.IsScalar() || key.Scalar().empty()) {
      errors.report(line, prefix.empty() ? "(top level)" : prefix, node_text(key),
                    "a key must be a plain name");
      continue;
    }
    const std::string path = prefix.empty() ? key.Scalar() : prefix + "." + key.Scalar();
    if (applier.duplicate(path, line, value)) continue;
    if (value.IsMap() && find_rule(path) == nullptr) {
      flatten(value, path, applier, errors, out);
    } else {
      out.push_back({path, line, value});
    }
  }
}

/// The LiDAR families of preprocess.lidar_type.
enum class Family : std::uint8_t { kUnknown, kLivox, kVelodyne, kOuster };

/// FAST-LIO2's lidar_type and scan_line, read before the other keys (the model decides some
/// warnings).
struct LidarKeys {
  const Entry* type = nullptr;
  const Entry* lines = nullptr;
  std::optional<std::int64_t> type_value;
  std::optional<std::int64_t> lines_value;
  Family family = Family::kUnknown;
};

/// A check-only KeySpec for a FAST-LIO2 value (kWarn / kIgnored keys, lidar_type, scan_line).
KeySpec check_spec(const Rule& rule) {
  KeySpec spec;
  spec.path = std::string{rule.key};
  spec.type = rule.type;
  spec.lower = rule.lower;
  spec.upper = rule.upper;
  return spec;
}

/// The value of `entry` checked against its rule, or nothing (an error reported).
std::optional<ConfigValue> checked(const Rule& rule, const Entry& entry, Diagnostics& errors) {
  const KeySpec spec = check_spec(rule);
  auto value = detail::convert(entry.value, spec);
  if (!value) {
    errors.report(entry.line, rule.key, node_text(entry.value), value.error());
    return std::nullopt;
  }
  if (auto problem = validate_value(spec, *value)) {
    errors.report(entry.line, rule.key, node_text(entry.value), *problem);
    return std::nullopt;
  }
  return *value;
}

/// Reads one FAST-LIO2 document into a LiodConfig.
class FastLioReader {
 public:
  FastLioReader(const ConfigRegistry& registry, LiodConfig& config, Diagnostics& errors,
                LoadedConfig& loaded)
      : registry_(registry),
        config_(config),
        errors_(errors),
        warnings_(errors.source(), pending_),
        loaded_(loaded),
        applier_(registry, config, errors) {}

  void read(const YAML::Node& root) {
    const YAML::Node parameters = parameters_of(root);
    if (!parameters.IsMap()) {
      errors_.report_plain(line_of(parameters), "ros__parameters must be a mapping of keys, got " +
                                                    node_text(parameters));
      return;
    }
    std::vector<Entry> entries;
    flatten(parameters, "", applier_, errors_, entries);
    read_lidar_keys(entries);
    for (const Entry& entry : entries) read_entry(entry);
    decide_lidar_model();
    decide_ouster_extrinsic();
    finish_keys();
    // What the file names itself is no longer to set.
    std::erase_if(loaded_.keys_to_set,
                  [this](const std::string& key) { return explicit_key(key); });
    // In the order of the lines they are about (the LiDAR's are decided last).
    std::stable_sort(pending_lines_.begin(), pending_lines_.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [line, index] : pending_lines_) loaded_.warnings.push_back(pending_[index]);
  }

 private:
  void read_lidar_keys(const std::vector<Entry>& entries) {
    for (const Entry& entry : entries) {
      if (entry.path == "preprocess.lidar_type") lidar_.type = &entry;
      if (entry.path == "preprocess.scan_line") lidar_.lines = &entry;
    }
    if (lidar_.lines != nullptr) {
      if (const auto v = checked(*find_rule("preprocess.scan_line"), *lidar_.lines, errors_)) {
        lidar_.lines_value = std::get<std::int64_t>(*v);
      }
    }
    if (lidar_.type == nullptr) return;
    const auto v = checked(*find_rule("preprocess.lidar_type"), *lidar_.type, errors_);
    if (!v) return;
    lidar_.type_value = std::get<std::int64_t>(*v);
    switch (*lidar_.type_value) {
      case 1:
        lidar_.family = Family::kLivox;
        break;
      case 2:
        lidar_.family = Family::kVelodyne;
        break;
      case 3:
        lidar_.family = Family::kOuster;
        break;
      case 4:
        errors_.report(lidar_.type->line, "preprocess.lidar_type", "4",
                       "MARSIM's simulated point clouds are a ROS topic, not a sensor liod can "
                       "read (liod-sim writes simulated recordings); allowed 1 (Livox Mid-360), 2 "
                       "(Velodyne), 3 (Ouster)");
        break;
      default:
        errors_.report(lidar_.type->line, "preprocess.lidar_type",
                       std::to_string(*lidar_.type_value),
                       "not a FAST-LIO2 LiDAR type liod decodes, allowed 1 (Livox Mid-360), 2 "
                       "(Velodyne), 3 (Ouster)");
    }
  }

  void read_entry(const Entry& entry) {
    const Rule* rule = find_rule(entry.path);
    if (rule == nullptr) {
      read_liod_key(entry);
      return;
    }
    switch (rule->kind) {
      case Kind::kMapped:
      case Kind::kExtrinsic:
        map_value(*rule, entry);
        return;
      case Kind::kMappedOrWarn:
        if (registry_.find(rule->target) != nullptr) {
          map_value(*rule, entry);
        } else {
          warn_if_true(*rule, entry);
        }
        return;
      case Kind::kNegated:
        map_negated(*rule, entry);
        return;
      case Kind::kLidarType:
      case Kind::kScanLine:
        return;  // read_lidar_keys, decide_lidar_model
      case Kind::kWarn:
        if (checked(*rule, entry, errors_)) warn(*rule, entry, std::string{rule->note});
        return;
      case Kind::kWarnIfTrue:
        warn_if_true(*rule, entry);
        return;
      case Kind::kIgnored:
        (void)checked(*rule, entry, errors_);
        return;
    }
  }

  /// A key that is not FAST-LIO2's: a liod key written into the file, or unknown.
  void read_liod_key(const Entry& entry) {
    if (registry_.find(entry.path) != nullptr || registry_.is_section(entry.path)) {
      applier_.apply_path(entry.path, entry.value, entry.line, node_text(entry.value));
      explicit_keys_.push_back(entry.path);
      return;
    }
    std::string problem =
        "unknown key: neither a FAST-LIO2 key liod reads (config/FASTLIO.md) nor a liod key";
    if (const auto suggestion = errors_.printed() ? registry_.suggest(entry.path) : std::nullopt) {
      problem += ", did you mean " + *suggestion + "?";
    }
    errors_.report(entry.line, entry.path, node_text(entry.value), problem);
  }

  void map_value(const Rule& rule, const Entry& entry) {
    const KeySpec* spec = registry_.find(rule.target);
    if (spec == nullptr) return;  // a registry without the key (tests' registries)
    const std::string shown = rule.key == rule.target
                                  ? std::string{rule.key}
                                  : std::string{rule.key} + " (liod " + spec->path + ")";
    if (applier_.apply_key(*spec, entry.value, entry.line, node_text(entry.value), shown)) {
      origin(spec->path, std::string{rule.key});
      if (rule.kind == Kind::kExtrinsic && extrinsic_line_ == detail::kNoLine) {
        extrinsic_line_ = entry.line;
      }
    }
  }

  void map_negated(const Rule& rule, const Entry& entry) {
    const KeySpec* spec = registry_.find(rule.target);
    if (spec == nullptr) return;
    auto value = detail::convert(entry.value, *spec);
    if (!value) {
      errors_.report(entry.line, rule.key, node_text(entry.value), value.error());
      return;
    }
    ConfigValue negated{0.0 - std::get<double>(*value)};  // 0 - 0 is +0, not -0
    if (auto problem = validate_value(*spec, negated)) {
      errors_.report(entry.line, rule.key, node_text(entry.value),
                     "as liod's " + spec->path + " = " + format_value(negated) +
                         " (the sign flipped): " + *problem);
      return;
    }
    spec->set(config_, negated);
    record(spec->path);
    origin(spec->path, std::string{rule.key} +
                           " with the sign flipped (FAST-LIO2 subtracts it from the IMU stamps: "
                           "IMU clock minus LiDAR clock; liod's is LiDAR clock minus IMU clock)");
  }

  void warn_if_true(const Rule& rule, const Entry& entry) {
    const auto value = checked(rule, entry, errors_);
    if (value && std::get<bool>(*value)) warn(rule, entry, std::string{rule.note});
  }

  void warn(const Rule& rule, const Entry& entry, std::string note) {
    if (rule.key == "common.imu_topic" && lidar_.family == Family::kVelodyne) {
      note += "; a Velodyne has no built-in IMU: set imu.source and its keys";
      to_set("imu.source");
    }
    if (rule.key == "common.lid_topic") to_set("lidar.port");
    warn_key(entry.line, rule.key, node_text(entry.value), note);
  }

  /// A warning `<source>:<line>: <key> = <value>: <text>`, sorted by its line at the end.
  void warn_key(int line, std::string_view key, const std::string& value, const std::string& text) {
    pending_lines_.emplace_back(line, pending_lines_.size());
    warnings_.report(line, key, value, text);
  }
  /// A warning `<source>:<line>: <text>`, sorted by its line at the end.
  void warn_plain(int line, const std::string& text) {
    pending_lines_.emplace_back(line, pending_lines_.size());
    warnings_.report_plain(line, text);
  }

  /// lidar.model from lidar_type and scan_line (unless the file sets lidar.model itself).
  void decide_lidar_model() {
    if (lidar_.type == nullptr && lidar_.lines != nullptr && !explicit_key("lidar.model")) {
      warn_key(lidar_.lines->line, "preprocess.scan_line", node_text(lidar_.lines->value),
               "without preprocess.lidar_type: lidar.model stays auto (detected from the "
               "packets or lidar.metadata); set lidar.model");
      to_set("lidar.model");
    }
    if (lidar_.family == Family::kUnknown || explicit_key("lidar.model")) return;
    const std::int64_t lines = lidar_.lines_value.value_or(0);
    const int line = lidar_.type->line;
    const std::string shown = "preprocess.lidar_type = " + std::to_string(*lidar_.type_value) +
                              (lidar_.lines_value ? ", scan_line = " + std::to_string(lines) : "");
    std::string model;
    std::string note;
    const auto bad_lines = [&](const std::string& what) {
      errors_.report_plain(lidar_.lines != nullptr ? lidar_.lines->line : line,
                           shown + ": " + what);
    };
    switch (lidar_.family) {
      case Family::kLivox:
        if (lines != 0 && lines != 4) {
          return bad_lines(std::string{"a Livox with "} + std::to_string(lines) + " lines" +
                           (lines == 6 ? " is an Avia or a Horizon" : "") +
                           ": liod decodes the Livox Mid-360 only (scan_line 4)");
        }
        model = "Mid-360";
        if (lines == 0) note = "preprocess.scan_line not given: liod's Livox is the Mid-360";
        break;
      case Family::kVelodyne:
        if (lines != 0 && lines != 16 && lines != 32) {
          return bad_lines("a Velodyne with " + std::to_string(lines) +
                           " lines: liod decodes the VLP-16 (scan_line 16), VLP-32C and HDL-32E "
                           "(scan_line 32)");
        }
        model = lines == 16 ? "VLP-16" : "auto";
        if (lines != 16) {
          note =
              "lidar.model auto tells a VLP-32C from an HDL-32E by the packets' timing (the log "
              "names the evidence); set lidar.model to name it";
          to_set("lidar.model");
        }
        break;
      case Family::kOuster:
        if (lines != 0 && lines != 16 && lines != 32 && lines != 64 && lines != 128) {
          return bad_lines("an Ouster has 16, 32, 64 or 128 lines");
        }
        model = "auto";
        note =
            "lidar.model auto takes the Ouster's model (OS0, OS1 or OS2) and beams from its "
            "metadata: set lidar.metadata (the sensor's metadata JSON)";
        to_set("lidar.metadata");
        break;
      case Family::kUnknown:
        return;
    }
    set_value("lidar.model", ConfigValue{model},
              lidar_.lines_value ? "preprocess.lidar_type and preprocess.scan_line"
                                 : "preprocess.lidar_type");
    if (!note.empty()) warn_plain(line, shown + ": " + note);
  }

  /// An Ouster: the file's extrinsic, if it is not the identity, replaces the metadata's.
  void decide_ouster_extrinsic() {
    if (lidar_.family != Family::kOuster || extrinsic_line_ == detail::kNoLine ||
        explicit_key("lidar.extrinsic_from_metadata")) {
      return;
    }
    const auto& e = config_.odometry.extrinsic;
    const bool identity = e.extrinsic_T.isZero(0.0) && e.extrinsic_R == Eigen::Matrix3d::Identity();
    if (identity) {
      warn_plain(
          extrinsic_line_,
          "mapping.extrinsic_T / extrinsic_R: the identity; for an Ouster liod takes the "
          "extrinsic from lidar.metadata (imu_to_sensor_transform, lidar.extrinsic_from_metadata: "
          "true); set lidar.extrinsic_from_metadata: false to use the file's");
      return;
    }
    set_value("lidar.extrinsic_from_metadata", ConfigValue{false},
              "mapping.extrinsic_T / extrinsic_R (the file's calibration of an Ouster)");
    warn_plain(
        extrinsic_line_,
        "mapping.extrinsic_T / extrinsic_R: liod uses this calibration instead of the metadata's "
        "imu_to_sensor_transform (lidar.extrinsic_from_metadata: false); it must place the "
        "sensor frame (os_sensor, the frame of liod's Ouster points) in the IMU frame (os_imu)");
  }

  void set_value(const std::string& path, ConfigValue value, const std::string& from) {
    const KeySpec* spec = registry_.find(path);
    if (spec == nullptr || validate_value(*spec, value)) return;
    spec->set(config_, value);
    record(path);
    origin(path, from);
  }

  /// A key set outside the applier (which keeps the order keys were set in; these join it).
  void record(const std::string& path) {
    if (std::find(extra_keys_.begin(), extra_keys_.end(), path) == extra_keys_.end()) {
      extra_keys_.push_back(path);
    }
  }
  void finish_keys() {
    loaded_.file_keys = applier_.applied();
    for (const std::string& key : extra_keys_) {
      if (std::find(loaded_.file_keys.begin(), loaded_.file_keys.end(), key) ==
          loaded_.file_keys.end()) {
        loaded_.file_keys.push_back(key);
      }
    }
  }
  void origin(const std::string& path, const std::string& from) {
    loaded_.origins.emplace_back(path, from);
  }
  void to_set(const std::string& path) {
    if (std::find(loaded_.keys_to_set.begin(), loaded_.keys_to_set.end(), path) ==
        loaded_.keys_to_set.end()) {
      loaded_.keys_to_set.push_back(path);
    }
  }
  [[nodiscard]] bool explicit_key(const std::string& path) const {
    return std::find(explicit_keys_.begin(), explicit_keys_.end(), path) != explicit_keys_.end();
  }

  const ConfigRegistry& registry_;
  LiodConfig& config_;
  Diagnostics& errors_;
  std::vector<std::string> pending_;  ///< warnings in the order they were found
  std::vector<std::pair<int, std::size_t>> pending_lines_;  ///< line, index into pending_
  Diagnostics warnings_;
  LoadedConfig& loaded_;
  Applier applier_;
  LidarKeys lidar_;
  int extrinsic_line_ = detail::kNoLine;
  std::vector<std::string> explicit_keys_;  ///< liod keys the file names itself
  std::vector<std::string> extra_keys_;     ///< keys set outside the applier
};

}  // namespace

std::span<const FastLioKey> fastlio_keys() {
  static const std::vector<FastLioKey> keys = [] {
    std::vector<FastLioKey> out;
    for (const Rule& rule : kRules) {
      const bool sets = rule.kind == Kind::kMapped || rule.kind == Kind::kNegated ||
                        rule.kind == Kind::kLidarType || rule.kind == Kind::kExtrinsic ||
                        rule.kind == Kind::kMappedOrWarn;
      out.push_back({rule.key, sets ? rule.target : std::string_view{}});
    }
    return out;
  }();
  return keys;
}

namespace detail {

bool is_fastlio_document(const YAML::Node& root, const ConfigRegistry& registry) {
  if (!root.IsMap()) return false;
  const YAML::Node parameters = parameters_of(root);
  if (!parameters.is(root)) return true;  // a ROS 2 parameter file
  for (const Rule& rule : kRules) {
    const auto dot = rule.key.find('.');
    if (dot == std::string_view::npos || registry.find(rule.key) != nullptr) continue;
    const YAML::Node section = root[std::string{rule.key.substr(0, dot)}];
    if (section && section.IsMap() && section[std::string{rule.key.substr(dot + 1)}]) return true;
  }
  return false;
}

void apply_fastlio_document(const YAML::Node& root, const ConfigRegistry& registry,
                            LiodConfig& config, Diagnostics& errors, LoadedConfig& loaded) {
  FastLioReader reader(registry, config, errors, loaded);
  reader.read(root);
}

}  // namespace detail

}  // namespace liod::config
