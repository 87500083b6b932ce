/// @file loader.cpp
/// YAML -> LiodConfig through the registry: the file, then `--set` overrides, then constraints.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numbers>
#include <system_error>

#include "liod/config/config.hpp"
#include "liod/config/registry.hpp"
#include "yaml_apply.hpp"

namespace liod::config {
namespace detail {

void Diagnostics::report(int line, std::string_view key, std::string_view value,
                         std::string_view problem) {
  std::string message = source_;
  if (with_lines_ && line != kNoLine) message += ":" + std::to_string(line);
  message += ": ";
  message += key;
  message += " = ";
  message += value;
  message += ": ";
  message += problem;
  messages_.push_back(std::move(message));
}

void Diagnostics::report_plain(int line, std::string_view text) {
  std::string message = source_;
  if (with_lines_ && line != kNoLine) message += ":" + std::to_string(line);
  message += ": ";
  message += text;
  messages_.push_back(std::move(message));
}

int line_of(const YAML::Node& node) {
  const YAML::Mark mark = node.Mark();
  return mark.is_null() ? kNoLine : mark.line + 1;
}

std::string node_text(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "null";
  if (node.IsScalar()) return node.Tag() == "!" ? "\"" + node.Scalar() + "\"" : node.Scalar();
  if (node.IsSequence()) {
    std::string out = "[";
    for (std::size_t i = 0; i < node.size(); ++i) {
      if (i > 0) out += ", ";
      out += node_text(node[i]);
    }
    return out + "]";
  }
  return "{...}";
}

namespace {

bool is_plain_scalar(const YAML::Node& node) {
  return node.IsScalar() && node.Tag() != "!";
}

std::optional<double> parse_double(const YAML::Node& node) {
  if (!is_plain_scalar(node)) return std::nullopt;
  std::string_view text = node.Scalar();
  if (text.starts_with('+')) text.remove_prefix(1);
  double value = 0.0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc{} || end != text.data() + text.size() || text.empty()) {
    return std::nullopt;
  }
  return value;
}

/// The problem of a node that has the wrong YAML shape for its key.
std::string wrong_type(const KeySpec& spec, std::string_view expected, const YAML::Node& node) {
  std::string got;
  if (node.IsNull()) {
    got = " (got null)";
  } else if (node.IsMap()) {
    got = " (got a mapping)";
  } else if (node.IsSequence()) {
    got = " (got a sequence of " + std::to_string(node.size()) + ")";
  } else if (node.IsScalar() && node.Tag() == "!") {
    got = " (got a quoted string)";
  }
  const std::string allowed = allowed_text(spec);
  std::string problem = "wrong type, expected " + std::string{expected} + got;
  if (allowed != expected) problem += "; allowed " + allowed;
  return problem;
}

}  // namespace

std::expected<ConfigValue, std::string> convert(const YAML::Node& node, const KeySpec& spec) {
  switch (spec.type) {
    case ValueType::kBool: {
      if (is_plain_scalar(node)) {
        const std::string& s = node.Scalar();
        if (s == "true" || s == "True" || s == "TRUE") return ConfigValue{true};
        if (s == "false" || s == "False" || s == "FALSE") return ConfigValue{false};
      }
      return std::unexpected(wrong_type(spec, "true or false", node));
    }
    case ValueType::kInt: {
      if (is_plain_scalar(node)) {
        std::string_view text = node.Scalar();
        if (text.starts_with('+')) text.remove_prefix(1);
        std::int64_t value = 0;
        const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (error == std::errc::result_out_of_range) {
          return std::unexpected("out of range, allowed " + allowed_text(spec));
        }
        if (error == std::errc{} && end == text.data() + text.size() && !text.empty()) {
          return ConfigValue{value};
        }
      }
      return std::unexpected(wrong_type(spec, "an integer", node));
    }
    case ValueType::kDouble: {
      if (const auto value = parse_double(node)) return ConfigValue{*value};
      return std::unexpected(wrong_type(spec, "a number", node));
    }
    case ValueType::kString:
    case ValueType::kEnum: {
      if (node.IsScalar()) return ConfigValue{node.Scalar()};
      return std::unexpected(wrong_type(spec, "a string", node));
    }
    case ValueType::kVector3:
    case ValueType::kMatrix3: {
      const std::size_t count = spec.type == ValueType::kVector3 ? 3 : 9;
      const std::string expected = "a sequence of " + std::to_string(count) + " numbers";
      if (!node.IsSequence() || node.size() != count) {
        return std::unexpected(wrong_type(spec, expected, node));
      }
      std::vector<double> elements;
      for (std::size_t i = 0; i < count; ++i) {
        const auto element = parse_double(node[i]);
        if (!element) {
          return std::unexpected("wrong type, element " + std::to_string(i) + " (" +
                                 node_text(node[i]) + ") is not a number; allowed " +
                                 allowed_text(spec));
        }
        elements.push_back(*element);
      }
      if (count == 3) return ConfigValue{Eigen::Vector3d{elements[0], elements[1], elements[2]}};
      Eigen::Matrix3d m;
      for (Eigen::Index r = 0; r < 3; ++r) {
        for (Eigen::Index c = 0; c < 3; ++c)
          m(r, c) = elements[static_cast<std::size_t>(3 * r + c)];
      }
      return ConfigValue{m};
    }
  }
  return std::unexpected(std::string{"unsupported key type"});
}

bool Applier::apply_key(const KeySpec& spec, const YAML::Node& node, int line,
                        const std::string& value_text, std::string_view shown) {
  const std::string_view name = shown.empty() ? std::string_view{spec.path} : shown;
  auto value = convert(node, spec);
  if (!value) {
    diagnostics_.report(line, name, value_text, value.error());
    return false;
  }
  if (auto problem = validate_value(spec, *value)) {
    diagnostics_.report(line, name, value_text, *problem);
    return false;
  }
  spec.set(config_, *value);
  if (std::find(applied_.begin(), applied_.end(), spec.path) == applied_.end()) {
    applied_.push_back(spec.path);
  }
  return true;
}

void Applier::apply_path(const std::string& path, const YAML::Node& node, int line,
                         const std::string& value_text) {
  if (const KeySpec* spec = registry_.find(path)) {
    apply_key(*spec, node, line, value_text);
  } else if (registry_.is_section(path)) {
    if (node.IsMap()) {
      apply_mapping(node, path);
    } else if (!node.IsNull()) {
      diagnostics_.report(line, path, value_text,
                          "wrong type, expected a section (a mapping of keys)");
    }
  } else {
    std::string problem = "unknown key";
    if (const auto suggestion = diagnostics_.printed() ? registry_.suggest(path) : std::nullopt) {
      problem += ", did you mean " + *suggestion + "?";
    }
    diagnostics_.report(line, path, value_text, problem);
  }
}

bool Applier::duplicate(const std::string& path, int line, const YAML::Node& value) {
  const auto [first, inserted] = first_line_.emplace(path, line);
  if (inserted) return false;
  diagnostics_.report(line, path, node_text(value),
                      "duplicate key (first given on line " + std::to_string(first->second) + ")");
  return true;
}

void Applier::apply_mapping(const YAML::Node& mapping, const std::string& prefix) {
  for (auto it = mapping.begin(); it != mapping.end(); ++it) {
    const YAML::Node key = it->first;  // copies: `it->` yields a temporary proxy
    const YAML::Node value = it->second;
    const int line = line_of(key);
    if (!key.IsScalar() || key.Scalar().empty()) {
      diagnostics_.report(line, prefix.empty() ? "(top level)" : prefix, node_text(key),
                          "a key must be a plain name");
      continue;
    }
    const std::string path = prefix.empty() ? key.Scalar() : prefix + "." + key.Scalar();
    if (duplicate(path, line, value)) continue;
    apply_path(path, value, line, node_text(value));
  }
}

std::optional<YAML::Node> load_yaml(std::string_view text, Diagnostics& diagnostics) {
  try {
    return YAML::Load(std::string{text});
  } catch (const YAML::Exception& e) {
    diagnostics.report_plain(e.mark.is_null() ? kNoLine : e.mark.line + 1,
                             "YAML syntax error: " + e.msg);
    return std::nullopt;
  }
}

}  // namespace detail
namespace {

using detail::Applier;
using detail::Diagnostics;
using detail::kNoLine;
using detail::node_text;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

void parse_document(std::string_view text, const std::string& source,
                    const ConfigRegistry& registry, LiodConfig& config,
                    std::vector<std::string>& messages, LoadedConfig& loaded) {
  Diagnostics diagnostics(source, messages);
  const std::optional<YAML::Node> root = detail::load_yaml(text, diagnostics);
  if (!root || !root->IsDefined() || root->IsNull()) return;
  if (!root->IsMap()) {
    diagnostics.report_plain(
        detail::line_of(*root),
        "the top level must be a mapping of sections, got " + node_text(*root));
    return;
  }
  if (detail::is_fastlio_document(*root, registry)) {
    loaded.format = ConfigFormat::kFastLio2;
    detail::apply_fastlio_document(*root, registry, config, diagnostics, loaded);
    return;
  }
  Applier applier(registry, config, diagnostics);
  applier.apply_mapping(*root, "");
  loaded.file_keys = applier.applied();
}

/// Applies `--set` items; returns the keys they set, in order (each once).
std::vector<std::string> apply_override_list(LiodConfig& config,
                                             std::span<const std::string> overrides,
                                             const ConfigRegistry& registry,
                                             std::vector<std::string>& messages) {
  std::vector<std::string> set_keys;
  for (const std::string& item : overrides) {
    Diagnostics diagnostics("--set", messages, false);
    Applier applier(registry, config, diagnostics);
    const auto equals = item.find('=');
    if (equals == std::string::npos) {
      diagnostics.report_plain(kNoLine, "'" + item + "': expected key.path=value");
      continue;
    }
    const std::string path{trim(std::string_view{item}.substr(0, equals))};
    const std::string value_text{trim(std::string_view{item}.substr(equals + 1))};
    if (path.empty()) {
      diagnostics.report_plain(kNoLine, "'" + item + "': expected key.path=value (empty key)");
      continue;
    }
    YAML::Node value;
    try {
      value = YAML::Load(value_text);
    } catch (const YAML::Exception& e) {
      diagnostics.report(kNoLine, path, value_text, "YAML syntax error in the value: " + e.msg);
      continue;
    }
    applier.apply_path(path, value, kNoLine, value_text.empty() ? "(empty)" : value_text);
    for (const std::string& key : applier.applied()) {
      if (std::find(set_keys.begin(), set_keys.end(), key) == set_keys.end()) {
        set_keys.push_back(key);
      }
    }
  }
  return set_keys;
}

void check_constraints(const LiodConfig& config, const ConfigRegistry& registry,
                       const std::string& source, std::vector<std::string>& messages) {
  for (const auto& constraint : registry.constraints()) {
    if (constraint.holds(config)) continue;
    std::string values;
    for (const auto& key : constraint.keys) {
      if (!values.empty()) values += ", ";
      const KeySpec* spec = registry.find(key);
      values += key + " = " + (spec != nullptr ? format_value(spec->get(config)) : "?");
    }
    messages.push_back(source + ": " + values + ": inconsistent, allowed only " +
                       constraint.requirement);
  }
}

std::expected<LoadedConfig, ConfigError> parse_impl(std::string_view yaml_text,
                                                    const std::string& source,
                                                    std::span<const std::string> overrides,
                                                    const ConfigRegistry& registry) {
  std::vector<std::string> messages = registry.problems();
  LoadedConfig loaded;
  parse_document(yaml_text, source, registry, loaded.config, messages, loaded);
  loaded.override_keys = apply_override_list(loaded.config, overrides, registry, messages);
  check_constraints(loaded.config, registry, overrides.empty() ? source : source + " + --set",
                    messages);
  if (!messages.empty()) return std::unexpected(ConfigError{std::move(messages)});
  return loaded;
}

/// What a file that is not a regular file is, for the message refusing it.
const char* file_kind(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a regular file";
}

/// The whole file, if it is a regular file of at most kMaxConfigFileBytes; the error is the
/// problem (without the path). O_NONBLOCK: opening a FIFO does not wait for a writer.
std::expected<std::string, std::string> read_config_text(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    return std::unexpected(std::string("cannot open the configuration file: ") +
                           std::strerror(errno));
  }
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st {};
  if (::fstat(fd, &st) != 0) return std::unexpected(std::string("fstat: ") + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) {
    return std::unexpected(std::string("is ") + file_kind(st.st_mode) +
                           ", not a configuration file (a regular YAML file)");
  }
  const std::string too_large = "larger than the " + std::to_string(kMaxConfigFileBytes) +
                                " bytes (1 MiB) a configuration file may have";
  if (static_cast<std::uintmax_t>(st.st_size) > kMaxConfigFileBytes) {
    return std::unexpected(std::to_string(st.st_size) + " bytes, " + too_large);
  }
  // One byte more than allowed tells a file that grew since fstat.
  std::string text(kMaxConfigFileBytes + 1, '\0');
  std::size_t used = 0;
  while (used < text.size()) {
    const ssize_t n = ::read(fd, text.data() + used, text.size() - used);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return std::unexpected(std::string("read error: ") + std::strerror(errno));
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  if (used > kMaxConfigFileBytes) return std::unexpected(too_large);
  text.resize(used);
  return text;
}

ConfigError internal_error(const std::string& source, const char* what) {
  return ConfigError{{source + ": internal error: " + what}};
}

}  // namespace

