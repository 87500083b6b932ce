#pragma once
/// @file candump.hpp
/// can-utils `candump -l` log files: one frame per line,
/// "(<seconds>.<fraction>) <interface> <frame>", where <frame> is "<3 hex digits>#<data>" for a
/// standard identifier, "<8 hex digits>#<data>" for an extended one (error frames: 8 digits with
/// the CAN_ERR_FLAG bit 0x20000000 set), "<id>#R" (optionally followed by the length digit) for
/// remote frames, and <data> two hex digits per byte. CAN FD lines ("<id>##<flags><data>") are
/// reported as unsupported. The writer produces microsecond stamps as candump does.
///
/// Thread-safety: readers and writers are single-threaded objects; the line functions are pure.

#include <cstdint>
#include <expected>
#include <fstream>
#include <memory>
#include <string>
#include <string_view>

#include "liod/drivers/can/can_frame.hpp"

namespace liod::drivers::can {

/// Parses one log line into `frame` (stamp in ns, exact for up to 9 fraction digits) and
/// `interface` (a view into `line`). An error says what is wrong and where in the line.
std::expected<void, std::string> parse_candump_line(std::string_view line, CanFrame& frame,
                                                    std::string_view& interface);

/// Appends the log line of `frame` (without newline) to `out`; the stamp is truncated to
/// microseconds (negative stamps are written as 0).
void append_candump_line(const CanFrame& frame, std::string_view interface, std::string& out);

/// One frame of a log.
struct CandumpRecord {
  CanFrame frame;
  std::string_view interface;  ///< valid until the reader's next call to next()
  std::uint64_t line = 0;      ///< 1-based line number
};

struct CandumpCounters {
  std::uint64_t lines = 0;  ///< lines read, blank ones included
  std::uint64_t frames = 0;
  std::uint64_t bad_lines = 0;
};

/// Reads a log file frame by frame.
class CandumpReader {
 public:
  /// Opens `path`; an error names the path.
  [[nodiscard]] static std::expected<CandumpReader, std::string> open(const std::string& path);

  /// The next frame: true with `out` filled, false at the end of the file, or an error
  /// "<path>:<line>: <what>" for a malformed line (reading can continue with the next call).
  /// Blank lines are skipped.
  std::expected<bool, std::string> next(CandumpRecord& out);

  [[nodiscard]] const CandumpCounters& counters() const { return counters_; }

 private:
  CandumpReader(std::string path, std::unique_ptr<std::ifstream> in)
      : path_(std::move(path)), in_(std::move(in)) {}

  std::string path_;
  std::unique_ptr<std::ifstream> in_;
  std::string line_;
  CandumpCounters counters_;
};

/// Writes a log file.
class CandumpWriter {
 public:
  /// Creates (truncates) `path`; an error names the path.
  [[nodiscard]] static std::expected<CandumpWriter, std::string> create(const std::string& path);

  /// Appends one line; an error names the path.
  std::expected<void, std::string> write(const CanFrame& frame, std::string_view interface);

  /// Flushes and closes; an error names the path.
  std::expected<void, std::string> close();

 private:
  CandumpWriter(std::string path, std::unique_ptr<std::ofstream> out)
      : path_(std::move(path)), out_(std::move(out)) {}

  std::string path_;
  std::unique_ptr<std::ofstream> out_;
  std::string line_;
};

}  // namespace liod::drivers::can
