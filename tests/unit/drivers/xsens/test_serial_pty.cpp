/// @file test_serial_pty.cpp
/// The serial path for real: SerialTransport (termios) on the slave side of a pseudo-terminal pair,
/// a peer thread on the master side playing the MTi (acks the start-up commands, streams MTData2
/// with planted faults, hangs up). The device loop must configure it, deliver every good sample
/// with its device time, count every fault, and report the hang-up.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <termios.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "liod/drivers/xsens/device.hpp"
#include "liod/drivers/xsens/serial_transport.hpp"
#include "simulated_mti.hpp"

namespace liod::drivers::xsens {
namespace {

using test::kFirstTicks;
using test::kPeriodTicks;

StampNs steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

enum class PeerMode { kNormal, kRejectOutputConfig, kHangUpAfterStream };

/// The simulated MTi on the master side of a pty.
class PtyPeer {
 public:
  PtyPeer(PeerMode mode, int messages) : mode_(mode), messages_(messages) {
    int slave = -1;
    char name[128] = {};
    if (::openpty(&master_, &slave, name, nullptr, nullptr) != 0) return;
    slave_path_ = name;
    termios tio{};
    ::tcgetattr(slave, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(slave, TCSANOW, &tio);
    slave_keepalive_ = slave;  // keeps the pair alive until the transport opened it
    ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
    thread_ = std::thread([this] { run(); });
  }
  ~PtyPeer() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (master_ >= 0) ::close(master_);
    if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
  }
  [[nodiscard]] const std::string& slave_path() const { return slave_path_; }
  [[nodiscard]] bool ok() const { return master_ >= 0; }
  std::atomic<int> commands_seen{0};
  void hang_up() { hang_up_ = true; }

 private:
  void write_all(const std::vector<std::uint8_t>& bytes) {
    std::size_t off = 0;
    while (off < bytes.size() && !stop_) {
      const ssize_t n = ::write(master_, bytes.data() + off, bytes.size() - off);
      if (n > 0) {
        off += static_cast<std::size_t>(n);
        continue;
      }
      pollfd p{master_, POLLOUT, 0};
      ::poll(&p, 1, 50);
    }
  }

  void run() {
    XbusParser parser;
    bool streaming = false;
    std::vector<std::uint8_t> in(256);
    while (!stop_) {
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, 20) > 0 && (p.revents & POLLIN) != 0) {
        const ssize_t n = ::read(master_, in.data(), in.size());
        if (n > 0) {
          parser.parse(Bytes{in.data(), static_cast<std::size_t>(n)}, [&](const Frame& f) {
            ++commands_seen;
            switch (static_cast<MessageId>(f.message_id)) {
              case MessageId::kGoToConfig:
                // Still streaming from an earlier session until GoToConfig is processed.
                write_all(test::simulated_stream(65536 - 3, 65536));
                write_all(test::reply(MessageId::kGoToConfigAck));
                break;
              case MessageId::kSetOutputConfiguration:
                if (mode_ == PeerMode::kRejectOutputConfig) {
                  const std::uint8_t code[] = {33};
                  write_all(test::reply(MessageId::kError, code));
                } else {
                  write_all(test::reply(MessageId::kOutputConfiguration, f.payload));
                }
                break;
              case MessageId::kGoToMeasurement:
                write_all(test::reply(MessageId::kGoToMeasurementAck));
                streaming = true;
                break;
              default:
                break;
            }
          });
        }
      }
      if (streaming) {
        write_all(test::simulated_stream(0, messages_));
        streaming = false;
        if (mode_ == PeerMode::kHangUpAfterStream) {
          // Hang up once the test saw every sample (no timing assumption).
          while (!stop_ && !hang_up_) {
            pollfd q{master_, POLLIN, 0};
            ::poll(&q, 1, 10);
          }
          if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
          slave_keepalive_ = -1;
          ::close(master_);
          master_ = -1;
          return;
        }
      }
    }
  }

  PeerMode mode_;
  int messages_;
  int master_ = -1;
  int slave_keepalive_ = -1;
  std::string slave_path_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> hang_up_{false};
  std::thread thread_;
};

DeviceOptions device_options() {
  DeviceOptions o;
  o.session.output = imu_output_configuration(400);
  o.session.ack_timeout_ns = 2'000'000'000;  // generous on a loaded machine
  o.reopen_interval_ns = 0;
  return o;
}