std::expected<LoadedConfig, ConfigError> parse_config_with_warnings(
    std::string_view yaml_text, std::string_view source_name,
    std::span<const std::string> overrides, const ConfigRegistry& registry) {
  const std::string source{source_name};
  try {
    return parse_impl(yaml_text, source, overrides, registry);
  } catch (const std::exception& e) {
    return std::unexpected(internal_error(source, e.what()));
  } catch (...) {
    return std::unexpected(internal_error(source, "unknown exception"));
  }
}

std::expected<LoadedConfig, ConfigError> load_config_file_with_warnings(
    const std::filesystem::path& path, std::span<const std::string> overrides,
    const ConfigRegistry& registry) {
  const std::string source = path.string();
  try {
    auto text = read_config_text(source);
    if (!text) return std::unexpected(ConfigError{{source + ": " + text.error()}});
    return parse_impl(*text, source, overrides, registry);
  } catch (const std::exception& e) {
    return std::unexpected(internal_error(source, e.what()));
  } catch (...) {
    return std::unexpected(internal_error(source, "unknown exception"));
  }
}

std::expected<LiodConfig, ConfigError> parse_config(std::string_view yaml_text,
                                                    std::string_view source_name,
                                                    std::span<const std::string> overrides,
                                                    const ConfigRegistry& registry) {
  auto loaded = parse_config_with_warnings(yaml_text, source_name, overrides, registry);
  if (!loaded) return std::unexpected(std::move(loaded.error()));
  return std::move(loaded->config);
}

