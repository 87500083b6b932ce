#pragma once
/// @file registry.hpp
/// The configuration schema: one KeySpec per key (dotted path, type, unit, allowed values,
/// description, binding to a LiodConfig field). The same registry drives loading, validation,
/// `--set` overrides, printing and the documentation check (config.hpp).
///
/// Adding a key (nothing else needs to change; no key count to update):
///   1. the field, with its default, in the module's settings struct (OdometryConfig,
///      app_config.hpp, or a module's own options struct such as publish::PublisherConfig); a
///      value from a fixed set is an enum with its names beside it (enum_names.hpp);
///   2. its registration: one add(make_key({path, unit, description, bounds, check}, access)) in
///      the section's register_<section>_keys (src/config/odometry_keys.cpp, app_keys.cpp);
///      make_key takes the type, and an enum's allowed values, from the field;
///   3. its entry in config/liod.yaml, which documents every key: the description, the line
///      `# unit: <unit> | default: <default>` and `# allowed: ...` above `name: <default>`, as
///      `liod --print-config` prints it (test_config's ConfigShippedFile checks the file against
///      the registry, and names the line a key lacks).
/// Code reading the key uses the field; an enum is compared as an enum, printed with to_string.
/// A new section: a LiodConfig member, a register_<section>_keys calling add_section / add /
/// add_constraint, called from default_registry() (src/config/registry.cpp). Defaults are never
/// written twice: a key's default is the value of its field in a default-constructed LiodConfig.
///
/// Thread-safety: a registry is not synchronised; build it completely, then share it read-only.

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "liod/config/config.hpp"
#include "liod/config/enum_names.hpp"

namespace liod::config {

/// The type of a key's value as written in YAML.
enum class ValueType {
  kBool,     ///< true / false
  kInt,      ///< an integer scalar
  kDouble,   ///< a finite number (integers accepted)
  kString,   ///< any scalar, taken as text
  kVector3,  ///< a sequence of 3 finite numbers
  kMatrix3,  ///< a sequence of 9 finite numbers, row-major
  kEnum,     ///< one of KeySpec::allowed (a string)
};

/// A value of any key type. kInt holds std::int64_t, kEnum holds std::string.
using ConfigValue =
    std::variant<bool, std::int64_t, double, std::string, Eigen::Vector3d, Eigen::Matrix3d>;

/// One end of an allowed interval.
struct Bound {
  double value = 0.0;
  bool inclusive = true;
};
inline constexpr Bound gt(double v) {
  return Bound{v, false};
}  ///< value > v
inline constexpr Bound ge(double v) {
  return Bound{v, true};
}  ///< value >= v
inline constexpr Bound lt(double v) {
  return Bound{v, false};
}  ///< value < v
inline constexpr Bound le(double v) {
  return Bound{v, true};
}  ///< value <= v

/// Tolerance of the rotation check: max |R^T R - I| element and |det R - 1|.
inline constexpr double kRotationTolerance = 1e-6;
/// Rotations with max |R^T R - I| above this (and within kRotationTolerance) are replaced by the
/// nearest rotation; below it they are kept bit for bit, so print -> load round trips exactly.
inline constexpr double kRotationRenormaliseAbove = 1e-12;

/// The schema of one key.
struct KeySpec {
  std::string path{};  ///< dotted path, e.g. "mapping.acc_cov"
  ValueType type = ValueType::kDouble;
  std::string unit{};                  ///< e.g. "m", "(m/s^2)^2"; empty: dimensionless
  std::string description{};           ///< one line, no unit (the unit is printed beside it)
  std::optional<Bound> lower{};        ///< kInt, kDouble; kVector3: each element
  std::optional<Bound> upper{};        ///< kInt, kDouble; kVector3: each element
  std::vector<std::string> allowed{};  ///< kEnum: the accepted strings (make_key: the enum's names)
  bool rotation = false;  ///< kMatrix3: must be a rotation (re-orthonormalised if within tolerance)
  /// Optional extra check of a value that passed the type and range checks. Returns the problem
  /// (e.g. "not a readable file, allowed an existing file") or nothing.
  std::function<std::optional<std::string>(const ConfigValue&)> check{};
  /// Reads the bound field (set by make_key).
  std::function<ConfigValue(const LiodConfig&)> get{};
  /// Writes the bound field; the value has already been validated (set by make_key).
  std::function<void(LiodConfig&, const ConfigValue&)> set{};
};

/// A rule over several keys, checked after the file and the overrides are applied.
struct ConfigConstraint {
  std::vector<std::string> keys{};  ///< the keys involved (their values are quoted in messages)
  std::string requirement{};        ///< e.g. "preprocess.blind < preprocess.max_range"
  std::function<bool(const LiodConfig&)> holds{};
};

/// The set of known keys, sections and constraints.
class ConfigRegistry {
 public:
  /// Registers a key. Programming mistakes (duplicate path, a path that is also a section,
  /// missing binding, a default that fails its own validation) are recorded, see problems().
  void add(KeySpec spec);
  /// Describes a section (printed as a comment above it). Sections also exist implicitly as the
  /// prefixes of key paths.
  void add_section(std::string path, std::string description);
  void add_constraint(ConfigConstraint constraint);

