#pragma once
/// @file yaml_apply.hpp
/// Private to liod_config (yaml-cpp stays inside the module): the pieces the liod loader
/// (loader.cpp), the FAST-LIO2 reader (fastlio.cpp) and the printer share. Messages are
/// `<source>[:<line>]: <key> = <value>: <problem>` (config.hpp).

#include <yaml-cpp/yaml.h>

#include <expected>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "liod/config/config.hpp"
#include "liod/config/registry.hpp"

namespace liod::config::detail {

inline constexpr int kNoLine = 0;

/// Collects messages `<source>[:<line>]: <key> = <value>: <problem>` (errors or warnings).
class Diagnostics {
 public:
  /// `with_lines` false: line numbers are dropped (a --set value is not a file).
  Diagnostics(std::string source, std::vector<std::string>& messages, bool with_lines = true)
      : source_(std::move(source)), messages_(messages), with_lines_(with_lines) {}

  void report(int line, std::string_view key, std::string_view value, std::string_view problem);
  void report_plain(int line, std::string_view text);
  /// False once ConfigError::to_string() would no longer print a further message: what only
  /// refines a message (a typo suggestion, which costs an edit distance per known key) can be
  /// skipped, so that a file of thousands of unknown keys is refused fast.
  [[nodiscard]] bool printed() const { return messages_.size() < kMaxPrintedConfigErrors; }
  [[nodiscard]] const std::string& source() const { return source_; }
  [[nodiscard]] std::size_t count() const { return messages_.size(); }

 private:
  std::string source_;
  std::vector<std::string>& messages_;
  bool with_lines_;
};

/// 1-based line of a node, kNoLine when unknown.
int line_of(const YAML::Node& node);
/// A node as the user wrote it, compactly, for messages.
std::string node_text(const YAML::Node& node);
/// Converts a node to the key's value type; the error is the problem text.
std::expected<ConfigValue, std::string> convert(const YAML::Node& node, const KeySpec& spec);

/// Applies YAML nodes to a LiodConfig through the registry, recording the keys it set.
class Applier {
 public:
  Applier(const ConfigRegistry& registry, LiodConfig& config, Diagnostics& diagnostics)
      : registry_(registry), config_(config), diagnostics_(diagnostics) {}

  /// One key's value; `shown` names the key in messages (default: the key's path). True when
  /// the value was valid and set.
  bool apply_key(const KeySpec& spec, const YAML::Node& node, int line,
                 const std::string& value_text, std::string_view shown = {});
  /// A node found at `path`: a key, a section (walked), or unknown.
  void apply_path(const std::string& path, const YAML::Node& node, int line,
                  const std::string& value_text);
  /// Every entry of a mapping whose keys live under `prefix` ("" at the top level).
  void apply_mapping(const YAML::Node& mapping, const std::string& prefix);
  /// Reports a duplicate of `path` and returns true if it was seen before in this document.
  bool duplicate(const std::string& path, int line, const YAML::Node& value);

  /// The keys set so far, in the order they were set (each once).
  [[nodiscard]] const std::vector<std::string>& applied() const { return applied_; }

 private:
  const ConfigRegistry& registry_;
  LiodConfig& config_;
  Diagnostics& diagnostics_;
  std::map<std::string, int> first_line_;  ///< duplicate detection within one document
  std::vector<std::string> applied_;
};

/// A parsed document; an error (with its line) is reported on `diagnostics`.
std::optional<YAML::Node> load_yaml(std::string_view text, Diagnostics& diagnostics);

/// True if a document's top level looks like a FAST-LIO2 configuration (fastlio.hpp): a ROS 2
/// `ros__parameters:` wrapper, or a FAST-LIO2 key in a section that is not a liod key
/// (`common.lid_topic`, `preprocess.lidar_type`, `pcd_save.*`, ...).
bool is_fastlio_document(const YAML::Node& root, const ConfigRegistry& registry);
/// Reads a FAST-LIO2 document into `config` (fastlio.cpp): errors on `errors`, warnings and
/// what was set into `loaded` (its config member is not used; `config` is).
void apply_fastlio_document(const YAML::Node& root, const ConfigRegistry& registry,
                            LiodConfig& config, Diagnostics& errors, LoadedConfig& loaded);

/// `# text` at `indent`, word-wrapped at the printer's width (printer.cpp).
std::string comment(std::string_view text, const std::string& indent);

/// What print_selected writes of a configuration.
struct PrintSelection {
  std::function<bool(const KeySpec&)> include;      ///< written as `name: value`
  std::function<bool(const KeySpec&)> commented;    ///< written as a comment `# name: value`
  std::function<std::string(const KeySpec&)> note;  ///< an extra comment line above (or "")
};
/// The keys `selection` picks, in registry order, each with the comments print_config writes
/// (printer.cpp); sections with no such key are left out.
std::string print_selected(const LiodConfig& config, const ConfigRegistry& registry,
                           const PrintSelection& selection);

}  // namespace liod::config::detail
