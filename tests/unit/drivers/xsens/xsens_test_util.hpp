#pragma once
/// @file xsens_test_util.hpp
/// Helpers of the Xsens tests: reading the real captures (../shared/data/real/xsens-mti) in place.

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

namespace liod::drivers::xsens::test {

inline std::filesystem::path xsens_capture_dir() {
  return std::filesystem::path(LIOD_REAL_DATA_DIR) / "xsens-mti" / "xbus_messages";
}

/// The bytes of a capture file; empty when the file is absent.
inline std::vector<std::uint8_t> read_capture(const std::string& name) {
  std::ifstream in(xsens_capture_dir() / name, std::ios::binary);
  if (!in) return {};
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

}  // namespace liod::drivers::xsens::test

/// Skips the test when a capture is absent.
#define LIOD_XSENS_CAPTURE(var, name)                                                     \
  const std::vector<std::uint8_t> var = ::liod::drivers::xsens::test::read_capture(name); \
  if (var.empty()) GTEST_SKIP() << "capture " << name << " not found under " LIOD_REAL_DATA_DIR
