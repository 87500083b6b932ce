/// @file test_mtdata2_roundtrip.cpp
/// decode(encode(x)) in every precision and coordinate setting, fixed-point rounding limits,
/// the ENU mapping of orientations, and the encoder of the real packets reproducing their bytes.

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "xsens_test_util.hpp"

namespace liod::drivers::xsens {
namespace {

/// Largest error of one value after a round trip through `p` (half a step for fixed point).
double precision_tolerance(Precision p, double magnitude) {
  switch (p) {
    case Precision::kFloat32:
      return std::max(1.0, std::abs(magnitude)) * 6e-8;
    case Precision::kFixed1220:
      return 0.5 / 1048576.0 + 1e-15;
    case Precision::kFixed1632:
      return 0.5 / 4294967296.0 + 1e-15 * std::abs(magnitude);
    case Precision::kFloat64:
      return 0.0;
  }
  return 0.0;
}

template <int N>
void randomise(RealItem<N>& item, std::mt19937& rng, double scale, Precision p, CoordinateFrame f) {
  std::uniform_real_distribution<double> u(-scale, scale);
  item.present = true;
  item.format = {p, f};
  for (int i = 0; i < N; ++i) item.value[i] = u(rng);
}

template <int N>
void expect_close(const RealItem<N>& got, const RealItem<N>& want) {
  ASSERT_EQ(got.present, want.present);
  if (!want.present) return;
  EXPECT_EQ(got.format.precision, want.format.precision);
  EXPECT_EQ(got.format.frame, want.format.frame);
  for (int i = 0; i < N; ++i) {
    EXPECT_NEAR(got.value[i], want.value[i],
                precision_tolerance(want.format.precision, want.value[i]));
  }
}

TEST(XsensMtData2RoundTrip, EveryPrecisionAndFrame) {
  std::mt19937 rng(7);
  const Precision precisions[] = {Precision::kFloat32, Precision::kFixed1220, Precision::kFixed1632,
                                  Precision::kFloat64};
  const CoordinateFrame frames[] = {CoordinateFrame::kEnu, CoordinateFrame::kNed,
                                    CoordinateFrame::kNwu};
  std::vector<std::uint8_t> buffer(1200);
  for (int round = 0; round < 200; ++round) {
    const Precision p = precisions[round % 4];
    const CoordinateFrame f = frames[(round / 4) % 3];
    MtData2 in;
    in.packet_counter = static_cast<std::uint16_t>(rng());
    in.sample_time_fine = static_cast<std::uint32_t>(rng());
    in.status_word = static_cast<std::uint32_t>(rng());
    randomise(in.acceleration_mps2, rng, 150.0, p, CoordinateFrame::kEnu);
    randomise(in.rate_of_turn_radps, rng, 30.0, p, CoordinateFrame::kEnu);
    randomise(in.delta_v_mps, rng, 1.0, p, CoordinateFrame::kEnu);
    randomise(in.delta_q, rng, 1.0, p, CoordinateFrame::kEnu);
    randomise(in.quaternion, rng, 1.0, p, f);
    randomise(in.free_acceleration_mps2, rng, 50.0, p, f);
    randomise(in.euler_angles_deg, rng, 180.0, p, f);
    randomise(in.rotation_matrix, rng, 1.0, p, f);
    randomise(in.magnetic_field_au, rng, 2.0, p, CoordinateFrame::kEnu);
    randomise(in.temperature_degc, rng, 80.0, p, CoordinateFrame::kEnu);
    if (round % 2 == 0) in.baro_pressure_pa = 100000U + static_cast<std::uint32_t>(rng() % 5000);

    const std::size_t n = encode_mtdata2_message(in, buffer);
    ASSERT_GT(n, 0U);
    Frame frame;
    std::size_t size = 0;
    ASSERT_EQ(decode_frame(Bytes{buffer.data(), n}, frame, size), FrameStatus::kOk);
    ASSERT_EQ(size, n);
    MtData2 out;
    ASSERT_EQ(decode_mtdata2(frame.payload, out), MtData2Status::kOk);
    EXPECT_EQ(out.packet_counter, in.packet_counter);
    EXPECT_EQ(out.sample_time_fine, in.sample_time_fine);
    EXPECT_EQ(out.status_word, in.status_word);
    EXPECT_EQ(out.baro_pressure_pa, in.baro_pressure_pa);
    expect_close(out.acceleration_mps2, in.acceleration_mps2);
    expect_close(out.rate_of_turn_radps, in.rate_of_turn_radps);
    expect_close(out.delta_v_mps, in.delta_v_mps);
    expect_close(out.delta_q, in.delta_q);
    expect_close(out.quaternion, in.quaternion);
    expect_close(out.free_acceleration_mps2, in.free_acceleration_mps2);
    expect_close(out.euler_angles_deg, in.euler_angles_deg);
    expect_close(out.rotation_matrix, in.rotation_matrix);
    expect_close(out.magnetic_field_au, in.magnetic_field_au);
    expect_close(out.temperature_degc, in.temperature_degc);
    EXPECT_EQ(out.unknown_items, 0);
  }
}

TEST(XsensMtData2RoundTrip, FixedPointLayoutAndSaturation) {
  std::uint8_t b[8] = {};
  // 16.32 is fraction u32 first, then the signed integer i16 (drivers/FORMATS.md §5.4).
  encode_real(-1.5, Precision::kFixed1632, b);
  EXPECT_EQ(b[0], 0x80);
  EXPECT_EQ(b[3], 0x00);
  EXPECT_EQ(b[4], 0xFF);
  EXPECT_EQ(b[5], 0xFE);
  EXPECT_DOUBLE_EQ(decode_real(b, Precision::kFixed1632), -1.5);
  encode_real(1.0, Precision::kFixed1220, b);
  EXPECT_EQ(b[0], 0x00);
  EXPECT_EQ(b[1], 0x10);
  EXPECT_EQ(b[2], 0x00);
  // Out of range saturates instead of wrapping.
  encode_real(5000.0, Precision::kFixed1220, b);
  EXPECT_NEAR(decode_real(b, Precision::kFixed1220), 2048.0, 1e-5);
  encode_real(-1e9, Precision::kFixed1632, b);
  EXPECT_DOUBLE_EQ(decode_real(b, Precision::kFixed1632), -32768.0);
  encode_real(std::nan(""), Precision::kFixed1220, b);
  EXPECT_EQ(decode_real(b, Precision::kFixed1220), 0.0);
}

TEST(XsensMtData2RoundTrip, EncoderReproducesRealPackets) {
  // The float packets contain only items the encoder writes, in the device's order except for
  // FreeAcceleration/DeltaV ordering; re-encode quat_minimal whose order matches exactly.
  LIOD_XSENS_CAPTURE(bytes, "test_parse_mdata2_quat_minimal__test_packet.bin");
  Frame frame;
  std::size_t size = 0;
  ASSERT_EQ(decode_frame(bytes, frame, size), FrameStatus::kOk);
  MtData2 d;
  ASSERT_EQ(decode_mtdata2(frame.payload, d), MtData2Status::kOk);
  std::vector<std::uint8_t> out(128);
  out.resize(encode_mtdata2_message(d, out));
  EXPECT_EQ(out, bytes);
}

TEST(XsensMtData2, UnknownItemsAreSkippedAndBadSizesFlagged) {
  // UtcTime (unknown to the decoder) between PacketCounter and a 2-value "Acceleration".
  const std::vector<std::uint8_t> payload{0x10, 0x20, 0x02, 0x00, 0x05,        // PacketCounter 5
                                          0x10, 0x10, 0x03, 0xAA, 0xBB, 0xCC,  // unknown
                                          0x40, 0x20, 0x08, 0,    0,    0,    0,
                                          0,    0,    0,    0,  // bad size
                                          0xE0, 0x20, 0x04, 0x00, 0x00, 0x04, 0x00};
  MtData2 d;
  EXPECT_EQ(decode_mtdata2(payload, d), MtData2Status::kBadItemSize);
  EXPECT_EQ(d.packet_counter, std::optional<std::uint16_t>(5));
  EXPECT_EQ(d.unknown_items, 1);
  EXPECT_EQ(d.bad_items, 1);
  EXPECT_FALSE(d.acceleration_mps2.present);
  EXPECT_EQ(d.status_word, std::optional<std::uint32_t>(status::kClipAccZ));
  EXPECT_EQ(d.item_count, 4);
}

TEST(XsensMtData2, OrientationInEnu) {
  // The sensor level and heading north: in ENU the sensor x axis points along +y (north).
  const double h = std::sqrt(0.5);
  const Eigen::Vector4d identity(1, 0, 0, 0);
  const Eigen::Vector3d x_enu_from_nwu =
      orientation_in_enu(identity, CoordinateFrame::kNwu) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR((x_enu_from_nwu - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
  const Eigen::Vector3d x_enu_from_ned =
      orientation_in_enu(identity, CoordinateFrame::kNed) * Eigen::Vector3d::UnitX();
  EXPECT_NEAR((x_enu_from_ned - Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
  // NED z (down) maps to ENU -z.
  const Eigen::Vector3d z_ned =
      orientation_in_enu(identity, CoordinateFrame::kNed) * Eigen::Vector3d::UnitZ();
  EXPECT_NEAR((z_ned + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  // ENU passes through; the mapping keeps unit quaternions unit.
  const Eigen::Vector4d yaw90(h, 0, 0, h);
  EXPECT_NEAR(orientation_in_enu(yaw90, CoordinateFrame::kEnu)
                  .angularDistance(Eigen::Quaterniond(h, 0, 0, h)),
              0.0, 1e-12);
  EXPECT_NEAR(orientation_in_enu(yaw90, CoordinateFrame::kNed).norm(), 1.0, 1e-12);
}

}  // namespace
}  // namespace liod::drivers::xsens
