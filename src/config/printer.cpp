/// @file printer.cpp
/// LiodConfig -> commented YAML, and the check that a YAML file documents every key.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <sstream>

#include "liod/config/config.hpp"
#include "liod/config/registry.hpp"
#include "yaml_apply.hpp"

namespace liod::config {
namespace {

constexpr std::size_t kCommentWidth = 98;  ///< wrap comment lines at this column
constexpr std::size_t kIndentPerLevel = 2;

}  // namespace

std::string detail::comment(std::string_view text, const std::string& indent) {
  std::string out;
  std::string line = indent + "#";
  std::istringstream words{std::string{text}};
  std::string word;
  bool empty_line = true;
  while (words >> word) {
    if (!empty_line && line.size() + 1 + word.size() > kCommentWidth) {
      out += line + "\n";
      line = indent + "#";
    }
    line += " " + word;
    empty_line = false;
  }
  return out + line + "\n";
}

namespace {

using detail::comment;
using detail::PrintSelection;

/// The line print_config writes above each key and check_documentation looks for.
std::string unit_default_line(const KeySpec& spec) {
  return "# unit: " + (spec.unit.empty() ? std::string{"-"} : spec.unit) +
         " | default: " + format_value(spec.get(LiodConfig{}));
}

/// `name: value`; a 3x3 matrix as three rows of a multi-line flow sequence.
std::string key_line(const KeySpec& spec, const ConfigValue& value, const std::string& name,
                     const std::string& indent) {
  const std::string head = indent + name + ": ";
  if (spec.type != ValueType::kMatrix3) return head + format_value(value) + "\n";
  const auto& m = std::get<Eigen::Matrix3d>(value);
  std::string out = head + "[";
  const std::string continuation(head.size() + 1, ' ');
  for (Eigen::Index r = 0; r < 3; ++r) {
    if (r > 0) out += ",\n" + continuation;
    for (Eigen::Index c = 0; c < 3; ++c) {
      if (c > 0) out += ", ";
      out += format_value(ConfigValue{m(r, c)});
    }
  }
  return out + "]\n";
}

bool in_section(const KeySpec& spec, const std::string& prefix) {
  return prefix.empty() || (spec.path.starts_with(prefix) && spec.path.size() > prefix.size() &&
                            spec.path[prefix.size()] == '.');
}

/// Whether the selection writes `spec` (as a key or a comment); every key without a selection.
bool selected(const KeySpec& spec, const PrintSelection* selection) {
  if (selection == nullptr) return true;
  return (selection->include && selection->include(spec)) ||
         (selection->commented && selection->commented(spec));
}

/// One key with its comments; commented out (`# name: value`) when the selection says so.
void print_key(const KeySpec& spec, const LiodConfig& config, const std::string& name,
               const std::string& indent, const PrintSelection* selection, std::string& out) {
  out += comment(spec.description, indent);
  out += indent + unit_default_line(spec) + "\n";
  out += comment("allowed: " + allowed_text(spec), indent);
  if (selection != nullptr && selection->note) {
    if (const std::string note = selection->note(spec); !note.empty()) out += comment(note, indent);
  }
  const bool active = selection == nullptr || (selection->include && selection->include(spec));
  const std::string line = key_line(spec, spec.get(config), name, indent);
  if (active) {
    out += line;
    return;
  }
  // A matrix spans several lines: each is commented.
  for (std::size_t start = 0; start < line.size();) {
    const auto end = line.find('\n', start);
    const auto text = std::string_view{line}.substr(start, end - start);
    const auto first = text.find_first_not_of(' ');
    out += std::string{text.substr(0, first)} + "# " + std::string{text.substr(first)} + "\n";
    start = end + 1;
  }
}

void print_children(const LiodConfig& config, const ConfigRegistry& registry,
                    const std::string& prefix, std::size_t depth, std::string& out,
                    const PrintSelection* selection) {
  const std::string indent(depth * kIndentPerLevel, ' ');
  std::vector<std::string> done;
  for (const auto& spec : registry.keys()) {
    if (!in_section(spec, prefix) || !selected(spec, selection)) continue;
    const std::string rest = prefix.empty() ? spec.path : spec.path.substr(prefix.size() + 1);
    const std::string child = rest.substr(0, rest.find('.'));
    if (std::find(done.begin(), done.end(), child) != done.end()) continue;
    if (depth == 0 || !done.empty()) out += "\n";
    done.push_back(child);
    if (child == rest) {
      print_key(spec, config, child, indent, selection, out);
    } else {
      const std::string section = prefix.empty() ? child : prefix + "." + child;
      const std::string_view description = registry.section_description(section);
      if (!description.empty()) out += comment(description, indent);
      out += indent + child + ":\n";
      print_children(config, registry, section, depth + 1, out, selection);
    }
  }
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) {
    s.remove_suffix(1);
  }
  return s;
}

/// 0-based line of the key `path` in the document, if present.
std::optional<int> find_key_line(const YAML::Node& root, std::string_view path) {
  YAML::Node node = root;
  while (true) {
    if (!node.IsMap()) return std::nullopt;
    const auto dot = path.find('.');
    const std::string_view component = path.substr(0, dot);
    YAML::Node next;
    bool found = false;
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (it->first.IsScalar() && it->first.Scalar() == component) {
        if (dot == std::string_view::npos) return it->first.Mark().line;
        next = it->second;
        found = true;
        break;
      }
    }
    if (!found) return std::nullopt;
    node.reset(next);  // rebinds; `node = next` would overwrite the pointed-to node
    path.remove_prefix(dot + 1);
  }
}

