#pragma once
/// @file config.hpp
/// liod's configuration: one YAML file (config/liod.yaml documents every key), validated against a
/// schema (registry.hpp), with `--set key.path=value` overrides applied after the file.
///
/// Layout of the file: top-level sections (`preprocess:`, `mapping:`, `update:`, `init:`, and the
/// daemon's `lidar:`, `imu:`, `publish:`, `runtime:`), each a mapping of keys; a key's full name is
/// its dotted path (`mapping.acc_cov`). Missing keys keep their defaults (the struct defaults).
/// A FAST-LIO2 configuration file is also read (fastlio.hpp, config/FASTLIO.md): its keys are
/// mapped onto liod's, with warnings for those liod ignores (parse_config_with_warnings).
///
/// Errors: every function returns all problems found, one message each, formatted
/// `<source>[:<line>]: <key.path> = <value>: <problem>, allowed <what>` where source is the file
/// name or `--set`. No exception escapes this module's functions.
///
/// Thread-safety: the functions are reentrant; the default registry is built once (thread-safe
/// static initialisation) and never modified afterwards.

#include <cstddef>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "liod/config/app_config.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry_config.hpp"
#include "liod/core/scan_imu_sync.hpp"

namespace liod::config {

/// Everything liod reads from its configuration file, one member per section group, each the
/// module's settings struct; their keys are registered in the registry (registry.hpp).
struct LiodConfig {
  OdometryConfig odometry;  ///< estimator tunables: sections preprocess, mapping, update, init
  LidarInputConfig lidar;   ///< section lidar
  ImuInputConfig imu;       ///< section imu
  PublishConfig publish;    ///< section publish
  FramesConfig frames;      ///< section frames
  RuntimeConfig runtime;    ///< section runtime
};

/// The scan/IMU synchroniser's settings from a configuration (the daemon and liod-replay use the
/// same): the LiDAR-IMU time offset, the IMU latency budget runtime.imu_wait, and room for that
/// budget's sweeps at 20 Hz (the fastest sweep rate liod reads) as the memory bound.
SyncConfig sync_config(const LiodConfig& config);

/// LiveOdometry's settings from a configuration (the daemon and liod-replay use the same):
/// sync_config, runtime.imu_gap and runtime.lidar_gap.
LiveOdometryConfig live_odometry_config(const LiodConfig& config);

/// Messages ConfigError::to_string() prints at most; the rest are counted ("... and N more").
/// Unknown keys beyond it get no typo suggestion (each costs an edit distance per known key).
inline constexpr std::size_t kMaxPrintedConfigErrors = 20;
/// Largest configuration file load_config_file() reads [bytes] (1 MiB; a full config is ~20 kB).
inline constexpr std::size_t kMaxConfigFileBytes = std::size_t{1} << 20U;

/// All problems found while loading or overriding, one human-readable line each.
struct ConfigError {
  std::vector<std::string> messages;

  /// The first kMaxPrintedConfigErrors messages joined by '\n', then "... and N more" when there
  /// are more.
  [[nodiscard]] std::string to_string() const;
};

class ConfigRegistry;
/// The registry of every key liod knows (see registry.hpp).
const ConfigRegistry& default_registry();

/// Parses a YAML document, then applies `overrides` (see apply_overrides). `source_name` names
/// the document in messages (usually the file path). Keys not present keep their defaults.
std::expected<LiodConfig, ConfigError> parse_config(
    std::string_view yaml_text, std::string_view source_name,
    std::span<const std::string> overrides = {},
    const ConfigRegistry& registry = default_registry());

/// Reads and parses a YAML file (messages name it as given), then applies `overrides`. Only a
/// regular file (or a link to one) of at most kMaxConfigFileBytes is read: a directory, a device,
/// a FIFO or a larger file is refused with a message naming the path and what it is, before any
/// byte is read (a FIFO is opened without waiting for a writer).
std::expected<LiodConfig, ConfigError> load_config_file(
    const std::filesystem::path& path, std::span<const std::string> overrides = {},
    const ConfigRegistry& registry = default_registry());

/// Applies `key.path=value` strings in order; each value is parsed as YAML (a scalar, or a flow
/// sequence such as `[0.1, 0, 0.2]`; a section path takes a flow mapping such as
/// `mapping={acc_cov: 0.2}`) and validated like a file value, then cross-key constraints are
/// checked. All-or-nothing: on error `config` is left unchanged. Messages name `--set`.
std::expected<void, ConfigError> apply_overrides(
    LiodConfig& config, std::span<const std::string> overrides,
    const ConfigRegistry& registry = default_registry());

/// The configuration as YAML: every registered key with its value, preceded by comments giving
/// its description, unit, default and allowed values. Loading the text back gives the same values
/// (doubles are printed with round-trip precision).
std::string print_config(const LiodConfig& config,
                         const ConfigRegistry& registry = default_registry());

/// The format a configuration document was read as.
enum class ConfigFormat : std::uint8_t {
  kLiod,      ///< liod's own sections (config/liod.yaml)
  kFastLio2,  ///< a FAST-LIO2 file (config/FASTLIO.md, fastlio.hpp), ROS 1 or ROS 2 layout
};

/// A loaded configuration with what loading it found short of an error.
struct LoadedConfig {
  LiodConfig config;
  ConfigFormat format = ConfigFormat::kLiod;
  /// One line each, `<source>:<line>: <key> = <value>: <what liod does instead>`: a FAST-LIO2
  /// key liod ignores or reads differently, and which liod key to set instead.
  std::vector<std::string> warnings;
  /// The liod keys the document set, in the order it set them (each once).
  std::vector<std::string> file_keys;
  /// The liod keys `--set` set, in order (each once).
  std::vector<std::string> override_keys;
  /// FAST-LIO2 documents: liod key -> the FAST-LIO2 key(s) its value came from.
  std::vector<std::pair<std::string, std::string>> origins;
  /// FAST-LIO2 documents: liod keys a warning asks to set (what such a file cannot express).
  std::vector<std::string> keys_to_set;
};

/// parse_config, also reading FAST-LIO2 documents (ConfigFormat::kFastLio2, detected from their
/// top level: `common:`, `pcd_save:`, `preprocess.lidar_type`, or a ROS 2 `ros__parameters:`
/// wrapper), with the warnings. parse_config and load_config_file accept the same documents.
std::expected<LoadedConfig, ConfigError> parse_config_with_warnings(
    std::string_view yaml_text, std::string_view source_name,
    std::span<const std::string> overrides = {},
    const ConfigRegistry& registry = default_registry());

/// load_config_file with the warnings (see parse_config_with_warnings).
std::expected<LoadedConfig, ConfigError> load_config_file_with_warnings(
    const std::filesystem::path& path, std::span<const std::string> overrides = {},
    const ConfigRegistry& registry = default_registry());

/// Checks that a YAML document documents every registered key: each key is present, and the
/// comment lines directly above it contain `unit: <unit>` and `default: <default>` exactly as
/// print_config writes them. Returns one message per problem (empty: fully documented).
std::vector<std::string> check_documentation(std::string_view yaml_text,
                                             std::string_view source_name,
                                             const ConfigRegistry& registry = default_registry());

}  // namespace liod::config
