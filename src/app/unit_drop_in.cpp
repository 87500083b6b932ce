#include "unit_drop_in.hpp"

namespace liod::app {

namespace {

/// The lines for the IMU source's device, if it has one.
std::string imu_device_lines(const config::ImuInputConfig& imu) {
  switch (imu.source) {
    case config::ImuSource::kXsensSerial:
      // The node itself (a /dev/serial/by-id/... link is bound as the node it names).
      return "# imu.source: xsens_serial on imu.device\nBindPaths=" + imu.device +
             "\nDeviceAllow=" + imu.device + " rw\n";
    case config::ImuSource::kXsensUsb:
      // libusb opens /dev/bus/usb/BUS/ADDR, and the address changes on every re-plug: the USB
      // device nodes, not one of them.
      return "# imu.source: xsens_usb (libusb: the USB device nodes; the address changes on "
             "re-plug)\nBindPaths=/dev/bus/usb\nDeviceAllow=char-usb_device rw\n";
    case config::ImuSource::kCan:
      return "# imu.source: can on " + imu.can_interface +
             ": SocketCAN is a network interface, no device node (AF_CAN is allowed)\n";
    case config::ImuSource::kLidar:
      break;
  }
  return "# imu.source: lidar (the LiDAR's built-in IMU over UDP): no device node\n";
}

}  // namespace

std::string unit_drop_in(const config::LiodConfig& cfg, const std::string& config_path) {
  std::string out =
      "# liod.service drop-in for " + config_path +
      ", written by `liod --print-unit-drop-in`.\n"
      "# Install: liod --print-unit-drop-in > /etc/systemd/system/liod.service.d/liod.conf\n"
      "#          systemctl daemon-reload; rewrite it when imu.source, imu.device or\n"
      "#          runtime.realtime_priority change.\n"
      "[Service]\n";
  out += imu_device_lines(cfg.imu);
  if (cfg.runtime.realtime_priority > 0) {
    out += "# runtime.realtime_priority: " + std::to_string(cfg.runtime.realtime_priority) +
           " (SCHED_FIFO)\nRestrictRealtime=no\n";
  } else {
    out += "# runtime.realtime_priority: 0 (normal scheduling): RestrictRealtime=yes stays\n";
  }
  return out;
}

}  // namespace liod::app
