#pragma once
/// @file transport.hpp
/// The byte pipe to an MTi (serial port, USB bulk endpoints, or a test double). Implementations
/// are used by one thread at a time.

#include <cstddef>
#include <cstdint>
#include <expected>
#include <span>
#include <string>

#include "liod/drivers/bytes.hpp"

namespace liod::drivers::xsens {

struct TransportError {
  enum class Kind : std::uint8_t {
    kNotFound,      ///< no such device (yet): keep trying to open
    kDisconnected,  ///< the device went away (unplug, hang-up)
    kIo,            ///< any other failure
  };
  Kind kind = Kind::kIo;
  std::string message;  ///< names the device and the failing call
};

class Transport {
 public:
  virtual ~Transport() = default;
  [[nodiscard]] virtual std::expected<void, TransportError> open() = 0;
  virtual void close() = 0;
  [[nodiscard]] virtual bool is_open() const = 0;
  /// Waits up to `timeout_ms` for bytes; returns the bytes read (0 on time-out).
  [[nodiscard]] virtual std::expected<std::size_t, TransportError> read(
      std::span<std::uint8_t> buffer, int timeout_ms) = 0;
  /// Writes all of `data` within `timeout_ms`.
  [[nodiscard]] virtual std::expected<void, TransportError> write(Bytes data, int timeout_ms) = 0;
  /// "serial /dev/ttyUSB0 @ 115200", "usb 2639:0017 bus 1 addr 2", ...
  [[nodiscard]] virtual std::string describe() const = 0;
};

}  // namespace liod::drivers::xsens
