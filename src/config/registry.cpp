/// @file registry.cpp
/// ConfigRegistry, value formatting and per-key validation.

#include "liod/config/registry.hpp"

#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <system_error>

namespace liod::config {
namespace {

/// Classic Levenshtein distance (insert, delete, substitute each cost 1).
std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      const std::size_t substitute = diagonal + (a[i - 1] == b[j - 1] ? 0 : 1);
      row[j] = std::min({above + 1, row[j - 1] + 1, substitute});
      diagonal = above;
    }
  }
  return row[b.size()];
}

std::string_view leaf_of(std::string_view path) {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? path : path.substr(dot + 1);
}

std::string_view parent_of(std::string_view path) {
  const auto dot = path.rfind('.');
  return dot == std::string_view::npos ? std::string_view{} : path.substr(0, dot);
}

bool valid_component_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
}

/// "%.3g" of a diagnostic quantity (not a value the user typed).
std::string short_number(double value) {
  std::array<char, 32> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "%.3g", value);
  return std::string{buffer.data()};
}

std::string range_text(const KeySpec& spec) {
  constexpr double kLargestPrintedAsInteger = 1e15;
  auto number = [](double v) {
    if (v == std::floor(v) && std::abs(v) < kLargestPrintedAsInteger) {
      return std::to_string(static_cast<std::int64_t>(v));
    }
    return format_value(ConfigValue{v});
  };
  const auto& lo = spec.lower;
  const auto& hi = spec.upper;
  if (lo && hi) {
    return number(lo->value) + (lo->inclusive ? " <= " : " < ") + "value" +
           (hi->inclusive ? " <= " : " < ") + number(hi->value);
  }
  if (lo) return std::string{"value "} + (lo->inclusive ? ">= " : "> ") + number(lo->value);
  if (hi) return std::string{"value "} + (hi->inclusive ? "<= " : "< ") + number(hi->value);
  return "any finite value";
}

std::string join(const std::vector<std::string>& items, std::string_view separator) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) {
    if (i > 0) out += separator;
    out += items[i];
  }
  return out;
}

bool in_range(const KeySpec& spec, double value) {
  if (spec.lower) {
    if (spec.lower->inclusive ? value < spec.lower->value : value <= spec.lower->value) {
      return false;
    }
  }
  if (spec.upper) {
    if (spec.upper->inclusive ? value > spec.upper->value : value >= spec.upper->value) {
      return false;
    }
  }
  return true;
}

}  // namespace

std::string ConfigError::to_string() const {
  if (messages.size() <= kMaxPrintedConfigErrors) return join(messages, "\n");
  const std::vector<std::string> first(
      messages.begin(), messages.begin() + static_cast<std::ptrdiff_t>(kMaxPrintedConfigErrors));
  return join(first, "\n") + "\n... and " +
         std::to_string(messages.size() - kMaxPrintedConfigErrors) + " more";
}

std::string format_value(const ConfigValue& value) {
  struct Formatter {
    std::string operator()(bool v) const { return v ? "true" : "false"; }
    std::string operator()(std::int64_t v) const { return std::to_string(v); }
    std::string operator()(double v) const {
      if (std::isnan(v)) return ".nan";
      if (std::isinf(v)) return v > 0 ? ".inf" : "-.inf";
      std::array<char, 64> buffer{};
      const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), v);
      std::string text(buffer.data(), result.ptr);
      // "1e-04" -> "1.0e-04": also a float for YAML 1.1 readers (PyYAML), same value.
      const auto e = text.find('e');
      if (e != std::string::npos && text.find('.') == std::string::npos) text.insert(e, ".0");
      return text;
    }
    std::string operator()(const std::string& v) const {
      // Quote unless every character is harmless in a plain scalar.
      const bool plain = !v.empty() && std::all_of(v.begin(), v.end(), [](char c) {
        return valid_component_char(c) || c == '/' || c == '.' || c == '-';
      });
      if (plain && v != "true" && v != "false" && v != "null" && v != "~") return v;
      std::string quoted = "\"";
      for (const char c : v) {
        if (c == '"' || c == '\\') quoted += '\\';
        quoted += c;
      }
      return quoted + "\"";
    }
    std::string operator()(const Eigen::Vector3d& v) const {
      std::string out = "[";
      for (Eigen::Index i = 0; i < 3; ++i) {
        if (i > 0) out += ", ";
        out += (*this)(v[i]);
      }
      return out + "]";
    }
    std::string operator()(const Eigen::Matrix3d& m) const {
      std::string out = "[";
      for (Eigen::Index r = 0; r < 3; ++r) {
        for (Eigen::Index c = 0; c < 3; ++c) {
          if (r > 0 || c > 0) out += ", ";
          out += (*this)(m(r, c));
        }
      }
      return out + "]";
    }
  };
  return std::visit(Formatter{}, value);
}

