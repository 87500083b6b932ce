#pragma once
/// @file text.hpp
/// Private helper: error-message formatting without <format> (absent from g++ 12's library).
/// fmt("a {} b {:x}", 1, 255) -> "a 1 b ff": each "{}" takes the next argument (strings,
/// string views, characters, integers); "{:x}" writes an unsigned integer in hex.

#include <charconv>
#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

namespace liod::drivers::can::text {

namespace detail {

template <typename T>
void append(std::string& out, const T& v, bool hex) {
  if constexpr (std::is_same_v<T, char>) {
    out.push_back(v);
  } else if constexpr (std::is_integral_v<T>) {
    char buf[24];
    const auto wide =
        static_cast<std::conditional_t<std::is_signed_v<T>, long long, unsigned long long>>(v);
    const auto r = std::to_chars(buf, buf + sizeof(buf), wide, hex ? 16 : 10);
    out.append(buf, r.ptr);
  } else {
    out.append(std::string_view(v));
  }
}

inline void format_to(std::string& out, std::string_view pattern) {
  out.append(pattern);
}

template <typename T, typename... Rest>
void format_to(std::string& out, std::string_view pattern, const T& first, const Rest&... rest) {
  const std::size_t open = pattern.find('{');
  if (open == std::string_view::npos) {
    out.append(pattern);
    return;
  }
  const std::size_t close = pattern.find('}', open);
  out.append(pattern.substr(0, open));
  const bool hex = pattern.substr(open, close - open + 1) == "{:x}";
  append(out, first, hex);
  format_to(out, pattern.substr(close + 1), rest...);
}

}  // namespace detail

template <typename... Args>
std::string fmt(std::string_view pattern, const Args&... args) {
  std::string out;
  detail::format_to(out, pattern, args...);
  return out;
}

}  // namespace liod::drivers::can::text