  [[nodiscard]] const std::vector<KeySpec>& keys() const { return keys_; }
  [[nodiscard]] const std::vector<ConfigConstraint>& constraints() const { return constraints_; }
  /// The key with this exact path, or nullptr.
  [[nodiscard]] const KeySpec* find(std::string_view path) const;
  /// True if `path` is a proper prefix (at a '.') of some key's path.
  [[nodiscard]] bool is_section(std::string_view path) const;
  /// The description given to add_section, or empty.
  [[nodiscard]] std::string_view section_description(std::string_view path) const;
  /// The registered key or section closest to an unknown `path` (edit distance of the full path,
  /// or of the last component in another section), if close enough to be a likely typo.
  [[nodiscard]] std::optional<std::string> suggest(std::string_view path) const;
  /// Registration mistakes found by add() and add_section(); empty for a sound registry.
  [[nodiscard]] const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<KeySpec> keys_;
  std::vector<std::pair<std::string, std::string>> sections_;  ///< path, description
  std::vector<ConfigConstraint> constraints_;
  std::vector<std::string> problems_;
};

namespace detail {
template <typename T>
inline constexpr bool kAlwaysFalse = false;
}  // namespace detail

/// A KeySpec bound to the field that `access` returns. `access` must be callable with both a
/// `LiodConfig&` and a `const LiodConfig&`, e.g. `[](auto& c) -> auto& { return c.odometry.x; }`.
/// The field type picks the ValueType: bool, an integer type (kInt; the type's limits are added to
/// the bounds), float/double, std::string, a NamedEnum (kEnum: KeySpec::allowed are the enum's
/// names, the YAML string is parsed into the enum here, once; enum_names.hpp), Eigen::Vector3d,
/// Eigen::Matrix3d. Fields set in `spec` other than type/get/set/allowed (unit, bounds, ...) are
/// kept; `allowed` is for enums only and comes from the enum's names.
template <typename Access>
KeySpec make_key(KeySpec spec, Access access) {
  using Field = std::remove_cvref_t<decltype(access(std::declval<LiodConfig&>()))>;
  spec.get = [access](const LiodConfig& config) -> ConfigValue {
    const auto& field = access(config);
    if constexpr (std::is_same_v<Field, bool>) {
      return ConfigValue{field};
    } else if constexpr (std::is_integral_v<Field>) {
      return ConfigValue{static_cast<std::int64_t>(field)};
    } else if constexpr (std::is_floating_point_v<Field>) {
      return ConfigValue{static_cast<double>(field)};
    } else if constexpr (NamedEnum<Field>) {
      return ConfigValue{std::string{to_string(field)}};
    } else {
      return ConfigValue{field};
    }
  };
  spec.set = [access](LiodConfig& config, const ConfigValue& value) {
    auto& field = access(config);
    if constexpr (std::is_same_v<Field, bool>) {
      field = std::get<bool>(value);
    } else if constexpr (std::is_integral_v<Field>) {
      field = static_cast<Field>(std::get<std::int64_t>(value));
    } else if constexpr (std::is_floating_point_v<Field>) {
      field = static_cast<Field>(std::get<double>(value));
    } else if constexpr (NamedEnum<Field>) {
      // Validated against KeySpec::allowed, the same names: always found.
      if (const auto parsed = from_string<Field>(std::get<std::string>(value))) field = *parsed;
    } else {
      field = std::get<Field>(value);
    }
  };
  if constexpr (std::is_same_v<Field, bool>) {
    spec.type = ValueType::kBool;
  } else if constexpr (std::is_integral_v<Field>) {
    spec.type = ValueType::kInt;
    const auto type_min = static_cast<double>(std::numeric_limits<Field>::min());
    const auto type_max = static_cast<double>(std::numeric_limits<Field>::max());
    if (!spec.lower || spec.lower->value < type_min) spec.lower = ge(type_min);
    if (!spec.upper || spec.upper->value > type_max) spec.upper = le(type_max);
  } else if constexpr (std::is_floating_point_v<Field>) {
    spec.type = ValueType::kDouble;
  } else if constexpr (std::is_same_v<Field, std::string>) {
    spec.type = ValueType::kString;
  } else if constexpr (NamedEnum<Field>) {
    spec.type = ValueType::kEnum;
    spec.allowed.clear();
    for (const EnumName<Field>& entry : enum_names(Field{})) spec.allowed.emplace_back(entry.text);
  } else if constexpr (std::is_same_v<Field, Eigen::Vector3d>) {
    spec.type = ValueType::kVector3;
  } else if constexpr (std::is_same_v<Field, Eigen::Matrix3d>) {
    spec.type = ValueType::kMatrix3;
  } else {
    static_assert(
        detail::kAlwaysFalse<Field>,
        "unsupported configuration field type (an enum needs enum_names, enum_names.hpp)");
  }
  return spec;
}

/// Registers the estimator's keys (sections preprocess, mapping, update, init) bound to
/// LiodConfig::odometry.
void register_odometry_keys(ConfigRegistry& registry);

/// Registers the daemon's keys (sections lidar, imu, publish, runtime).
void register_app_keys(ConfigRegistry& registry);

/// Formats a value the way print_config writes it (valid YAML; doubles round-trip exactly).
std::string format_value(const ConfigValue& value);

/// Human-readable allowed values of a key, e.g. "0 < value <= 100 [(m/s^2)^2]".
std::string allowed_text(const KeySpec& spec);

/// Checks a typed value against the key's range / allowed strings / rotation / extra check. A
/// rotation within kRotationTolerance is re-orthonormalised in place. Returns the problem text
/// (e.g. "out of range, allowed 0 < value <= 100 [m]") or nothing.
std::optional<std::string> validate_value(const KeySpec& spec, ConfigValue& value);

}  // namespace liod::config
