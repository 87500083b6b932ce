/// @file test_session.cpp
/// The start-up state machine: command order, acknowledgements, time-outs with retries, device
/// errors named, a wrong configuration echo, stale MTData2 ignored while configuring.

#include <gtest/gtest.h>

#include <vector>

#include "liod/drivers/xsens/session.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr StampNs kMs = 1'000'000;

/// A frame of the given id and payload, kept alive by the caller's buffer.
Frame frame_of(MessageId id, std::vector<std::uint8_t>& storage,
               std::vector<std::uint8_t> payload = {}) {
  storage = std::move(payload);
  return Frame{kMasterBusId, static_cast<std::uint8_t>(id), Bytes{storage}};
}

std::uint8_t sent_mid(const DeviceSession& s) {
  const Bytes out = s.pending_output();
  return out.size() >= 3 ? out[2] : 0xEE;
}

std::vector<std::uint8_t> config_payload(const OutputConfiguration& c) {
  std::vector<std::uint8_t> buffer(256);
  buffer.resize(build_set_output_configuration(c, buffer));
  // Strip PRE BID MID LEN ... CS.
  return {buffer.begin() + 4, buffer.end() - 1};
}

TEST(XsensSession, HappyPathSendsTheThreeCommandsInOrder) {
  SessionOptions o;
  o.output = imu_output_configuration(400);
  DeviceSession s(o);
  std::vector<std::uint8_t> storage;
  s.start(0);
  EXPECT_EQ(s.state(), SessionState::kGoingToConfig);
  EXPECT_EQ(sent_mid(s), 0x30);
  s.clear_output();
  // Stale measurement data before the ack is ignored.
  EXPECT_FALSE(s.on_frame(frame_of(MessageId::kMtData2, storage, {0x10, 0x20, 0x02, 0, 1}), kMs));
  EXPECT_TRUE(s.on_frame(frame_of(MessageId::kGoToConfigAck, storage), 2 * kMs) == false);
  EXPECT_EQ(s.state(), SessionState::kConfiguringOutput);
  EXPECT_EQ(sent_mid(s), 0xC0);
  // The SetOutputConfiguration payload: PacketCounter, SampleTimeFine with every packet,
  // Acceleration and RateOfTurn at 400 Hz (0x0190), StatusWord.
  const Bytes cmd = s.pending_output();
  ASSERT_EQ(cmd.size(), 5U + 5U * 4U);
  const std::vector<std::uint8_t> body(cmd.begin() + 4, cmd.end() - 1);
  EXPECT_EQ(body, (std::vector<std::uint8_t>{0x10, 0x20, 0xFF, 0xFF, 0x10, 0x60, 0xFF,
                                             0xFF, 0x40, 0x20, 0x01, 0x90, 0x80, 0x20,
                                             0x01, 0x90, 0xE0, 0x20, 0xFF, 0xFF}));
  s.clear_output();
  s.on_frame(frame_of(MessageId::kOutputConfiguration, storage, config_payload(o.output)), 3 * kMs);
  EXPECT_EQ(s.state(), SessionState::kGoingToMeasurement);
  EXPECT_EQ(sent_mid(s), 0x10);
  s.clear_output();
  s.on_frame(frame_of(MessageId::kGoToMeasurementAck, storage), 4 * kMs);
  EXPECT_TRUE(s.measuring());
  EXPECT_TRUE(s.pending_output().empty());
  EXPECT_TRUE(s.on_frame(frame_of(MessageId::kMtData2, storage, {}), 5 * kMs));
  EXPECT_EQ(s.acknowledged_output(), o.output);
  EXPECT_EQ(s.counters().sends, 3U);
  EXPECT_EQ(s.counters().ignored_frames, 1U);
}

TEST(XsensSession, TimeoutsRetryThenFailWithAClearMessage) {
  SessionOptions o;
  o.ack_timeout_ns = 500 * kMs;
  o.max_attempts = 3;
  DeviceSession s(o);
  std::vector<std::uint8_t> storage;
  s.start(0);
  s.clear_output();
  s.on_time(499 * kMs);
  EXPECT_TRUE(s.pending_output().empty());  // not yet
  s.on_frame(frame_of(MessageId::kGoToConfigAck, storage), 100 * kMs);
  s.clear_output();
  // SetOutputConfiguration sent at 100 ms: re-sent at 600 and 1100 ms, failed at 1600 ms.
  s.on_time(599 * kMs);
  EXPECT_TRUE(s.pending_output().empty());
  s.on_time(600 * kMs);
  EXPECT_EQ(sent_mid(s), 0xC0);
  s.clear_output();
  s.on_time(1100 * kMs);
  EXPECT_EQ(sent_mid(s), 0xC0);
  s.clear_output();
  s.on_time(1599 * kMs);
  EXPECT_FALSE(s.failed());
  s.on_time(1600 * kMs);
  ASSERT_TRUE(s.failed());
  EXPECT_EQ(s.error(), "no ack to SetOutputConfiguration within 500 ms (3 attempts)");
  EXPECT_EQ(s.counters().retries, 2U);
  EXPECT_EQ(s.counters().timeouts, 3U);
  // A restart begins again with GoToConfig.
  s.start(2000 * kMs);
  EXPECT_EQ(s.state(), SessionState::kGoingToConfig);
  EXPECT_TRUE(s.error().empty());
}

TEST(XsensSession, DeviceErrorIsNamed) {
  DeviceSession s;
  std::vector<std::uint8_t> storage;
  s.start(0);
  s.on_frame(frame_of(MessageId::kGoToConfigAck, storage), 1);
  s.on_frame(frame_of(MessageId::kError, storage, {33}), 2);
  ASSERT_TRUE(s.failed());
  EXPECT_NE(s.error().find("0x21"), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("InvalidParameter"), std::string::npos) << s.error();
  EXPECT_NE(s.error().find("SetOutputConfiguration"), std::string::npos) << s.error();
  ASSERT_TRUE(s.last_device_error().has_value());
  EXPECT_EQ(s.last_device_error()->code, 33);
}

TEST(XsensSession, WrongEchoFails) {
  DeviceSession s;
  std::vector<std::uint8_t> storage;
  s.start(0);
  s.on_frame(frame_of(MessageId::kGoToConfigAck, storage), 1);
  // The device kept only PacketCounter and SampleTimeFine (like the real capture's ack).
  s.on_frame(frame_of(MessageId::kOutputConfiguration, storage,
                      {0x10, 0x20, 0xFF, 0xFF, 0x10, 0x60, 0xFF, 0xFF}),
             2);
  ASSERT_TRUE(s.failed());
  EXPECT_NE(s.error().find("differing"), std::string::npos) << s.error();
}

}  // namespace
}  // namespace liod::drivers::xsens
