/// @file csv_out.cpp
/// liod-replay's streamed CSV outputs (csv_out.hpp).

#include "liod-replay/csv_out.hpp"

#include <cstdarg>
#include <utility>

namespace liod::tools {

std::expected<CsvOut, std::string> CsvOut::open(const std::filesystem::path& path,
                                                const char* header) {
  if (path.empty()) return CsvOut(nullptr, {});
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return std::unexpected(path.string() + ": cannot open for writing");
  if (std::fputs(header, f) < 0) {
    (void)std::fclose(f);
    return std::unexpected(path.string() + ": write failed");
  }
  return CsvOut(f, path);
}

CsvOut::CsvOut(std::FILE* f, std::filesystem::path path) : f_(f), path_(std::move(path)) {}

CsvOut::CsvOut(CsvOut&& o) noexcept
    : f_(std::exchange(o.f_, nullptr)), path_(std::move(o.path_)), write_failed_(o.write_failed_) {}

CsvOut::~CsvOut() {
  if (f_ != nullptr) (void)std::fclose(f_);
}

void CsvOut::line(const char* format, ...) {
  if (f_ == nullptr) return;
  std::va_list args;
  va_start(args, format);
  const int n = std::vfprintf(f_, format, args);
  va_end(args);
  if (n < 0) write_failed_ = true;
}

std::expected<void, std::string> CsvOut::close() {
  if (f_ == nullptr) return {};
  const bool closed = std::fclose(f_) == 0;
  f_ = nullptr;
  if (write_failed_ || !closed) return std::unexpected(path_.string() + ": write failed");
  return {};
}

}  // namespace liod::tools
