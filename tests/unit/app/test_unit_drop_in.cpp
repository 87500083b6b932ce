// `liod --print-unit-drop-in`: the drop-in names exactly the device the configuration opens and
// allows SCHED_FIFO only when runtime.realtime_priority asks for it.
#include <gtest/gtest.h>

#include <string>

#include "unit_drop_in.hpp"

namespace {

using liod::config::ImuSource;
using liod::config::LiodConfig;

bool has(const std::string& text, const std::string& what) {
  return text.find(what) != std::string::npos;
}

TEST(UnitDropIn, SerialImuBindsAndAllowsExactlyItsDevice) {
  LiodConfig cfg;
  cfg.imu.source = ImuSource::kXsensSerial;
  cfg.imu.device = "/dev/serial/by-id/usb-Xsens_MTi-630-if00";
  const std::string d = liod::app::unit_drop_in(cfg, "/etc/liod/liod.yaml");
  EXPECT_TRUE(has(d, "[Service]\n")) << d;
  EXPECT_TRUE(has(d, "\nBindPaths=/dev/serial/by-id/usb-Xsens_MTi-630-if00\n")) << d;
  EXPECT_TRUE(has(d, "\nDeviceAllow=/dev/serial/by-id/usb-Xsens_MTi-630-if00 rw\n")) << d;
  EXPECT_FALSE(has(d, "usb_device")) << d;
  EXPECT_FALSE(has(d, "\nRestrictRealtime=")) << d;
  EXPECT_TRUE(has(d, "/etc/liod/liod.yaml")) << d;
}

TEST(UnitDropIn, UsbImuAllowsTheUsbDeviceNodes) {
  LiodConfig cfg;
  cfg.imu.source = ImuSource::kXsensUsb;
  const std::string d = liod::app::unit_drop_in(cfg, "c.yaml");
  EXPECT_TRUE(has(d, "\nBindPaths=/dev/bus/usb\n")) << d;
  EXPECT_TRUE(has(d, "\nDeviceAllow=char-usb_device rw\n")) << d;
  EXPECT_FALSE(has(d, "ttyUSB")) << d;
}

TEST(UnitDropIn, LidarAndCanImusNeedNoDeviceNode) {
  for (const ImuSource source : {ImuSource::kLidar, ImuSource::kCan}) {
    LiodConfig cfg;
    cfg.imu.source = source;
    const std::string d = liod::app::unit_drop_in(cfg, "c.yaml");
    EXPECT_FALSE(has(d, "\nBindPaths=")) << d;
    EXPECT_FALSE(has(d, "\nDeviceAllow=")) << d;
  }
}

TEST(UnitDropIn, RealtimePriorityLiftsRestrictRealtime) {
  LiodConfig cfg;
  cfg.runtime.realtime_priority = 10;
  const std::string d = liod::app::unit_drop_in(cfg, "c.yaml");
  EXPECT_TRUE(has(d, "\nRestrictRealtime=no\n")) << d;
}

}  // namespace