std::string allowed_text(const KeySpec& spec) {
  const std::string unit = spec.unit.empty() ? std::string{} : " [" + spec.unit + "]";
  switch (spec.type) {
    case ValueType::kBool:
      return "true or false";
    case ValueType::kInt:
      return "an integer " + range_text(spec) + unit;
    case ValueType::kDouble:
      return range_text(spec) + unit;
    case ValueType::kString:
      return "a string" + unit;
    case ValueType::kEnum:
      return "one of: " + join(spec.allowed, ", ");
    case ValueType::kVector3:
      return "[x, y, z] with each " + range_text(spec) + unit;
    case ValueType::kMatrix3:
      return spec.rotation ? "9 numbers (3x3 row-major) forming a rotation: orthonormal, det +1 "
                             "(tolerance " +
                                 short_number(kRotationTolerance) + ")"
                           : "9 numbers (3x3 row-major)" + unit;
  }
  return "?";
}

std::optional<std::string> validate_value(const KeySpec& spec, ConfigValue& value) {
  const std::string allowed = ", allowed " + allowed_text(spec);
  switch (spec.type) {
    case ValueType::kBool:
    case ValueType::kString:
      break;
    case ValueType::kInt: {
      const auto v = std::get<std::int64_t>(value);
      if (!in_range(spec, static_cast<double>(v))) return "out of range" + allowed;
      break;
    }
    case ValueType::kDouble: {
      const double v = std::get<double>(value);
      if (!std::isfinite(v)) return "not a finite number" + allowed;
      if (!in_range(spec, v)) return "out of range" + allowed;
      break;
    }
    case ValueType::kEnum: {
      const auto& v = std::get<std::string>(value);
      if (std::find(spec.allowed.begin(), spec.allowed.end(), v) == spec.allowed.end()) {
        return "not an allowed value" + allowed;
      }
      break;
    }
    case ValueType::kVector3: {
      const auto& v = std::get<Eigen::Vector3d>(value);
      for (Eigen::Index i = 0; i < 3; ++i) {
        const std::string element = "element " + std::to_string(i);
        if (!std::isfinite(v[i])) return element + " is not a finite number" + allowed;
        if (!in_range(spec, v[i])) return element + " is out of range" + allowed;
      }
      break;
    }
    case ValueType::kMatrix3: {
      auto& m = std::get<Eigen::Matrix3d>(value);
      if (!m.allFinite()) return "not all elements are finite numbers" + allowed;
      if (spec.rotation) {
        const double orthonormality_error =
            (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
        const double det = m.determinant();
        if (orthonormality_error > kRotationTolerance || std::abs(det - 1.0) > kRotationTolerance) {
          return "not a rotation (max |R^T R - I| = " + short_number(orthonormality_error) +
                 ", det = " + short_number(det) + ")" + allowed;
        }
        if (orthonormality_error > kRotationRenormaliseAbove) {
          // Nearest rotation in the Frobenius norm: U V^T of the SVD (the polar decomposition's
          // orthogonal factor); det stays +1 as det(m) is within the tolerance of 1.
          const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
          m = svd.matrixU() * svd.matrixV().transpose();
        }
      }
      break;
    }
  }
  if (spec.check) {
    if (auto problem = spec.check(value)) return problem;
  }
  return std::nullopt;
}

void ConfigRegistry::add(KeySpec spec) {
  const std::string where = "registry: key '" + spec.path + "': ";
  bool valid_path = !spec.path.empty() && spec.path.front() != '.' && spec.path.back() != '.' &&
                    spec.path.find("..") == std::string::npos;
  for (const char c : spec.path) valid_path = valid_path && (valid_component_char(c) || c == '.');
  if (!valid_path) {
    problems_.push_back(where + "path must be dot-separated [A-Za-z0-9_] components");
    return;
  }
  if (find(spec.path) != nullptr) {
    problems_.push_back(where + "registered twice");
    return;
  }
  if (is_section(spec.path)) {
    problems_.push_back(where + "is already a section");
    return;
  }
  for (std::string_view prefix = parent_of(spec.path); !prefix.empty();
       prefix = parent_of(prefix)) {
    if (find(prefix) != nullptr) {
      problems_.push_back(where + "its section '" + std::string{prefix} + "' is a key");
      return;
    }
  }
  if (!spec.get || !spec.set) {
    problems_.push_back(where + "no field binding (use make_key)");
    return;
  }
  if (spec.type == ValueType::kEnum && spec.allowed.empty()) {
    problems_.push_back(where + "enum without allowed values");
    return;
  }
  if (spec.type != ValueType::kEnum && !spec.allowed.empty()) {
    problems_.push_back(where +
                        "allowed values on a key that is not an enum (bind an enum field with "
                        "enum_names, enum_names.hpp)");
    return;
  }
  ConfigValue default_value = spec.get(LiodConfig{});
  if (auto problem = validate_value(spec, default_value)) {
    problems_.push_back(where + "default " + format_value(default_value) + " fails: " + *problem);
  }
  keys_.push_back(std::move(spec));
}

void ConfigRegistry::add_section(std::string path, std::string description) {
  for (auto& [existing, text] : sections_) {
    if (existing == path) {
      text = std::move(description);
      return;
    }
  }
  sections_.emplace_back(std::move(path), std::move(description));
}

void ConfigRegistry::add_constraint(ConfigConstraint constraint) {
  for (const auto& key : constraint.keys) {
    if (find(key) == nullptr) {
      problems_.push_back("registry: constraint '" + constraint.requirement +
                          "' names unknown key '" + key + "'");
    }
  }
  if (!constraint.holds) {
    problems_.push_back("registry: constraint '" + constraint.requirement + "' has no test");
    return;
  }
  if (!constraint.holds(LiodConfig{})) {
    problems_.push_back("registry: the defaults violate '" + constraint.requirement + "'");
  }
  constraints_.push_back(std::move(constraint));
}

const KeySpec* ConfigRegistry::find(std::string_view path) const {
  for (const auto& key : keys_) {
    if (key.path == path) return &key;
  }
  return nullptr;
}

bool ConfigRegistry::is_section(std::string_view path) const {
  if (path.empty()) return false;
  return std::any_of(keys_.begin(), keys_.end(), [path](const KeySpec& key) {
    return key.path.size() > path.size() && key.path.starts_with(path) &&
           key.path[path.size()] == '.';
  });
}

std::string_view ConfigRegistry::section_description(std::string_view path) const {
  for (const auto& [section, text] : sections_) {
    if (section == path) return text;
  }
  return {};
}

std::optional<std::string> ConfigRegistry::suggest(std::string_view path) const {
  std::vector<std::string> candidates;
  for (const auto& key : keys_) {
    candidates.push_back(key.path);
    for (std::string_view prefix = parent_of(key.path); !prefix.empty();
         prefix = parent_of(prefix)) {
      if (std::find(candidates.begin(), candidates.end(), prefix) == candidates.end()) {
        candidates.emplace_back(prefix);
      }
    }
  }
  const std::string_view leaf = leaf_of(path);
  std::optional<std::string> best;
  std::size_t best_score = std::max<std::size_t>(2, leaf.size() / 4) + 1;
  for (const auto& candidate : candidates) {
    std::size_t score = edit_distance(path, candidate);
    if (parent_of(candidate) != parent_of(path)) {
      // The right name in the wrong section (e.g. FAST-LIO2's top-level filter_size_surf).
      score = std::min(score, edit_distance(leaf, leaf_of(candidate)) + 1);
    }
    if (score < best_score && score < leaf.size()) {
      best_score = score;
      best = candidate;
    }
  }
  return best;
}

const ConfigRegistry& default_registry() {
  static const ConfigRegistry registry = [] {
    ConfigRegistry r;
    register_odometry_keys(r);
    register_app_keys(r);
    return r;
  }();
  return registry;
}

}  // namespace liod::config