TEST(XsensSerialPty, ConfiguresAndStreamsThroughTermios) {
  constexpr int kMessages = 600;
  PtyPeer peer(PeerMode::kNormal, kMessages);
  ASSERT_TRUE(peer.ok());
  SerialTransport transport({peer.slave_path(), 921600, 2});
  std::vector<XsensImuSample> got;
  got.reserve(kMessages);
  XsensDevice device(transport, device_options(), steady_ns,
                     [&](const XsensImuSample& s) { got.push_back(s); });
  const std::size_t expected = kMessages - 2;  // one with a wrong checksum, one never sent
  for (int i = 0; i < 5000 && got.size() < expected; ++i) device.step();
  ASSERT_EQ(device.state(), DeviceState::kMeasuring) << device.last_error();
  ASSERT_EQ(got.size(), expected);
  // Every sample carries its device time and the values it was sent with.
  StampNs last_host = 0;
  for (const XsensImuSample& s : got) {
    const int i = s.packet_counter;
    const MtData2 truth = test::simulated_packet(i);
    EXPECT_EQ(s.device_ticks, static_cast<std::int64_t>(*truth.sample_time_fine));
    EXPECT_EQ(s.imu.stamp_ns, s.device_ticks * kNsPerTick);
    EXPECT_NEAR((s.imu.accel_mps2 - truth.acceleration_mps2.value).norm(), 0.0, 1e-5);
    EXPECT_NEAR((s.imu.gyro_radps - truth.rate_of_turn_radps.value).norm(), 0.0, 1e-6);
    EXPECT_EQ(s.imu.saturated, *truth.status_word != 0);
    EXPECT_GE(s.host_receive_ns, last_host);
    last_host = s.host_receive_ns;
  }
  EXPECT_EQ(got.front().device_ticks, kFirstTicks);
  EXPECT_EQ(device.parser_counters().bad_checksums, 1U);
  EXPECT_GT(device.parser_counters().garbage_bytes, 0U);
  EXPECT_EQ(device.stream_counters().duplicates, 1U);
  EXPECT_EQ(device.stream_counters().lost_packets, 2U);
  EXPECT_EQ(device.session().counters().ignored_frames,
            3U);  // MTData2 still arriving before GoToConfigAck
  EXPECT_GE(peer.commands_seen.load(), 3);
  EXPECT_EQ(device.counters().disconnects, 0U);
}

TEST(XsensSerialPty, DeviceErrorEndsTheStartUpWithTheCodeNamed) {
  PtyPeer peer(PeerMode::kRejectOutputConfig, 0);
  ASSERT_TRUE(peer.ok());
  SerialTransport transport({peer.slave_path(), 115200, 2});
  DeviceOptions o = device_options();
  o.reopen_interval_ns = 60'000'000'000;  // no second attempt within the test
  XsensDevice device(transport, o, steady_ns, [](const XsensImuSample&) {});
  for (int i = 0; i < 500 && device.counters().startup_failures == 0; ++i) device.step();
  EXPECT_EQ(device.counters().startup_failures, 1U);
  EXPECT_EQ(device.state(), DeviceState::kClosed);
  EXPECT_NE(device.last_error().find("InvalidParameter"), std::string::npos) << device.last_error();
  EXPECT_NE(device.last_error().find(peer.slave_path()), std::string::npos) << device.last_error();
}

TEST(XsensSerialPty, HangUpIsReportedAndReopenIsRetried) {
  constexpr std::size_t kMessages = 50;
  PtyPeer peer(PeerMode::kHangUpAfterStream, static_cast<int>(kMessages));
  ASSERT_TRUE(peer.ok());
  SerialTransport transport({peer.slave_path(), 115200, 1});
  std::size_t samples = 0;
  XsensDevice device(transport, device_options(), steady_ns,
                     [&](const XsensImuSample&) { ++samples; });
  for (int i = 0; i < 5000 && samples < kMessages; ++i) device.step();
  EXPECT_EQ(samples, kMessages);
  peer.hang_up();
  for (int i = 0; i < 5000 && device.counters().disconnects == 0; ++i) device.step();
  EXPECT_EQ(device.counters().disconnects, 1U) << device.last_error();
  EXPECT_EQ(device.state(), DeviceState::kClosed);
  // The pty is gone: re-opening is attempted and fails, and is counted, without a crash.
  for (int i = 0; i < 3; ++i) device.step();
  EXPECT_GE(device.counters().open_failures, 1U);
  EXPECT_EQ(device.state(), DeviceState::kClosed);
}

TEST(XsensSerialPty, BadOptionsAreRejectedWithTheValueNamed) {
  SerialTransport bad_baud({"/dev/null", 12345, 1});
  const auto r = bad_baud.open();
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().message.find("12345"), std::string::npos);
  SerialTransport missing({"/dev/does-not-exist-xsens", 115200, 1});
  const auto m = missing.open();
  ASSERT_FALSE(m.has_value());
  EXPECT_EQ(m.error().kind, TransportError::Kind::kNotFound);
  SerialTransport not_a_tty({"/dev/null", 115200, 1});
  const auto t = not_a_tty.open();
  ASSERT_FALSE(t.has_value());
  EXPECT_NE(t.error().message.find("tcgetattr"), std::string::npos);
}

}  // namespace
}  // namespace liod::drivers::xsens
