#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "liod/drivers/can/j1939.hpp"

namespace liod::drivers::can {
namespace {

using Payload = std::array<std::uint8_t, 8>;

Payload payload(std::uint16_t a, std::uint16_t b, std::uint16_t c, std::uint8_t b6,
                std::uint8_t b7) {
  return {static_cast<std::uint8_t>(a & 0xFF),
          static_cast<std::uint8_t>(a >> 8),
          static_cast<std::uint8_t>(b & 0xFF),
          static_cast<std::uint8_t>(b >> 8),
          static_cast<std::uint8_t>(c & 0xFF),
          static_cast<std::uint8_t>(c >> 8),
          b6,
          b7};
}

TEST(J1939Id, AceinnaIdentifiersFromTheFactSheet) {
  // drivers/FORMATS.md §6.3: ARI with priority 3 and ACCS with priority 2 from SA 0x80.
  const auto ari = encode_j1939_id({3, kPgnAngularRate, 0x80, kJ1939GlobalAddress});
  const auto accs = encode_j1939_id({2, kPgnAcceleration, 0x80, kJ1939GlobalAddress});
  ASSERT_TRUE(ari && accs);
  EXPECT_EQ(*ari, 0x0CF02A80u);
  EXPECT_EQ(*accs, 0x08F02D80u);
  const J1939Id d = decode_j1939_id(0x18F02D80u);
  EXPECT_EQ(d.priority, 6);
  EXPECT_EQ(d.pgn, kPgnAcceleration);
  EXPECT_EQ(d.source_address, 0x80);
  EXPECT_EQ(d.destination_address, kJ1939GlobalAddress);
}

TEST(J1939Id, Pdu1CarriesTheDestinationInPs) {
  // Request PGN 59904 (0xEA00) to address 0x00 from 0xF9, priority 6.
  const J1939Id d = decode_j1939_id(0x18EA00F9u);
  EXPECT_EQ(d.pgn, 0xEA00u);
  EXPECT_EQ(d.destination_address, 0x00);
  EXPECT_EQ(d.source_address, 0xF9);
  const auto back = encode_j1939_id(d);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, 0x18EA00F9u);
  // Data page 1: PGN 0x1F02A.
  EXPECT_EQ(decode_j1939_id(0x19F02A80u).pgn, 0x1F02Au);
}

TEST(J1939Id, EncodeRejectsOutOfRangeFields) {
  EXPECT_FALSE(encode_j1939_id({8, kPgnAngularRate, 0x80, 0xFF}));
  EXPECT_FALSE(encode_j1939_id({6, 0x40000, 0x80, 0xFF}));
  const auto pdu1 = encode_j1939_id({6, 0xEA01, 0x80, 0x00});
  ASSERT_FALSE(pdu1);
  EXPECT_NE(pdu1.error().find("PDU1"), std::string::npos);
}

TEST(J1939Id, EveryIdentifierRoundTrips) {
  std::mt19937 rng(1939);
  std::uniform_int_distribution<std::uint32_t> id(0, 0x1FFFFFFF);
  for (int i = 0; i < 20000; ++i) {
    const std::uint32_t v = id(rng);
    const auto back = encode_j1939_id(decode_j1939_id(v));
    ASSERT_TRUE(back) << std::hex << v;
    ASSERT_EQ(*back, v) << std::hex << v;
  }
}

TEST(J1939Ari, ScalingAndOffset) {
  // raw 32000 -> 32000/128 - 250 = 0 deg/s; raw 0 -> -250; raw 0xFAFF -> 64255/128 - 250.
  const Payload p = payload(32000, 0, 0xFAFF, 0b00'11'10'01, 0x21);
  J1939AngularRate ari;
  ASSERT_EQ(decode_angular_rate(p, ari), J1939Status::kOk);
  EXPECT_DOUBLE_EQ(ari.rate_dps[0], 0.0);
  EXPECT_DOUBLE_EQ(ari.rate_dps[1], -250.0);
  EXPECT_DOUBLE_EQ(ari.rate_dps[2], 251.9921875);
  EXPECT_EQ(ari.merit[0], 1);
  EXPECT_EQ(ari.merit[1], 2);
  EXPECT_EQ(ari.merit[2], 3);
  EXPECT_EQ(ari.latency_raw, 0x21);
  EXPECT_TRUE(ari.at_range_limit);
  ASSERT_EQ(decode_angular_rate(payload(32128, 31872, 32064, 0, 0), ari), J1939Status::kOk);
  EXPECT_DOUBLE_EQ(ari.rate_dps[0], 1.0);
  EXPECT_DOUBLE_EQ(ari.rate_dps[1], -1.0);
  EXPECT_DOUBLE_EQ(ari.rate_dps[2], 0.5);
  EXPECT_FALSE(ari.at_range_limit);
}

TEST(J1939Accs, ScalingOffsetAndRateBits) {
  // 0.01 m/s^2 per bit, offset -320: raw 32981 -> 9.81 m/s^2, raw 32000 -> 0, raw 31019 -> -9.81.
  const Payload p = payload(32000, 31019, 32981, 0b10'00'01'11, 0xFF);
  J1939Acceleration accs;
  ASSERT_EQ(decode_acceleration(p, accs), J1939Status::kOk);
  EXPECT_NEAR(accs.accel_mps2[0], 0.0, 1e-12);
  EXPECT_NEAR(accs.accel_mps2[1], -9.81, 1e-9);
  EXPECT_NEAR(accs.accel_mps2[2], 9.81, 1e-9);
  EXPECT_EQ(accs.merit[0], 3);
  EXPECT_EQ(accs.merit[1], 1);
  EXPECT_EQ(accs.merit[2], 0);
  EXPECT_EQ(accs.transmit_rate_raw, 2);
}

TEST(J1939Validity, ErrorNotAvailableReservedAndLength) {
  J1939AngularRate ari;
  ari.rate_dps = {7.0, 7.0, 7.0};
  EXPECT_EQ(decode_angular_rate(payload(32000, 0xFFFF, 32000, 0, 0), ari),
            J1939Status::kNotAvailable);
  EXPECT_EQ(ari.rate_dps[0], 7.0);  // untouched
  EXPECT_EQ(ari.raw[1], 0xFFFF);
  EXPECT_EQ(decode_angular_rate(payload(0xFE00, 32000, 32000, 0, 0), ari), J1939Status::kError);
  EXPECT_EQ(decode_angular_rate(payload(32000, 32000, 0xFB00, 0, 0), ari), J1939Status::kReserved);
  J1939Acceleration accs;
  EXPECT_EQ(decode_acceleration(payload(0xFF00, 32000, 32000, 0, 0), accs),
            J1939Status::kNotAvailable);
  EXPECT_EQ(decode_acceleration(payload(0xFEFF, 32000, 32000, 0, 0), accs), J1939Status::kError);
  const Payload p = payload(32000, 32000, 32000, 0, 0);
  EXPECT_EQ(decode_acceleration(Bytes(p.data(), 7), accs), J1939Status::kBadLength);
  EXPECT_EQ(decode_angular_rate(Bytes(), ari), J1939Status::kBadLength);
}

TEST(J1939Encode, RoundTripWithinHalfAStep) {
  std::mt19937 rng(61482);
  std::uniform_real_distribution<double> rate(-249.0, 251.0);
  std::uniform_real_distribution<double> acc(-300.0, 300.0);
  for (int i = 0; i < 2000; ++i) {
    J1939AngularRate ari;
    ari.rate_dps = {rate(rng), rate(rng), rate(rng)};
    ari.merit = {1, 0, 3};
    ari.latency_raw = 0x10;
    Payload p{};
    ASSERT_EQ(encode_angular_rate(ari, p), 0);
    J1939AngularRate back;
    ASSERT_EQ(decode_angular_rate(p, back), J1939Status::kOk);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(back.rate_dps[k] - ari.rate_dps[k]), 0.5 / 128.0 + 1e-12);
    }
    EXPECT_EQ(back.merit, ari.merit);
    EXPECT_EQ(back.latency_raw, 0x10);

    J1939Acceleration a;
    a.accel_mps2 = {acc(rng), acc(rng), acc(rng)};
    a.transmit_rate_raw = 1;
    ASSERT_EQ(encode_acceleration(a, p), 0);
    J1939Acceleration aback;
    ASSERT_EQ(decode_acceleration(p, aback), J1939Status::kOk);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_LE(std::abs(aback.accel_mps2[k] - a.accel_mps2[k]), 0.005 + 1e-9);
    }
    EXPECT_EQ(aback.transmit_rate_raw, 1);
  }
}

