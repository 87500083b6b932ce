#pragma once
/// @file csv_out.hpp
/// A streamed CSV output file of liod-replay (--calibration, --health): opened with its header,
/// written a line at a time (constant memory), closed with the first write error reported.

#include <cstdio>
#include <expected>
#include <filesystem>
#include <string>

namespace liod::tools {

class CsvOut {
 public:
  /// `path` empty: a disabled output (line() does nothing). Errors name the file.
  static std::expected<CsvOut, std::string> open(const std::filesystem::path& path,
                                                 const char* header);
  CsvOut(CsvOut&& o) noexcept;
  CsvOut& operator=(CsvOut&&) = delete;
  CsvOut(const CsvOut&) = delete;
  CsvOut& operator=(const CsvOut&) = delete;
  ~CsvOut();

  bool enabled() const { return f_ != nullptr; }
  /// One line, printf-style (the format ends with "\n"); a failed write is remembered for close().
  [[gnu::format(printf, 2, 3)]] void line(const char* format, ...);
  /// Closes the file; the error names it when a write or the close failed.
  std::expected<void, std::string> close();

 private:
  CsvOut(std::FILE* f, std::filesystem::path path);

  std::FILE* f_ = nullptr;
  std::filesystem::path path_;
  bool write_failed_ = false;
};

}  // namespace liod::tools
