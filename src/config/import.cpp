/// @file import.cpp
/// A loaded configuration (FAST-LIO2 or liod) written as the liod file a user edits afterwards:
/// the keys the source set, each with its comments and origin, the warnings as a to-do list.

#include <algorithm>
#include <string>

#include "liod/config/fastlio.hpp"
#include "liod/config/registry.hpp"
#include "yaml_apply.hpp"

namespace liod::config {
namespace {

bool contains(const std::vector<std::string>& list, const std::string& item) {
  return std::find(list.begin(), list.end(), item) != list.end();
}

std::string header(const LoadedConfig& loaded, std::string_view source_name) {
  const std::string format =
      loaded.format == ConfigFormat::kFastLio2 ? "FAST-LIO2 configuration" : "configuration";
  std::string out = detail::comment(
      "liod configuration written by liod-config import from the " + format + " " +
          std::string{source_name} +
          ". Only the keys it set (and --set) are written; every other key has liod's default "
          "(liod --print-config --config THIS_FILE prints them all, config/liod.yaml documents "
          "them).",
      "");
  if (!loaded.warnings.empty()) {
    out += "#\n";
    out += detail::comment("What did not carry over (the import's warnings):", "");
    for (const std::string& warning : loaded.warnings) out += detail::comment("- " + warning, "");
  }
  if (!loaded.keys_to_set.empty()) {
    std::string keys;
    for (const std::string& key : loaded.keys_to_set)
      keys += std::string{keys.empty() ? "" : ", "} + key;
    out += "#\n";
    out += detail::comment("To set before running liod (commented out below): " + keys + ".", "");
  }
  return out;
}

}  // namespace

std::string print_imported_config(const LoadedConfig& loaded, std::string_view source_name,
                                  const ConfigRegistry& registry) {
  const LiodConfig defaults{};
  detail::PrintSelection selection;
  selection.include = [&](const KeySpec& spec) {
    return contains(loaded.file_keys, spec.path) || contains(loaded.override_keys, spec.path) ||
           format_value(spec.get(loaded.config)) != format_value(spec.get(defaults));
  };
  selection.commented = [&](const KeySpec& spec) {
    return contains(loaded.keys_to_set, spec.path);
  };
  selection.note = [&](const KeySpec& spec) {
    std::string note;
    for (const auto& [key, from] : loaded.origins) {
      if (key == spec.path) note += std::string{note.empty() ? "from FAST-LIO2 " : "; "} + from;
    }
    if (contains(loaded.override_keys, spec.path))
      note += std::string{note.empty() ? "" : "; "} + "--set";
    if (!selection.include(spec) && contains(loaded.keys_to_set, spec.path)) {
      note += std::string{note.empty() ? "" : "; "} + "TO SET: a FAST-LIO2 file cannot say it";
    }
    return note;
  };
  return header(loaded, source_name) + detail::print_selected(loaded.config, registry, selection);
}

}  // namespace liod::config