TEST(J1939Encode, ClampsAndMarksNotAvailable) {
  J1939AngularRate ari;
  ari.rate_dps = {-400.0, 400.0, std::nan("")};
  Payload p{};
  EXPECT_EQ(encode_angular_rate(ari, p), 2);
  EXPECT_EQ(p[0], 0x00);
  EXPECT_EQ(p[1], 0x00);
  EXPECT_EQ(p[2], 0xFF);
  EXPECT_EQ(p[3], 0xFA);
  EXPECT_EQ(p[4], 0xFF);
  EXPECT_EQ(p[5], 0xFF);
  J1939AngularRate back;
  EXPECT_EQ(decode_angular_rate(p, back), J1939Status::kNotAvailable);
}

TEST(J1939Robustness, RandomPayloadsNeverCrashAndClassifyConsistently) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> byte(0, 255);
  std::uniform_int_distribution<int> len(0, 8);
  for (int i = 0; i < 50000; ++i) {
    Payload p{};
    for (auto& b : p) b = static_cast<std::uint8_t>(byte(rng));
    const auto n = static_cast<std::size_t>(len(rng));
    J1939AngularRate ari;
    J1939Acceleration accs;
    const J1939Status s1 = decode_angular_rate(Bytes(p.data(), n), ari);
    const J1939Status s2 = decode_acceleration(Bytes(p.data(), n), accs);
    if (n < 8) {
      ASSERT_EQ(s1, J1939Status::kBadLength);
      ASSERT_EQ(s2, J1939Status::kBadLength);
      continue;
    }
    ASSERT_EQ(s1, s2);  // same validity rules on the same three words
    if (s1 == J1939Status::kOk) {
      for (double v : ari.rate_dps) ASSERT_TRUE(v >= -250.0 && v < 252.0);
      for (double v : accs.accel_mps2) ASSERT_TRUE(v >= -320.0 && v < 322.6);
    }
  }
}

}  // namespace
}  // namespace liod::drivers::can
