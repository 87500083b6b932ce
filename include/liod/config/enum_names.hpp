#pragma once
/// @file enum_names.hpp
/// The configuration file's spellings of an enum, written once beside the enum: a table of
/// EnumName entries that `enum_names(Enum)` returns (found by argument-dependent lookup in the
/// enum's namespace). make_key (registry.hpp) takes the key's allowed values from the table and
/// parses the YAML string into the enum once, at load; the code that reads the configuration
/// compares enums, and prints them with to_string.
///
/// Declaring one:
///   enum class Clock : std::uint8_t { kHost, kSensor };
///   inline constexpr std::array<EnumName<Clock>, 2> kClockNames{
///       {{"host", Clock::kHost}, {"sensor", Clock::kSensor}}};
///   constexpr std::span<const EnumName<Clock>> enum_names(Clock) { return kClockNames; }
///
/// Thread-safety: constants and pure functions.

#include <concepts>
#include <optional>
#include <span>
#include <string_view>
#include <type_traits>

namespace liod::config {

/// One value of an enum and its text in the configuration file.
template <typename Enum>
struct EnumName {
  std::string_view text;  ///< as written in YAML and printed, e.g. "xsens_usb"
  Enum value;
};

/// An enum with a table of names: `enum_names(Enum{})` lists every value once, in the order the
/// allowed values are printed.
template <typename Enum>
concept NamedEnum = std::is_enum_v<Enum> && requires(Enum e) {
  { enum_names(e) } -> std::convertible_to<std::span<const EnumName<Enum>>>;
};

/// The text of `value`; empty for a value the table lacks (the registry reports such a default).
template <NamedEnum Enum>
constexpr std::string_view to_string(Enum value) {
  for (const EnumName<Enum>& entry : enum_names(value)) {
    if (entry.value == value) return entry.text;
  }
  return {};
}

/// The value whose text is exactly `text` (case-sensitive), or nothing.
template <NamedEnum Enum>
constexpr std::optional<Enum> from_string(std::string_view text) {
  for (const EnumName<Enum>& entry : enum_names(Enum{})) {
    if (entry.text == text) return entry.value;
  }
  return std::nullopt;
}

}  // namespace liod::config
