#pragma once
/// @file serial_transport.hpp
/// An MTi on a UART or a USB-serial adapter (FTDI, Xsens USB-serial converters, /dev/ttyUSB*),
/// through termios: raw 8 data bits, no parity, no flow control, baud rate from the options.
/// Not thread-safe.

#include <string>

#include "liod/drivers/xsens/transport.hpp"

namespace liod::drivers::xsens {

struct SerialOptions {
  std::string device_path;  ///< e.g. /dev/ttyUSB0
  int baud_rate = 115200;   ///< 9600 ... 4000000, a standard termios rate
  /// 2 stop bits as the classic MTi serial settings (drivers/FORMATS.md §5.6); also safe towards a
  /// 1-stop-bit device (the extra stop bit is idle line time, and receivers check only one).
  int stop_bits = 2;
};

class SerialTransport final : public Transport {
 public:
  explicit SerialTransport(SerialOptions options);
  ~SerialTransport() override;
  SerialTransport(const SerialTransport&) = delete;
  SerialTransport& operator=(const SerialTransport&) = delete;

  [[nodiscard]] std::expected<void, TransportError> open() override;
  void close() override;
  [[nodiscard]] bool is_open() const override { return fd_ >= 0; }
  [[nodiscard]] std::expected<std::size_t, TransportError> read(std::span<std::uint8_t> buffer,
                                                                int timeout_ms) override;
  [[nodiscard]] std::expected<void, TransportError> write(Bytes data, int timeout_ms) override;
  [[nodiscard]] std::string describe() const override;

 private:
  SerialOptions options_;
  int fd_ = -1;
};

}  // namespace liod::drivers::xsens
