/// @file test_device.cpp
/// The device loop with an in-memory transport and a fake clock: acknowledgement time-outs through
/// the loop give the named error and a re-open after the interval; open failures are retried at
/// the interval; a transport error mid-stream closes, re-opens and re-configures.

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <string>
#include <vector>

#include "liod/drivers/xsens/device.hpp"
#include "simulated_mti.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr StampNs kMs = 1'000'000;

/// A scripted MTi behind an in-memory pipe: replies to the commands it receives.
class FakeMti final : public Transport {
 public:
  int open_failures_left = 0;
  bool ack_output_configuration = true;
  int messages_per_session = 20;
  bool disconnect_after_stream = false;
  int opens = 0;
  std::vector<std::uint8_t> written_mids;

  std::expected<void, TransportError> open() override {
    if (open_failures_left > 0) {
      --open_failures_left;
      return std::unexpected(TransportError{TransportError::Kind::kNotFound, "fake: not plugged"});
    }
    ++opens;
    open_ = true;
    inbound_.clear();
    return {};
  }
  void close() override { open_ = false; }
  bool is_open() const override { return open_; }
  std::expected<std::size_t, TransportError> read(std::span<std::uint8_t> buffer,
                                                  int /*timeout_ms*/) override {
    if (inbound_.empty()) {
      if (pending_disconnect_) {
        pending_disconnect_ = false;
        return std::unexpected(TransportError{TransportError::Kind::kDisconnected, "fake: gone"});
      }
      return 0;
    }
    std::size_t n = 0;
    while (n < buffer.size() && !inbound_.empty()) {
      buffer[n++] = inbound_.front();
      inbound_.pop_front();
    }
    return n;
  }
  std::expected<void, TransportError> write(Bytes data, int /*timeout_ms*/) override {
    XbusParser parser;
    parser.parse(data, [&](const Frame& f) {
      written_mids.push_back(f.message_id);
      switch (static_cast<MessageId>(f.message_id)) {
        case MessageId::kGoToConfig:
          push(test::reply(MessageId::kGoToConfigAck));
          break;
        case MessageId::kSetOutputConfiguration:
          if (ack_output_configuration)
            push(test::reply(MessageId::kOutputConfiguration, f.payload));
          break;
        case MessageId::kGoToMeasurement:
          push(test::reply(MessageId::kGoToMeasurementAck));
          push(test::simulated_stream(0, messages_per_session, test::StreamFaults{-1, -1, -1, -1}));
          pending_disconnect_ = disconnect_after_stream;
          break;
        default:
          break;
      }
    });
    return {};
  }
  std::string describe() const override { return "fake mti"; }

 private:
  void push(const std::vector<std::uint8_t>& bytes) {
    inbound_.insert(inbound_.end(), bytes.begin(), bytes.end());
  }
  bool open_ = false;
  bool pending_disconnect_ = false;
  std::deque<std::uint8_t> inbound_;
};

DeviceOptions options() {
  DeviceOptions o;
  o.session.output = imu_output_configuration(400);
  o.session.ack_timeout_ns = 500 * kMs;
  o.session.max_attempts = 3;
  o.reopen_interval_ns = 1000 * kMs;
  return o;
}

TEST(XsensDevice, AckTimeoutGivesTheNamedErrorAndReopensAfterTheInterval) {
  FakeMti mti;
  mti.ack_output_configuration = false;
  StampNs now = 0;
  std::size_t samples = 0;
  XsensDevice device(
      mti, options(), [&] { return now += 10 * kMs; }, [&](const XsensImuSample&) { ++samples; });
  for (int i = 0; i < 200 && device.counters().startup_failures == 0; ++i) device.step();
  ASSERT_EQ(device.counters().startup_failures, 1U);
  EXPECT_EQ(device.last_error(),
            "fake mti: no ack to SetOutputConfiguration within 500 ms (3 attempts)");
  EXPECT_EQ(device.state(), DeviceState::kClosed);
  // GoToConfig once, SetOutputConfiguration three times.
  EXPECT_EQ(mti.written_mids, (std::vector<std::uint8_t>{0x30, 0xC0, 0xC0, 0xC0}));
  const StampNs failed_at = now;
  EXPECT_LE(device.next_open_ns() - failed_at, 1000 * kMs);
  // Not re-opened before the interval, re-opened after it.
  while (now < device.next_open_ns() - 20 * kMs) device.step();
  EXPECT_EQ(mti.opens, 1);
  mti.ack_output_configuration = true;
  for (int i = 0; i < 200 && samples < 20; ++i) device.step();
  EXPECT_EQ(mti.opens, 2);
  EXPECT_EQ(samples, 20U);
  EXPECT_EQ(device.state(), DeviceState::kMeasuring);
}

TEST(XsensDevice, OpenFailuresAreRetriedAtTheInterval) {
  FakeMti mti;
  mti.open_failures_left = 3;
  StampNs now = 0;
  XsensDevice device(
      mti, options(), [&] { return now += 10 * kMs; }, [](const XsensImuSample&) {});
  std::vector<StampNs> attempts;
  std::uint64_t failures = 0;
  for (int i = 0; i < 1000 && mti.opens == 0; ++i) {
    device.step();
    if (device.counters().open_failures != failures) {
      failures = device.counters().open_failures;
      attempts.push_back(now);
    }
  }
  EXPECT_EQ(failures, 3U);
  EXPECT_EQ(mti.opens, 1);
  ASSERT_EQ(attempts.size(), 3U);
  EXPECT_GE(attempts[1] - attempts[0], 1000 * kMs);
  EXPECT_GE(attempts[2] - attempts[1], 1000 * kMs);
  EXPECT_EQ(device.counters().opens, 1U);
}

TEST(XsensDevice, DisconnectMidStreamReconfiguresOnReopen) {
  FakeMti mti;
  mti.disconnect_after_stream = true;
  DeviceOptions o = options();
  o.reopen_interval_ns = 0;
  StampNs now = 0;
  std::vector<XsensImuSample> got;
  XsensDevice device(
      mti, o, [&] { return now += kMs; }, [&](const XsensImuSample& s) { got.push_back(s); });
  for (int i = 0; i < 500 && device.counters().disconnects < 2; ++i) device.step();
  EXPECT_EQ(device.counters().disconnects, 2U);
  EXPECT_GE(mti.opens, 2);
  ASSERT_EQ(got.size(), 40U);
  EXPECT_EQ(got[19].packet_counter, 19);
  EXPECT_EQ(got[20].packet_counter, 0);
  // The second session's samples are a new clock epoch: never placed on the old timeline.
  EXPECT_EQ(got[20].clock_epoch, got[19].clock_epoch + 1);
  EXPECT_EQ(device.stream_counters().non_monotonic, 0U);
  // Each session sent the full start-up again.
  EXPECT_EQ(std::count(mti.written_mids.begin(), mti.written_mids.end(), 0x30), mti.opens);
}

}  // namespace
}  // namespace liod::drivers::xsens
