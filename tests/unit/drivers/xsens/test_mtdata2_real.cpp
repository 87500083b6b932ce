/// @file test_mtdata2_real.cpp
/// Every real captured MTData2 message (MTi-300, ../shared/data/real/xsens-mti) decodes to the
/// values MT Manager printed for it (docs/mtmanager_packets.md and the comments of the source
/// project's tests). Tolerances follow the printed precision: MT Manager prints floats with 8
/// decimals (half a unit of the last digit: 5e-9), some values with 7 significant digits.

#include <gtest/gtest.h>

#include <initializer_list>
#include <random>
#include <string>
#include <vector>

#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "xsens_test_util.hpp"

namespace liod::drivers::xsens {
namespace {

constexpr double k8Decimals = 5.1e-9;

template <int N>
void expect_item(const RealItem<N>& item, const std::vector<double>& expected, double tol,
                 Precision precision, const std::string& what) {
  ASSERT_TRUE(item.present) << what;
  EXPECT_EQ(item.format.precision, precision) << what;
  ASSERT_EQ(expected.size(), static_cast<std::size_t>(N));
  int i = 0;
  for (const double e : expected) {
    EXPECT_NEAR(item.value[i], e, tol) << what << "[" << i << "]";
    ++i;
  }
}

/// Decodes the single frame of a capture file.
bool decode_capture(const std::vector<std::uint8_t>& bytes, MtData2& out) {
  Frame frame;
  std::size_t size = 0;
  if (decode_frame(bytes, frame, size) != FrameStatus::kOk) return false;
  if (frame.message_id != static_cast<std::uint8_t>(MessageId::kMtData2)) return false;
  return decode_mtdata2(frame.payload, out) == MtData2Status::kOk;
}

struct FloatPacket {
  const char* file;
  std::uint16_t counter;
  std::uint32_t stf;
  std::vector<double> quat, acc, dv, free_acc, gyr, dq, mag;
  std::optional<std::uint32_t> baro;
  std::uint32_t status;
};

void check_float_packet(const FloatPacket& p) {
  LIOD_XSENS_CAPTURE(bytes, p.file);
  MtData2 d;
  ASSERT_TRUE(decode_capture(bytes, d)) << p.file;
  EXPECT_EQ(d.unknown_items, 0) << p.file;
  ASSERT_TRUE(d.packet_counter.has_value() && d.sample_time_fine.has_value());
  EXPECT_EQ(*d.packet_counter, p.counter);
  EXPECT_EQ(*d.sample_time_fine, p.stf);
  const Precision f = Precision::kFloat32;
  expect_item(d.quaternion, p.quat, k8Decimals, f, std::string(p.file) + " quaternion");
  EXPECT_EQ(d.quaternion.format.frame, CoordinateFrame::kEnu);
  if (!p.acc.empty()) {
    expect_item(d.acceleration_mps2, p.acc, k8Decimals, f, std::string(p.file) + " acc");
    expect_item(d.delta_v_mps, p.dv, k8Decimals, f, std::string(p.file) + " dv");
    expect_item(d.free_acceleration_mps2, p.free_acc, k8Decimals, f, std::string(p.file) + " fa");
    expect_item(d.rate_of_turn_radps, p.gyr, k8Decimals, f, std::string(p.file) + " gyr");
    // The source project notes MT Manager's DeltaQ print differs from the float by up to 1.19e-7.
    expect_item(d.delta_q, p.dq, 1.2e-7, f, std::string(p.file) + " dq");
  }
  if (!p.mag.empty()) {
    expect_item(d.magnetic_field_au, p.mag, k8Decimals, f, std::string(p.file) + " mag");
  } else {
    EXPECT_FALSE(d.magnetic_field_au.present);
  }
  EXPECT_EQ(d.baro_pressure_pa, p.baro) << p.file;
  ASSERT_TRUE(d.status_word.has_value());
  EXPECT_EQ(*d.status_word, p.status) << p.file;
}

TEST(XsensMtData2Real, FloatPacketsMatchMtManager) {
  const std::vector<FloatPacket> packets{
      {"docs_Packet_Breakdown.bin",
       42581,
       5719854,
       {0.99801278, -0.00879299, 0.00492375, -0.06220087},
       {-0.07915300, -0.16655955, 9.82217598},
       {-0.00019816, -0.00041607, 0.02455544},
       {0.00798240, 0.01110620, 0.02673912},
       {-0.00541657, -0.00458360, 0.00792891},
       {1.00000000, -0.00000677, -0.00000573, 0.00000991},
       {-0.30001938, 1.42270923, 0.58756894},
       100062,
       0b00000000010000000000000000000011},
      {"docs_Packet_Example_2.bin",
       42577,
       5719754,
       {0.99801153, -0.00879468, 0.00492445, -0.06222197},
       {-0.07548456, -0.16306208, 9.79367447},
       {-0.00018908, -0.00040743, 0.02448419},
       {0.01171448, 0.01363604, -0.00185013},
       {-0.00366867, -0.00592768, -0.00648797},
       {1.00000000, -0.00000459, -0.00000741, -0.00000811},
       {-0.28488919, 1.42517734, 0.59548044},
       std::nullopt,
       0b00000000010000000000000000000011},
      {"docs_Packet_Example_3.bin",
       36240,
       5561329,
       {0.99818522, -0.00885724, 0.00490748, -0.05936189},
       {-0.10789835, -0.18410529, 9.81525326},
       {-0.00027025, -0.00046021, 0.02453813},
       {-0.02264842, -0.00209880, 0.02038956},
       {-0.00086874, -0.00810772, -0.00362992},
       {1.00000012, -0.00000109, -0.00001013, -0.00000454},
       {},
       std::nullopt,
       0b00000000010000000000000000000011},
      {"test_parse_mdata2_full__test_packet.bin",
       37261,
       20332454,
       {0.71045315, 0.69453555, -0.07777759, -0.08262789},
       {-0.05550629, 9.81465530, 0.21842313},
       {-0.00013867, 0.02453661, 0.00054736},
       {-0.01142347, 0.01110744, 0.02007198},
       {0.02131760, -0.00327826, -0.00163019},
       {1.00000000, 0.00002665, -0.00000410, -0.00000204},
       {-0.49215657, 0.70221740, -1.25496686},
       100065,
       0b00000000010000000000000000000011},
      {"test_parse_mdata2_shake_clipping__test_packet.bin",
       64389,
       27564254,
       {0.66437358, -0.42175028, 0.02720882, 0.61643654},
       {-30.28455162, -29.60960007, -71.76024628},
       {-0.07186279, -0.07130830, -0.18206376},
       {52.39491272, -62.83823395, -25.59408188},
       {4.16570139, -10.33340263, -4.51734877},
       {0.99988699, 0.00520693, -0.01291627, -0.00564647},
       {0.43057421, -0.23942292, 1.37189472},
       100062,
       0b00000000010010000001010000000001},
      {"test_parse_mdata2_quat_minimal__test_packet.bin",
       18050,
       29686846,
       {0.94455600, -0.32308814, 0.01374718, -0.05691256},
       {},
       {},
       {},
       {},
       {},
       {},
       std::nullopt,
       0b00000000010000000000000000000011},
  };
  for (const auto& p : packets) check_float_packet(p);
}

TEST(XsensMtData2Real, DocsExamplesFourToSixAreTheTestPackets) {
  // PROVENANCE: docs Example 4/5/6 are byte-identical to mdata2_full / shake_clipping /
  // quat_minimal; so the docs' temperature 37.625 belongs to mdata2_full.
  LIOD_XSENS_CAPTURE(full, "test_parse_mdata2_full__test_packet.bin");
  LIOD_XSENS_CAPTURE(ex4, "docs_Packet_Example_4.bin");
  EXPECT_EQ(full, ex4);
  MtData2 d;
  ASSERT_TRUE(decode_capture(full, d));
  expect_item(d.temperature_degc, {37.625}, 0.0, Precision::kFloat32, "temperature");
}

TEST(XsensMtData2Real, FixedPointAndDoubleFormats) {
  LIOD_XSENS_CAPTURE(a, "test_parse_mdata2_number_formats__test_packet.bin");
  MtData2 d;
  ASSERT_TRUE(decode_capture(a, d));
  ASSERT_TRUE(d.packet_counter.has_value());
  EXPECT_EQ(*d.packet_counter, 15325);
  // (EulerAngles|Fp1220|ENU: Roll -0.9826155, Pitch -0.1385441, Yaw 115.7006302)
  expect_item(d.euler_angles_deg, {-0.9826155, -0.1385441, 115.7006302}, 5.1e-8,
              Precision::kFixed1220, "euler");
  EXPECT_EQ(d.euler_angles_deg.format.frame, CoordinateFrame::kEnu);
  // (DeltaQ|Fp1632: 1.000000000233, -0.000429107808, -0.000302935718, -0.000177090988)
  expect_item(d.delta_q, {1.000000000233, -0.000429107808, -0.000302935718, -0.000177090988},
              5.1e-13, Precision::kFixed1632, "dq");
  // (MagneticField|Double: 0.833747744560242, -0.434182971715927, 1.617681622505188)
  expect_item(d.magnetic_field_au, {0.833747744560242, -0.434182971715927, 1.617681622505188},
              5.1e-16, Precision::kFloat64, "mag");
  expect_item(d.temperature_degc, {27.4375}, 0.0, Precision::kFloat32, "temperature");

  LIOD_XSENS_CAPTURE(b, "test_parse_mdata2_number_formats_2__test_packet.bin");
  ASSERT_TRUE(decode_capture(b, d));
  EXPECT_EQ(d.packet_counter, std::optional<std::uint16_t>(65144));
  expect_item(d.quaternion, {0.6447144, -0.00622723, -0.00247884, 0.7643942}, 5.1e-8,
              Precision::kFloat32, "quaternion");
  expect_item(d.magnetic_field_au, {0.9619465, -0.2602215, 1.7812529}, 5.1e-8,
              Precision::kFixed1220, "mag");
  expect_item(d.temperature_degc, {24.375}, 0.0, Precision::kFixed1632, "temperature");
  // MT Manager labels it Pressure|Double, the device sends a 4-byte u32: 101669 Pa.
  EXPECT_EQ(d.baro_pressure_pa, std::optional<std::uint32_t>(101669));
  EXPECT_EQ(d.bad_items, 0);
}

TEST(XsensMtData2Real, RotationMatrixInEveryPrecision) {
  struct Case {
    const char* file;
    Precision precision;
    double tol;
    std::vector<double> m;
  };
  const std::vector<Case> cases{
      {"test_parse_mdata2_rotmatrix_float__test_packet.bin",
       Precision::kFloat32,
       k8Decimals,
       {-0.21940619, -0.97555816, 0.01214410, 0.97537732, -0.21961689, -0.02019581, 0.02236923,
        0.00741399, 0.99972248}},
      {"test_parse_mdata2_rotmatrix_fp1220__test_packet.bin",
       Precision::kFixed1220,
       k8Decimals,
       {-0.23230076, -0.97257423, 0.01154137, 0.97240829, -0.23248863, -0.01924133, 0.02139759,
        0.00675297, 0.99974823}},
      {"test_parse_mdata2_rotmatrix_fp1632__test_packet.bin",
       Precision::kFixed1632,
       k8Decimals,
       {-0.23666316, -0.97153002, 0.01097167, 0.97137016, -0.23683536, -0.01869209, 0.02075840,
        0.00623383, 0.99976528}},
      {"test_parse_mdata2_rotmatrix_double__test_packet.bin",
       Precision::kFloat64,
       k8Decimals,
       {-0.23455584, -0.97204965, 0.01015384, 0.97191745, -0.23470223, -0.01706769, 0.01897377,
        0.00586537, 0.99980283}},
  };
  for (const Case& c : cases) {
    LIOD_XSENS_CAPTURE(bytes, c.file);
    MtData2 d;
    ASSERT_TRUE(decode_capture(bytes, d)) << c.file;
    expect_item(d.rotation_matrix, c.m, c.tol, c.precision, c.file);
    EXPECT_EQ(d.rotation_matrix.format.frame, CoordinateFrame::kEnu);
  }
}

TEST(XsensMtData2Real, SamplesFromRealPacketsKeepSaturation) {
  LIOD_XSENS_CAPTURE(shake, "test_parse_mdata2_shake_clipping__test_packet.bin");
  LIOD_XSENS_CAPTURE(full, "test_parse_mdata2_full__test_packet.bin");
  MtData2 d;
  ASSERT_TRUE(decode_capture(shake, d));
  // Source test: acc z and gyro y clip, clipping indication set, filter not valid.
  ASSERT_TRUE(d.status_word.has_value());
  EXPECT_TRUE(*d.status_word & status::kClipAccZ);
  EXPECT_TRUE(*d.status_word & status::kClipGyrY);
  EXPECT_FALSE(*d.status_word & status::kClipAccX);
  EXPECT_FALSE(*d.status_word & status::kClipGyrZ);
  EXPECT_TRUE(*d.status_word & status::kClipping);
  EXPECT_FALSE(*d.status_word & status::kFilterValid);
  SampleStream stream;
  XsensImuSample s;
  ASSERT_EQ(stream.push(d, 123, s), SampleVerdict::kAccepted);
  EXPECT_TRUE(s.imu.saturated);
  EXPECT_NEAR(s.imu.accel_mps2.z(), -71.76024628, k8Decimals);
  EXPECT_NEAR(s.imu.gyro_radps.y(), -10.33340263, k8Decimals);
  EXPECT_EQ(s.imu.stamp_ns, 27564254LL * 100'000);
  EXPECT_EQ(s.host_receive_ns, 123);
  EXPECT_EQ(s.packet_counter, 64389);

  SampleStream stream2;
  ASSERT_TRUE(decode_capture(full, d));
  ASSERT_EQ(stream2.push(d, 0, s), SampleVerdict::kAccepted);
  EXPECT_FALSE(s.imu.saturated);
  EXPECT_NEAR(s.imu.accel_mps2.y(), 9.81465530, k8Decimals);
  EXPECT_NEAR(s.imu.gyro_radps.x(), 0.02131760, k8Decimals);
}

TEST(XsensMtData2Real, TruncationsAndBitFlipsOfRealPayloadsNeverCrash) {
  const char* files[] = {"test_parse_mdata2_full__test_packet.bin",
                         "test_parse_mdata2_number_formats__test_packet.bin",
                         "test_parse_mdata2_rotmatrix_fp1632__test_packet.bin"};
  std::mt19937 rng(99);
  for (const char* file : files) {
    LIOD_XSENS_CAPTURE(bytes, file);
    const Bytes payload{bytes.data() + 4, bytes.size() - 5};
    MtData2 d;
    ASSERT_EQ(decode_mtdata2(payload, d), MtData2Status::kOk);
    const std::uint16_t full_items = d.item_count;
    for (std::size_t n = 0; n < payload.size(); ++n) {
      const MtData2Status st = decode_mtdata2(payload.first(n), d);
      // A cut at an item boundary is a shorter valid payload; anywhere else it is truncated.
      EXPECT_TRUE(st == MtData2Status::kTruncated ||
                  (st == MtData2Status::kOk && d.item_count < full_items))
          << file << " cut at " << n;
    }
    std::vector<std::uint8_t> copy(payload.begin(), payload.end());
    for (int i = 0; i < 2000; ++i) {
      std::vector<std::uint8_t> m = copy;
      m[rng() % m.size()] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
      (void)decode_mtdata2(m, d);
      EXPECT_LE(d.item_count, m.size() / 3);
    }
  }
}

}  // namespace
}  // namespace liod::drivers::xsens
