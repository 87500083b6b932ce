// The socket path itself runs in the QEMU guest (tests/interop/can); on the host only the pure
// parts and the error reporting are checked, since the host kernel may lack AF_CAN.
#include <gtest/gtest.h>

#include "liod/drivers/can/j1939.hpp"
#include "liod/drivers/can/socketcan.hpp"

namespace liod::drivers::can {
namespace {

TEST(CanSocketHost, OpenFailsClearlyWithoutAfCanOrInterface) {
  CanSocketOptions opt;
  opt.interface = "liodnocan9";
  const auto s = CanSocket::open(opt);
  ASSERT_FALSE(s);
  // Either the kernel has no AF_CAN (this development host) or the interface does not exist.
  const bool names_cause = s.error().find("AF_CAN") != std::string::npos ||
                           s.error().find("'liodnocan9' not found") != std::string::npos;
  EXPECT_TRUE(names_cause) << s.error();
}

TEST(CanSocketHost, RejectsBadInterfaceNames) {
  CanSocketOptions opt;
  EXPECT_FALSE(CanSocket::open(opt));
  opt.interface = "an-interface-name-too-long";
  const auto s = CanSocket::open(opt);
  ASSERT_FALSE(s);
  EXPECT_NE(s.error().find(opt.interface), std::string::npos);
}

TEST(CanSocketHost, FilterConstruction) {
  const CanFilter ari = j1939_pgn_filter(kPgnAngularRate, 0x80);
  // Matches any priority from SA 0x80, not SA 0x81 or another PGN.
  const auto matches = [](const CanFilter& f, std::uint32_t id) {
    return (id & f.mask) == (f.id & f.mask);
  };
  EXPECT_TRUE(ari.extended);
  EXPECT_TRUE(matches(ari, 0x0CF02A80));
  EXPECT_TRUE(matches(ari, 0x18F02A80));
  EXPECT_FALSE(matches(ari, 0x18F02A81));
  EXPECT_FALSE(matches(ari, 0x18F02D80));
  const CanFilter any = j1939_pgn_filter(kPgnAcceleration, std::nullopt);
  EXPECT_TRUE(matches(any, 0x08F02D80));
  EXPECT_TRUE(matches(any, 0x18F02D17));
  EXPECT_FALSE(matches(any, 0x18F02A17));
  const CanFilter x = exact_filter(0x032, false);
  EXPECT_TRUE(matches(x, 0x032));
  EXPECT_FALSE(matches(x, 0x033));
  EXPECT_FALSE(x.extended);
}

TEST(CanBusState, ErrorFramesDriveTheState) {
  CanBusState s = CanBusState::kErrorActive;
  s = next_bus_state(s, interpret_error_frame(make_error_frame(CanBusState::kErrorWarning, 96, 0)));
  EXPECT_EQ(s, CanBusState::kErrorWarning);
  const CanErrorInfo passive =
      interpret_error_frame(make_error_frame(CanBusState::kErrorPassive, 128, 3));
  EXPECT_TRUE(passive.has_counters);
  EXPECT_EQ(passive.tx_error_count, 128);
  EXPECT_EQ(passive.rx_error_count, 3);
  s = next_bus_state(s, passive);
  EXPECT_EQ(s, CanBusState::kErrorPassive);
  s = next_bus_state(s, interpret_error_frame(make_error_frame(CanBusState::kBusOff, 255, 0)));
  EXPECT_EQ(s, CanBusState::kBusOff);
  CanFrame ack;  // an error frame about a missing ACK leaves the state alone
  ack.error = true;
  ack.id = 0x20;  // CAN_ERR_ACK
  ack.dlc = 8;
  EXPECT_TRUE(interpret_error_frame(ack).no_ack);
  EXPECT_EQ(next_bus_state(s, interpret_error_frame(ack)), CanBusState::kBusOff);
  s = next_bus_state(s, interpret_error_frame(make_error_frame(CanBusState::kErrorActive, 0, 0)));
  EXPECT_EQ(s, CanBusState::kErrorActive);
  EXPECT_STREQ(to_string(CanBusState::kBusOff), "bus-off");
  CanFrame data;  // not an error frame
  data.id = 0x40;
  EXPECT_FALSE(interpret_error_frame(data).bus_off);
}

}  // namespace
}  // namespace liod::drivers::can