std::expected<LiodConfig, ConfigError> load_config_file(const std::filesystem::path& path,
                                                        std::span<const std::string> overrides,
                                                        const ConfigRegistry& registry) {
  auto loaded = load_config_file_with_warnings(path, overrides, registry);
  if (!loaded) return std::unexpected(std::move(loaded.error()));
  return std::move(loaded->config);
}

std::expected<void, ConfigError> apply_overrides(LiodConfig& config,
                                                 std::span<const std::string> overrides,
                                                 const ConfigRegistry& registry) {
  try {
    std::vector<std::string> messages = registry.problems();
    LiodConfig updated = config;
    apply_override_list(updated, overrides, registry, messages);
    check_constraints(updated, registry, "--set", messages);
    if (!messages.empty()) return std::unexpected(ConfigError{std::move(messages)});
    config = std::move(updated);
    return {};
  } catch (const std::exception& e) {
    return std::unexpected(internal_error("--set", e.what()));
  } catch (...) {
    return std::unexpected(internal_error("--set", "unknown exception"));
  }
}

SyncConfig sync_config(const LiodConfig& config) {
  constexpr double kFastestSweepHz = 20.0;
  SyncConfig sc;
  sc.time_offset_s = config.odometry.extrinsic.time_offset;
  sc.max_wait_s = config.runtime.imu_wait;
  sc.max_pending_scans = static_cast<std::size_t>(std::ceil(sc.max_wait_s * kFastestSweepHz)) + 4;
  return sc;
}

LiveOdometryConfig live_odometry_config(const LiodConfig& config) {
  LiveOdometryConfig lc;
  lc.sync = sync_config(config);
  lc.imu_gap_ns = from_seconds(config.runtime.imu_gap);
  lc.lidar_gap_ns = from_seconds(config.runtime.lidar_gap);
  lc.imu_fallback = config.runtime.imu_fallback;
  lc.imu_timeout_ns = from_seconds(config.runtime.imu_timeout);
  lc.lost_timeout_ns = from_seconds(config.runtime.lost_timeout);
  const MapConfig& m = config.odometry.map;
  lc.localization.enabled = m.mode != MapMode::kOdometry && m.relocalize;
  lc.localization.search_radius_m = m.relocalize_radius;
  lc.localization.yaw_radius_rad = m.relocalize_yaw_radius * std::numbers::pi / 180.0;
  lc.localization.min_match_fraction = m.min_match_fraction;
  lc.localization.lost_scans = m.lost_scans;
  return lc;
}

}  // namespace liod::config
