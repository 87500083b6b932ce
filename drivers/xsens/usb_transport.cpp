/// @file usb_transport.cpp
/// libusb transport for native-USB MTis (drivers/FORMATS.md §5.6: vendor 0x2639, one bulk-IN
/// and one bulk-OUT endpoint found from the descriptors).

#include "liod/drivers/xsens/usb_transport.hpp"

#include <libusb.h>

#include <cstdio>
#include <optional>

namespace liod::drivers::xsens {
namespace {

std::string hex4(std::uint16_t v) {
  char text[8];
  std::snprintf(text, sizeof(text), "%04x", v);
  return text;
}

TransportError usb_error(int code, const std::string& what) {
  TransportError e;
  e.kind = code == LIBUSB_ERROR_NO_DEVICE ? TransportError::Kind::kDisconnected
                                          : TransportError::Kind::kIo;
  e.message = what + ": " + libusb_error_name(code);
  return e;
}

/// The first interface / alternate setting with a bulk IN and a bulk OUT endpoint.
std::optional<UsbBulkPair> find_bulk_pair(const libusb_config_descriptor& config) {
  for (int i = 0; i < config.bNumInterfaces; ++i) {
    const libusb_interface& itf = config.interface[i];
    for (int a = 0; a < itf.num_altsetting; ++a) {
      const libusb_interface_descriptor& alt = itf.altsetting[a];
      UsbBulkPair pair;
      pair.interface_number = alt.bInterfaceNumber;
      pair.alt_setting = alt.bAlternateSetting;
      for (int e = 0; e < alt.bNumEndpoints; ++e) {
        const libusb_endpoint_descriptor& ep = alt.endpoint[e];
        if ((ep.bmAttributes & LIBUSB_TRANSFER_TYPE_MASK) != LIBUSB_TRANSFER_TYPE_BULK) continue;
        if ((ep.bEndpointAddress & LIBUSB_ENDPOINT_DIR_MASK) == LIBUSB_ENDPOINT_IN) {
          if (pair.in_endpoint == 0) {
            pair.in_endpoint = ep.bEndpointAddress;
            pair.in_max_packet = ep.wMaxPacketSize;
          }
        } else if (pair.out_endpoint == 0) {
          pair.out_endpoint = ep.bEndpointAddress;
        }
      }
      if (pair.in_endpoint != 0 && pair.out_endpoint != 0) return pair;
    }
  }
  return std::nullopt;
}

}  // namespace

UsbTransport::UsbTransport(UsbOptions options) : options_(options) {}

UsbTransport::~UsbTransport() {
  close();
  if (context_ != nullptr) libusb_exit(context_);
}

std::string UsbTransport::describe() const {
  std::string text = "usb " + hex4(options_.vendor_id) + ":" +
                     (options_.product_id != 0 ? hex4(options_.product_id) : "*");
  if (bus_ >= 0) text += " bus " + std::to_string(bus_) + " addr " + std::to_string(address_);
  return text;
}

std::expected<void, TransportError> UsbTransport::open() {
  close();
  if (context_ == nullptr) {
    const int r = libusb_init(&context_);
    if (r != 0) {
      context_ = nullptr;
      return std::unexpected(usb_error(r, "libusb_init"));
    }
  }
  libusb_device** list = nullptr;
  const ssize_t count = libusb_get_device_list(context_, &list);
  if (count < 0) {
    return std::unexpected(usb_error(static_cast<int>(count), "libusb_get_device_list"));
  }
  std::string skipped;
  std::expected<void, TransportError> result = std::unexpected(TransportError{
      TransportError::Kind::kNotFound,
      "no USB device with vendor id 0x" + hex4(options_.vendor_id) +
          (options_.product_id != 0 ? " and product id 0x" + hex4(options_.product_id)
                                    : std::string()) +
          " found"});
  for (ssize_t i = 0; i < count && handle_ == nullptr; ++i) {
    libusb_device* dev = list[i];
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(dev, &desc) != 0) continue;
    if (desc.idVendor != options_.vendor_id) continue;
    if (options_.product_id != 0 && desc.idProduct != options_.product_id) continue;
    const int bus = libusb_get_bus_number(dev);
    const int address = libusb_get_device_address(dev);
    if (options_.bus >= 0 && bus != options_.bus) continue;
    if (options_.address >= 0 && address != options_.address) continue;

    libusb_config_descriptor* config = nullptr;
    if (libusb_get_active_config_descriptor(dev, &config) != 0 &&
        libusb_get_config_descriptor(dev, 0, &config) != 0) {
      continue;
    }
    const std::optional<UsbBulkPair> pair = find_bulk_pair(*config);
    libusb_free_config_descriptor(config);
    const std::string where = "usb " + hex4(desc.idVendor) + ":" + hex4(desc.idProduct) + " bus " +
                              std::to_string(bus) + " addr " + std::to_string(address);
    if (!pair.has_value()) {
      result = std::unexpected(TransportError{TransportError::Kind::kNotFound,
                                              where + " has no interface with a bulk IN and "
                                                      "a bulk OUT endpoint"});
      continue;
    }
    libusb_device_handle* handle = nullptr;
    int r = libusb_open(dev, &handle);
    if (r != 0) {
      result = std::unexpected(usb_error(r, "libusb_open " + where));
      continue;
    }
    if (libusb_kernel_driver_active(handle, pair->interface_number) == 1) {
      r = libusb_detach_kernel_driver(handle, pair->interface_number);
      if (r != 0 && r != LIBUSB_ERROR_NOT_FOUND) {
        result = std::unexpected(usb_error(r, "detaching the kernel driver of " + where));
        libusb_close(handle);
        continue;
      }
    }
    r = libusb_claim_interface(handle, pair->interface_number);
    if (r == 0 && pair->alt_setting != 0) {
      r = libusb_set_interface_alt_setting(handle, pair->interface_number, pair->alt_setting);
    }
    if (r != 0) {
      result = std::unexpected(usb_error(
          r, "claiming interface " + std::to_string(pair->interface_number) + " of " + where));
      libusb_close(handle);
      continue;
    }
    handle_ = handle;
    endpoints_ = *pair;
    product_id_ = desc.idProduct;
    bus_ = bus;
    address_ = address;
    result = {};
  }
  libusb_free_device_list(list, 1);
  return result;
}

