/// @file test_usb_replug.cpp
/// Hot-unplug and re-plug under umockdev with the device really leaving and re-entering the mocked
/// sysfs/devfs: the test drives a UMockdevTestbed itself (libumockdev, run under
/// umockdev-wrapper): add the MTi of umockdev/mti.umockdev with its URB script, stream until the
/// scripted -ENODEV, remove the device (uevent "remove") so that re-opening fails with "not found"
/// while it is away, add it again (uevent "add") and check the same driver object re-opens it,
/// re-configures it and streams again, without restarting anything. Skipped outside umockdev.

#include <gtest/gtest.h>
#include <umockdev.h>

#include <cstdlib>
#include <string>

#include "liod/drivers/xsens/device.hpp"
#include "liod/drivers/xsens/usb_transport.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr std::size_t kGoodMessages = 99;  // 100 scripted, one with a wrong checksum
const char* const kSysPath = "/sys/devices/pci0000:00/0000:00:14.0/usb1/1-1";
const char* const kDevNode = "/dev/bus/usb/001/002";

/// Adds the scripted MTi to the testbed; "" on success, else the reason. umockdev 0.17 keeps a
/// device node's ioctl handler across remove_device (loading the script again only warns that
/// the socket is taken), so the script is loaded at the first plug-in only and simply continues,
/// wrapping around to the start-up exchange like a freshly plugged-in device.
std::string plug_in(UMockdevTestbed* testbed, bool load_script) {
  GError* error = nullptr;
  const std::string dir = XSENS_UMOCKDEV_DIR;
  if (!umockdev_testbed_add_from_file(testbed, (dir + "/mti.umockdev").c_str(), &error)) {
    std::string why = error != nullptr ? error->message : "add_from_file failed";
    g_clear_error(&error);
    return why;
  }
  if (load_script &&
      !umockdev_testbed_load_ioctl(testbed, kDevNode, (dir + "/mti.ioctl").c_str(), &error)) {
    std::string why = error != nullptr ? error->message : "load_ioctl failed";
    g_clear_error(&error);
    return why;
  }
  umockdev_testbed_uevent(testbed, kSysPath, "add");
  return {};
}

TEST(XsensUsbReplug, DeviceLeavesAndComesBackWithoutRestartingTheDriver) {
  const char* preload = std::getenv("LD_PRELOAD");
  if (preload == nullptr || std::string(preload).find("umockdev-preload") == std::string::npos) {
    GTEST_SKIP() << "needs umockdev-wrapper";
  }
  UMockdevTestbed* testbed = umockdev_testbed_new();
  ASSERT_NE(testbed, nullptr);
  ASSERT_EQ(plug_in(testbed, true), "");

  UsbTransport transport;
  DeviceOptions o;
  o.session.output = imu_output_configuration(400);
  o.reopen_interval_ns = 0;
  o.read_chunk_bytes = 512;
  StampNs now = 0;
  std::size_t samples = 0;
  XsensDevice device(
      transport, o, [&] { return now += 100'000; }, [&](const XsensImuSample&) { ++samples; });

  // Plugged in: configured and streaming until the unplug URB.
  for (int i = 0; i < 1000 && device.counters().disconnects == 0; ++i) device.step();
  ASSERT_EQ(device.counters().disconnects, 1U) << device.last_error();
  EXPECT_EQ(samples, kGoodMessages);
  EXPECT_EQ(device.state(), DeviceState::kClosed);

  // Gone from sysfs and /dev: re-opening fails, is counted, and keeps being retried.
  umockdev_testbed_uevent(testbed, kSysPath, "remove");
  umockdev_testbed_remove_device(testbed, kSysPath);
  const std::uint64_t failures_before = device.counters().open_failures;
  for (int i = 0; i < 5; ++i) device.step();
  EXPECT_GE(device.counters().open_failures, failures_before + 5) << device.last_error();
  EXPECT_EQ(device.counters().opens, 1U);
  EXPECT_EQ(device.state(), DeviceState::kClosed);
  const std::string away_error = device.last_error();

  // Plugged in again: the same driver object finds, configures and streams it.
  ASSERT_EQ(plug_in(testbed, false), "");
  for (int i = 0; i < 1000 && samples < 2 * kGoodMessages; ++i) device.step();
  EXPECT_EQ(device.counters().opens, 2U) << device.last_error();
  EXPECT_EQ(samples, 2 * kGoodMessages) << device.last_error();
  EXPECT_EQ(device.state(), DeviceState::kMeasuring);
  // libusb's udev monitor saw the "remove": the device is not in its list any more.
  EXPECT_NE(away_error.find("no USB device with vendor id 0x2639 found"), std::string::npos)
      << away_error;
  // Release the device while the testbed still serves its ioctls, then drop the testbed.
  device.close();
  g_object_unref(testbed);
}

}  // namespace
}  // namespace liod::drivers::xsens
