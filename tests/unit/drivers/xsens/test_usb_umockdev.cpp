/// @file test_usb_umockdev.cpp
/// The libusb path for real: UsbTransport + XsensDevice against a native-USB MTi described by hand
/// for umockdev (umockdev/mti.umockdev: vendor 0x2639, an interrupt-only interface 0 and a vendor
/// interface 1 with the bulk pair) and scripted by umockdev/mti.ioctl (acks to the exact start-up
/// commands, 100 MTData2 messages with one bad checksum and one split over two transfers, then an
/// URB completing with -ENODEV as after an unplug; the script then starts over, i.e. the device
/// answers like a freshly plugged-in one). Must run under
///   umockdev-run -d mti.umockdev -i /dev/bus/usb/001/002=mti.ioctl -- test_drivers_xsens_usb
/// (ctest does this); skipped when run outside umockdev.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "liod/drivers/xsens/device.hpp"
#include "liod/drivers/xsens/usb_transport.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr int kMessages = 100;
constexpr int kBadChecksumMessage = 37;

bool under_umockdev() {
  return std::getenv("UMOCKDEV_DIR") != nullptr;
}

struct Received {
  XsensImuSample sample;
  std::uint64_t session;  ///< device opens when it arrived
};

TEST(XsensUsbUmockdev, EnumeratesConfiguresStreamsSurvivesUnplugAndRecovers) {
  if (!under_umockdev()) GTEST_SKIP() << "needs umockdev-run (see the file comment)";
  UsbTransport transport;
  DeviceOptions o;
  o.session.output = imu_output_configuration(400);
  o.reopen_interval_ns = 0;
  o.read_chunk_bytes = 512;  // the IN transfer size the script expects
  StampNs now = 0;
  std::vector<Received> got;
  XsensDevice* device_ptr = nullptr;
  XsensDevice device(
      transport, o, [&] { return now += 100'000; },
      [&](const XsensImuSample& s) {
        got.push_back({s, device_ptr->counters().opens});
      });
  device_ptr = &device;

  bool saw_endpoints = false;
  UsbBulkPair endpoints;
  std::string unplug_error;
  const auto in_session = [&](std::uint64_t session) {
    std::size_t n = 0;
    for (const Received& r : got) n += r.session == session ? 1 : 0;
    return n;
  };
  for (int i = 0; i < 3000 && in_session(2) < kMessages - 1; ++i) {
    device.step();
    if (transport.is_open() && !saw_endpoints) {
      endpoints = transport.endpoints();
      saw_endpoints = true;
    }
    if (device.counters().disconnects == 1 && unplug_error.empty()) {
      unplug_error = device.last_error();
    }
  }
  // Enumeration found the bulk pair on interface 1, not the interrupt endpoint of interface 0.
  ASSERT_TRUE(saw_endpoints) << device.last_error();
  EXPECT_EQ(endpoints.interface_number, 1);
  EXPECT_EQ(endpoints.in_endpoint, 0x81);
  EXPECT_EQ(endpoints.out_endpoint, 0x02);
  EXPECT_EQ(endpoints.in_max_packet, 512);

  // Both sessions streamed every good message (the script only answers the exact commands).
  ASSERT_EQ(in_session(1), static_cast<std::size_t>(kMessages - 1)) << device.last_error();
  ASSERT_EQ(in_session(2), static_cast<std::size_t>(kMessages - 1)) << device.last_error();
  EXPECT_EQ(device.counters().opens, 2U);
  EXPECT_EQ(device.counters().disconnects, 1U);
  EXPECT_NE(unplug_error.find("LIBUSB_ERROR_NO_DEVICE"), std::string::npos) << unplug_error;
  EXPECT_NE(unplug_error.find("2639"), std::string::npos) << unplug_error;
  EXPECT_EQ(device.parser_counters().bad_checksums, 2U);  // message 37, once per session
  EXPECT_EQ(device.stream_counters().lost_packets, 2U);

  std::uint32_t first_epoch = got.front().sample.clock_epoch;
  for (const Received& r : got) {
    const XsensImuSample& s = r.sample;
    const int i = s.packet_counter;
    ASSERT_NE(i, kBadChecksumMessage);
    EXPECT_EQ(s.device_ticks, 5000 + 25 * i);
    EXPECT_EQ(s.imu.stamp_ns, s.device_ticks * kNsPerTick);
    EXPECT_NEAR(s.imu.accel_mps2.x(), 0.5, 1e-7);
    EXPECT_NEAR(s.imu.accel_mps2.y(), -0.25 + 0.001 * i, 1e-7);
    EXPECT_NEAR(s.imu.accel_mps2.z(), 9.81, 1e-6);
    EXPECT_NEAR(s.imu.gyro_radps.x(), 0.01 * i, 1e-6);
    EXPECT_NEAR(s.imu.gyro_radps.y(), 0.02, 1e-8);
    EXPECT_NEAR(s.imu.gyro_radps.z(), -0.03, 1e-8);
    EXPECT_FALSE(s.imu.saturated);
    // The re-plugged device restarts its clock: a new epoch, never mixed with the old one.
    EXPECT_EQ(s.clock_epoch, first_epoch + (r.session == 2 ? 1U : 0U));
  }
}

TEST(XsensUsbUmockdev, NoMatchingDeviceIsReportedAsNotFound) {
  if (!under_umockdev()) GTEST_SKIP() << "needs umockdev-run (see the file comment)";
  UsbOptions options;
  options.product_id = 0x0300;  // not the scripted device
  UsbTransport transport(options);
  const auto r = transport.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().kind, TransportError::Kind::kNotFound);
  EXPECT_NE(r.error().message.find("0x2639"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find("0x0300"), std::string::npos) << r.error().message;
}

}  // namespace
}  // namespace liod::drivers::xsens
