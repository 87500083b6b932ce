/// @file serial_transport.cpp
/// termios serial port for the MTi (drivers/FORMATS.md §5.6).

#include "liod/drivers/xsens/serial_transport.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace liod::drivers::xsens {
namespace {

bool to_speed(int baud, speed_t& out) {
  switch (baud) {
    case 9600:
      out = B9600;
      return true;
    case 19200:
      out = B19200;
      return true;
    case 38400:
      out = B38400;
      return true;
    case 57600:
      out = B57600;
      return true;
    case 115200:
      out = B115200;
      return true;
    case 230400:
      out = B230400;
      return true;
    case 460800:
      out = B460800;
      return true;
    case 921600:
      out = B921600;
      return true;
    case 1000000:
      out = B1000000;
      return true;
    case 2000000:
      out = B2000000;
      return true;
    case 3000000:
      out = B3000000;
      return true;
    case 4000000:
      out = B4000000;
      return true;
    default:
      return false;
  }
}

TransportError::Kind kind_of(int err) {
  switch (err) {
    case ENOENT:
    case ENODEV:
    case ENXIO:
      return TransportError::Kind::kNotFound;
    case EIO:
    case EPIPE:
      return TransportError::Kind::kDisconnected;
    default:
      return TransportError::Kind::kIo;
  }
}

}  // namespace

SerialTransport::SerialTransport(SerialOptions options) : options_(std::move(options)) {}

SerialTransport::~SerialTransport() {
  close();
}

std::string SerialTransport::describe() const {
  return "serial " + options_.device_path + " @ " + std::to_string(options_.baud_rate);
}

std::expected<void, TransportError> SerialTransport::open() {
  close();
  speed_t speed = B0;
  if (!to_speed(options_.baud_rate, speed)) {
    return std::unexpected(TransportError{TransportError::Kind::kIo,
                                          "serial baud_rate " + std::to_string(options_.baud_rate) +
                                              " for " + options_.device_path +
                                              " is not a standard rate (9600 ... 4000000)"});
  }
  if (options_.stop_bits != 1 && options_.stop_bits != 2) {
    return std::unexpected(TransportError{
        TransportError::Kind::kIo,
        "serial stop_bits " + std::to_string(options_.stop_bits) + " must be 1 or 2"});
  }
  const int fd = ::open(options_.device_path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int err = errno;
    return std::unexpected(TransportError{
        kind_of(err), "cannot open " + options_.device_path + ": " + std::strerror(err)});
  }
  termios tio{};
  if (::tcgetattr(fd, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    return std::unexpected(TransportError{
        TransportError::Kind::kIo,
        "tcgetattr on " + options_.device_path + " failed (not a tty?): " + std::strerror(err)});
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS | PARENB);
  if (options_.stop_bits == 2) {
    tio.c_cflag |= CSTOPB;
  } else {
    tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB);
  }
  tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, speed);
  ::cfsetospeed(&tio, speed);
  if (::tcsetattr(fd, TCSANOW, &tio) != 0) {
    const int err = errno;
    ::close(fd);
    return std::unexpected(
        TransportError{TransportError::Kind::kIo,
                       "tcsetattr on " + options_.device_path + " failed: " + std::strerror(err)});
  }
  ::tcflush(fd, TCIOFLUSH);
  fd_ = fd;
  return {};
}

void SerialTransport::close() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

std::expected<std::size_t, TransportError> SerialTransport::read(std::span<std::uint8_t> buffer,
                                                                 int timeout_ms) {
  if (fd_ < 0) {
    return std::unexpected(
        TransportError{TransportError::Kind::kDisconnected, options_.device_path + " is closed"});
  }
  pollfd p{fd_, POLLIN, 0};
  const int r = ::poll(&p, 1, timeout_ms);
  if (r < 0) {
    if (errno == EINTR) return 0;
    const int err = errno;
    return std::unexpected(TransportError{
        TransportError::Kind::kIo, "poll on " + options_.device_path + ": " + std::strerror(err)});
  }
  if (r == 0) return 0;
  const ssize_t n = ::read(fd_, buffer.data(), buffer.size());
  if (n > 0) return static_cast<std::size_t>(n);
  if (n < 0 && (errno == EAGAIN || errno == EINTR)) return 0;
  if (n == 0 || (p.revents & (POLLHUP | POLLERR)) != 0 || errno == EIO) {
    return std::unexpected(
        TransportError{TransportError::Kind::kDisconnected, options_.device_path + " hung up"});
  }
  const int err = errno;
  return std::unexpected(
      TransportError{kind_of(err), "read on " + options_.device_path + ": " + std::strerror(err)});
}

std::expected<void, TransportError> SerialTransport::write(Bytes data, int timeout_ms) {
  if (fd_ < 0) {
    return std::unexpected(
        TransportError{TransportError::Kind::kDisconnected, options_.device_path + " is closed"});
  }
  while (!data.empty()) {
    const ssize_t n = ::write(fd_, data.data(), data.size());
    if (n > 0) {
      data = data.subspan(static_cast<std::size_t>(n));
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      const int err = errno;
      return std::unexpected(
          TransportError{err == EIO ? TransportError::Kind::kDisconnected : kind_of(err),
                         "write on " + options_.device_path + ": " + std::strerror(err)});
    }
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) {
      return std::unexpected(TransportError{
          TransportError::Kind::kIo, "write on " + options_.device_path + " timed out after " +
                                         std::to_string(timeout_ms) + " ms"});
    }
  }
  return {};
}

}  // namespace liod::drivers::xsens
