#pragma once
/// @file usb_transport.hpp
/// An MTi on native USB (MTi-100/300/G-710 class) through libusb: enumerate devices of vendor
/// 0x2639 (Xsens), pick the first interface / alternate setting that has a bulk IN and a bulk OUT
/// endpoint (addresses discovered from the descriptors, not hard-coded), claim it, and move the
/// Xbus bytes over those bulk pipes (drivers/FORMATS.md §5.6). A transfer failing with
/// LIBUSB_ERROR_NO_DEVICE (unplug) is reported as TransportError::kDisconnected; open() enumerates
/// afresh every time, so the device loop re-opens the device once it is plugged in again.
/// Not thread-safe; the libusb context is owned by the transport.

#include <cstdint>
#include <string>

#include "liod/drivers/xsens/transport.hpp"

struct libusb_context;
struct libusb_device_handle;

namespace liod::drivers::xsens {

inline constexpr std::uint16_t kXsensUsbVendorId = 0x2639;

struct UsbOptions {
  std::uint16_t vendor_id = kXsensUsbVendorId;
  std::uint16_t product_id = 0;  ///< 0 = any product of the vendor
  int bus = -1;                  ///< -1 = any bus
  int address = -1;              ///< -1 = any device address
};

/// Endpoints found in a configuration descriptor.
struct UsbBulkPair {
  int interface_number = -1;
  int alt_setting = 0;
  std::uint8_t in_endpoint = 0;  ///< with the direction bit (0x80)
  std::uint8_t out_endpoint = 0;
  std::uint16_t in_max_packet = 0;
};

class UsbTransport final : public Transport {
 public:
  explicit UsbTransport(UsbOptions options = {});
  ~UsbTransport() override;
  UsbTransport(const UsbTransport&) = delete;
  UsbTransport& operator=(const UsbTransport&) = delete;

  [[nodiscard]] std::expected<void, TransportError> open() override;
  void close() override;
  [[nodiscard]] bool is_open() const override { return handle_ != nullptr; }
  /// One bulk IN transfer of buffer.size() bytes (use a multiple of the endpoint's packet size).
  [[nodiscard]] std::expected<std::size_t, TransportError> read(std::span<std::uint8_t> buffer,
                                                                int timeout_ms) override;
  [[nodiscard]] std::expected<void, TransportError> write(Bytes data, int timeout_ms) override;
  [[nodiscard]] std::string describe() const override;

  /// The endpoints in use (valid while open).
  [[nodiscard]] const UsbBulkPair& endpoints() const { return endpoints_; }

 private:
  UsbOptions options_;
  libusb_context* context_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  UsbBulkPair endpoints_;
  std::uint16_t product_id_ = 0;
  int bus_ = -1;
  int address_ = -1;
};

}  // namespace liod::drivers::xsens