void UsbTransport::close() {
  if (handle_ != nullptr) {
    libusb_release_interface(handle_, endpoints_.interface_number);
    libusb_close(handle_);
  }
  handle_ = nullptr;
}

std::expected<std::size_t, TransportError> UsbTransport::read(std::span<std::uint8_t> buffer,
                                                              int timeout_ms) {
  if (handle_ == nullptr) {
    return std::unexpected(TransportError{TransportError::Kind::kDisconnected, "not open"});
  }
  int actual = 0;
  const int r = libusb_bulk_transfer(handle_, endpoints_.in_endpoint, buffer.data(),
                                     static_cast<int>(buffer.size()), &actual,
                                     static_cast<unsigned>(timeout_ms < 0 ? 0 : timeout_ms));
  if (r == 0 || r == LIBUSB_ERROR_TIMEOUT) return static_cast<std::size_t>(actual);
  if (r == LIBUSB_ERROR_PIPE) libusb_clear_halt(handle_, endpoints_.in_endpoint);
  return std::unexpected(usb_error(r, "bulk IN on endpoint 0x" + hex4(endpoints_.in_endpoint)));
}

std::expected<void, TransportError> UsbTransport::write(Bytes data, int timeout_ms) {
  if (handle_ == nullptr) {
    return std::unexpected(TransportError{TransportError::Kind::kDisconnected, "not open"});
  }
  while (!data.empty()) {
    int actual = 0;
    // libusb takes a non-const buffer; an OUT transfer does not modify it.
    auto* bytes = const_cast<unsigned char*>(data.data());
    const int r =
        libusb_bulk_transfer(handle_, endpoints_.out_endpoint, bytes, static_cast<int>(data.size()),
                             &actual, static_cast<unsigned>(timeout_ms < 0 ? 0 : timeout_ms));
    if (r != 0) {
      return std::unexpected(
          usb_error(r, "bulk OUT on endpoint 0x" + hex4(endpoints_.out_endpoint)));
    }
    if (actual <= 0) {
      return std::unexpected(TransportError{
          TransportError::Kind::kIo,
          "bulk OUT on endpoint 0x" + hex4(endpoints_.out_endpoint) + " moved no bytes"});
    }
    data = data.subspan(static_cast<std::size_t>(actual));
  }
  return {};
}

}  // namespace liod::drivers::xsens
