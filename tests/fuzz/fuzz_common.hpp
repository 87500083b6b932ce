#pragma once
/// @file fuzz_common.hpp
/// Helpers shared by the libFuzzer targets: the record framing of multi-packet inputs, the data
/// directory with the calibration / metadata files the targets load at start-up, and checks of
/// documented invariants (a failed check aborts, which libFuzzer reports as a crash).

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <span>
#include <string>
#include <string_view>

namespace liod::fuzz {

using Bytes = std::span<const std::uint8_t>;

/// A multi-packet input: records [u16 little-endian length][length bytes]; a length past the end
/// of the input takes the rest (so every byte string is a valid input). The seed builder writes
/// real datagrams in this framing.
class Records {
 public:
  explicit Records(Bytes data) : data_(data) {}

  /// The next record; false at the end of the input.
  bool next(Bytes& out) {
    if (data_.size() < 2) return false;
    const std::size_t length = std::size_t{data_[0]} | (std::size_t{data_[1]} << 8U);
    data_ = data_.subspan(2);
    const std::size_t n = length < data_.size() ? length : data_.size();
    out = data_.first(n);
    data_ = data_.subspan(n);
    return true;
  }

 private:
  Bytes data_;
};

/// Where the real captures are: $LIOD_FUZZ_DATA_DIR, else the directory configured at build time.
inline std::string data_dir() {
  if (const char* env = std::getenv("LIOD_FUZZ_DATA_DIR"); env != nullptr && *env != '\0') {
    return env;
  }
  return LIOD_REAL_DATA_DIR;
}

/// The whole file `data_dir()/relative`; aborts naming the file when it cannot be read (the
/// targets need these files to set up their decoders).
inline std::string read_data_file(std::string_view relative) {
  const std::string path = data_dir() + "/" + std::string(relative);
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    std::fprintf(stderr, "fuzz set-up: cannot read %s (set LIOD_FUZZ_DATA_DIR)\n", path.c_str());
    std::abort();
  }
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Aborts with `what` when a documented invariant does not hold.
inline void check(bool ok, const char* what) {
  if (!ok) {
    std::fprintf(stderr, "fuzz invariant violated: %s\n", what);
    std::abort();
  }
}

/// Aborts when set-up with known-good inputs fails.
template <typename Expected>
auto setup(Expected&& result, const char* what) {
  if (!result) {
    std::fprintf(stderr, "fuzz set-up failed: %s\n", what);
    std::abort();
  }
  return std::move(*result);
}

/// The input written to this process's temporary file `<TMPDIR>/liod_fuzz_<stem>_<pid><ext>`
/// (for the readers that take a path); returns the path. Aborts when it cannot be written.
inline const std::string& write_temp_input(const char* stem, const char* ext,
                                           const std::uint8_t* data, std::size_t size) {
  static const std::string path = [&] {
    const char* dir = std::getenv("TMPDIR");
    return std::string(dir != nullptr && *dir != '\0' ? dir : "/tmp") + "/liod_fuzz_" + stem + "_" +
           std::to_string(::getpid()) + ext;
  }();
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) {
    std::perror(path.c_str());
    std::abort();
  }
  const bool written = std::fwrite(data, 1, size, f) == size;
  std::fclose(f);
  check(written, "temporary input file written");
  return path;
}

}  // namespace liod::fuzz

#include <cmath>
#include <limits>

#include "liod/types/scan.hpp"

namespace liod::fuzz {

/// The invariants of a sweep every assembler documents: finite points, end >= start, and a span
/// that the uint32 offset_ns can represent, each offset inside it.
inline void check_scan(const LidarScan& scan, const char* vendor) {
  if (scan.points.empty()) return;
  if (scan.end_ns < scan.start_ns) {
    std::fprintf(stderr, "fuzz invariant violated: %s sweep: end_ns %lld < start_ns %lld\n", vendor,
                 static_cast<long long>(scan.end_ns), static_cast<long long>(scan.start_ns));
    std::abort();
  }
  const StampNs span = scan.end_ns - scan.start_ns;
  if (span > static_cast<StampNs>(std::numeric_limits<std::uint32_t>::max())) {
    std::fprintf(
        stderr,
        "fuzz invariant violated: %s sweep: span %lld ns does not fit the uint32 offset_ns\n",
        vendor, static_cast<long long>(span));
    std::abort();
  }
  for (const LidarPoint& p : scan.points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) {
      std::fprintf(stderr, "fuzz invariant violated: %s sweep: non-finite point\n", vendor);
      std::abort();
    }
    if (static_cast<StampNs>(p.offset_ns) > span) {
      std::fprintf(stderr, "fuzz invariant violated: %s sweep: offset_ns %u beyond the span %lld\n",
                   vendor, p.offset_ns, static_cast<long long>(span));
      std::abort();
    }
  }
}

}  // namespace liod::fuzz