std::vector<std::string> check_documentation_impl(std::string_view yaml_text,
                                                  const std::string& source,
                                                  const ConfigRegistry& registry) {
  std::vector<std::string> problems;
  YAML::Node root;
  try {
    root = YAML::Load(std::string{yaml_text});
  } catch (const YAML::Exception& e) {
    problems.push_back(source + ":" + std::to_string(e.mark.line + 1) +
                       ": YAML syntax error: " + e.msg);
    return problems;
  }
  std::vector<std::string_view> lines;
  for (std::size_t start = 0; start <= yaml_text.size();) {
    const auto end = std::min(yaml_text.find('\n', start), yaml_text.size());
    lines.push_back(yaml_text.substr(start, end - start));
    start = end + 1;
  }
  for (const auto& spec : registry.keys()) {
    const auto line = find_key_line(root, spec.path);
    if (!line) {
      problems.push_back(source + ": " + spec.path + ": not documented (the key is missing)");
      continue;
    }
    const std::string wanted = unit_default_line(spec);
    bool documented = false;
    for (int i = *line - 1; i >= 0 && i < static_cast<int>(lines.size()); --i) {
      const std::string_view text = trim(lines[static_cast<std::size_t>(i)]);
      if (!text.starts_with('#')) break;
      documented = documented || text == wanted;
    }
    if (!documented) {
      problems.push_back(source + ":" + std::to_string(*line + 1) + ": " + spec.path +
                         ": the comment above the key lacks the line '" + wanted + "'");
    }
  }
  return problems;
}

}  // namespace

std::string print_config(const LiodConfig& config, const ConfigRegistry& registry) {
  try {
    std::string out =
        "# liod configuration. Above each key: its description; its unit and default; its "
        "allowed\n# values. Keys left out take their defaults.\n";
    print_children(config, registry, "", 0, out, nullptr);
    return out;
  } catch (const std::exception& e) {
    return std::string{"# internal error while printing the configuration: "} + e.what() + "\n";
  }
}

std::string detail::print_selected(const LiodConfig& config, const ConfigRegistry& registry,
                                   const PrintSelection& selection) {
  std::string out;
  print_children(config, registry, "", 0, out, &selection);
  return out;
}

std::vector<std::string> check_documentation(std::string_view yaml_text,
                                             std::string_view source_name,
                                             const ConfigRegistry& registry) {
  const std::string source{source_name};
  try {
    return check_documentation_impl(yaml_text, source, registry);
  } catch (const std::exception& e) {
    return {source + ": internal error: " + e.what()};
  } catch (...) {
    return {source + ": internal error: unknown exception"};
  }
}

}  // namespace liod::config
