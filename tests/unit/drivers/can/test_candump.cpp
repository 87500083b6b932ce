#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <vector>

#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_assembler.hpp"

namespace liod::drivers::can {
namespace {

std::string temp_path(const std::string& name) {
  return (std::filesystem::path(testing::TempDir()) / ("liod_can_" + name)).string();
}

CanFrame parse_ok(std::string_view line, std::string_view* iface_out = nullptr) {
  CanFrame f;
  std::string_view iface;
  const auto r = parse_candump_line(line, f, iface);
  EXPECT_TRUE(r) << line << ": " << (r ? "" : r.error());
  if (iface_out) *iface_out = iface;
  return f;
}

TEST(Candump, ParsesExtendedFrame) {
  std::string_view iface;
  const CanFrame f = parse_ok("(1700000000.123456) can0 18F02D80#0102030405060708", &iface);
  EXPECT_EQ(iface, "can0");
  EXPECT_EQ(f.stamp_ns, 1'700'000'000'123'456'000);
  EXPECT_TRUE(f.extended);
  EXPECT_FALSE(f.error || f.remote);
  EXPECT_EQ(f.id, 0x18F02D80u);
  ASSERT_EQ(f.dlc, 8);
  for (std::uint8_t i = 0; i < 8; ++i) EXPECT_EQ(f.data[i], i + 1);
}

TEST(Candump, ParsesStandardRemoteEmptyAndErrorFrames) {
  CanFrame f = parse_ok("(0000000001.5) vcan0 123#");
  EXPECT_EQ(f.stamp_ns, 1'500'000'000);
  EXPECT_FALSE(f.extended);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.dlc, 0);
  f = parse_ok("(1.000000) can0 7ff#R");
  EXPECT_TRUE(f.remote);
  EXPECT_EQ(f.id, 0x7FFu);
  EXPECT_EQ(f.dlc, 0);
  f = parse_ok("(1.000000) can0 123#R4");
  EXPECT_TRUE(f.remote);
  EXPECT_EQ(f.dlc, 4);
  f = parse_ok("(1.000000) can0 032#11.22.33 R");  // dotted data, direction suffix
  EXPECT_EQ(f.dlc, 3);
  EXPECT_EQ(f.data[2], 0x33);
  // Error frame: CAN_ERR_FLAG 0x20000000 | CAN_ERR_CRTL 0x4, data[1] = 0x10 RX passive.
  f = parse_ok("(1.000001) can0 20000004#0010000000000000");
  EXPECT_TRUE(f.error);
  EXPECT_FALSE(f.extended);
  EXPECT_EQ(f.id, 0x4u);
  const CanErrorInfo info = interpret_error_frame(f);
  EXPECT_TRUE(info.controller);
  EXPECT_TRUE(info.error_passive);
  EXPECT_EQ(next_bus_state(CanBusState::kErrorActive, info), CanBusState::kErrorPassive);
  f = parse_ok("(1.000002) can0 20000040#0000000000000000");
  EXPECT_TRUE(interpret_error_frame(f).bus_off);
}

TEST(Candump, RejectsMalformedLines) {
  const std::vector<std::string> bad = {
      "1700000000.1 can0 123#00",            // no parentheses
      "(17000x0000.1) can0 123#00",          // bad seconds
      "(1.1234567890) can0 123#00",          // 10 fraction digits
      "(1.0) can0",                          // no frame
      "(1.0) can0 12#00",                    // 2-digit identifier
      "(1.0) can0 800#00",                   // standard identifier above 0x7FF
      "(1.0) can0 1234#00",                  // 4-digit identifier
      "(1.0) can0 G23#00",                   // non-hex identifier
      "(1.0) can0 123#0",                    // odd digits
      "(1.0) can0 123#0011223344556677889",  // 9 bytes and a half
      "(1.0) can0 123#001122334455667788",   // 9 bytes
      "(1.0) can0 123#zz",                   // non-hex data
      "(1.0) can0 123##1001122",             // CAN FD
      "(1.0) can0 123#R9",                   // remote length 9
      "(1.0) can0 C0000000#00",              // flag bits
      "(1.0) can0 123#00 extra",             // trailing text
      "(1.0) can0 12300",                    // no '#'
  };
  for (const std::string& line : bad) {
    CanFrame f;
    f.id = 0xABC;
    std::string_view iface;
    const auto r = parse_candump_line(line, f, iface);
    EXPECT_FALSE(r) << line;
    if (!r) {
      EXPECT_FALSE(r.error().empty());
    }
    EXPECT_EQ(f.id, 0xABCu) << line;  // untouched
  }
  CanFrame f;
  std::string_view iface;
  const auto fd = parse_candump_line("(1.0) can0 123##1001122", f, iface);
  ASSERT_FALSE(fd);
  EXPECT_NE(fd.error().find("CAN FD"), std::string::npos);
}

TEST(Candump, WriterFormatMatchesCandump) {
  CanFrame f;
  f.extended = true;
  f.id = 0x18F02D80;
  f.dlc = 2;
  f.data[0] = 0xAB;
  f.data[1] = 0x01;
  f.stamp_ns = 1'700'000'000'000'123'999;  // truncated to microseconds
  std::string line;
  append_candump_line(f, "can0", line);
  EXPECT_EQ(line, "(1700000000.000123) can0 18F02D80#AB01");
  CanFrame s;
  s.id = 0x5;
  s.remote = true;
  s.dlc = 3;
  s.stamp_ns = 2'000'000'000;
  line.clear();
  append_candump_line(s, "vcan1", line);
  EXPECT_EQ(line, "(2.000000) vcan1 005#R3");
  const CanFrame e = make_error_frame(CanBusState::kBusOff, 255, 12);
  line.clear();
  append_candump_line(e, "can0", line);
  EXPECT_EQ(line.substr(0, 26), "(0.000000) can0 20000240#0");
}

TEST(Candump, ReaderReportsLineNumbersAndContinues) {
  const std::string path = temp_path("lines.log");
  {
    std::ofstream out(path);
    out << "(1.000000) can0 123#01\n"
        << "\n"
        << "(1.000100) can0 123#0G\n"
        << "(1.000200) can1 18F02A80#0102\r\n";
  }
  auto reader = CandumpReader::open(path);
  ASSERT_TRUE(reader) << reader.error();
  CandumpRecord rec;
  auto r = reader->next(rec);
  ASSERT_TRUE(r && *r);
  EXPECT_EQ(rec.line, 1u);
  EXPECT_EQ(rec.frame.data[0], 1);
  r = reader->next(rec);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find(path + ":3:"), std::string::npos) << r.error();
  r = reader->next(rec);
  ASSERT_TRUE(r && *r);
  EXPECT_EQ(rec.line, 4u);
  EXPECT_EQ(rec.interface, "can1");
  EXPECT_EQ(rec.frame.id, 0x18F02A80u);
  r = reader->next(rec);
  ASSERT_TRUE(r);
  EXPECT_FALSE(*r);
  EXPECT_EQ(reader->counters().frames, 2u);
  EXPECT_EQ(reader->counters().bad_lines, 1u);
  EXPECT_EQ(reader->counters().lines, 4u);
  std::filesystem::remove(path);
  const auto missing = CandumpReader::open(path);
  ASSERT_FALSE(missing);
  EXPECT_NE(missing.error().find(path), std::string::npos);
}

TEST(Candump, RandomFramesRoundTrip) {
  std::mt19937 rng(99);
  std::uniform_int_distribution<std::uint32_t> u32;
  std::uniform_int_distribution<int> kind(0, 3);
  std::uniform_int_distribution<int> len(0, 8);
  std::vector<CanFrame> frames;
  StampNs t = 1'600'000'000'000'000'000;
  for (int i = 0; i < 3000; ++i) {
    CanFrame f;
    const int k = kind(rng);
    f.extended = k == 1;
    f.remote = k == 2;
    f.error = k == 3;
    f.id = f.extended ? u32(rng) & kExtendedIdMask
           : f.error  ? u32(rng) & 0x3FF
                      : u32(rng) & kStandardIdMask;
    f.dlc = f.error ? 8 : static_cast<std::uint8_t>(len(rng));
    if (!f.remote) {
      for (std::size_t j = 0; j < f.dlc; ++j) f.data[j] = static_cast<std::uint8_t>(u32(rng));
    }
    t += static_cast<StampNs>(u32(rng) % 5000) * 1000;  // whole microseconds
    f.stamp_ns = t;
    frames.push_back(f);
  }
  const std::string path = temp_path("roundtrip.log");
  {
    auto w = CandumpWriter::create(path);
    ASSERT_TRUE(w) << w.error();
    for (std::size_t i = 0; i < frames.size(); ++i) {
      ASSERT_TRUE(w->write(frames[i], i % 2 ? "can0" : "vcan12"));
    }
    ASSERT_TRUE(w->close());
  }
  auto reader = CandumpReader::open(path);
  ASSERT_TRUE(reader);
  CandumpRecord rec;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto r = reader->next(rec);
    ASSERT_TRUE(r) << r.error();
    ASSERT_TRUE(*r);
    ASSERT_TRUE(same_content(rec.frame, frames[i])) << "line " << rec.line;
    ASSERT_EQ(rec.frame.stamp_ns, frames[i].stamp_ns);
    ASSERT_EQ(rec.interface, i % 2 ? "can0" : "vcan12");
  }
  const auto end = reader->next(rec);
  ASSERT_TRUE(end);
  EXPECT_FALSE(*end);
  std::filesystem::remove(path);
}

TEST(Candump, ImuStreamThroughALogFile) {
  // Simulated 100 Hz ARI + ACCS from SA 0x80 -> log -> reader -> assembler: the samples equal the
  // written values within the J1939 resolution.
  std::mt19937 rng(5);
  std::normal_distribution<double> rate_dps(0.0, 30.0);
  std::normal_distribution<double> acc(0.0, 3.0);
  const std::string path = temp_path("imu.log");
  std::vector<ImuSample> truth;
  {
    auto w = CandumpWriter::create(path);
    ASSERT_TRUE(w);
    for (int i = 0; i < 500; ++i) {
      const StampNs t = 1'700'000'000'000'000'000 + i * 10'000'000LL;
      J1939AngularRate ari;
      ari.rate_dps = {rate_dps(rng), rate_dps(rng), rate_dps(rng)};
      J1939Acceleration accs;
      accs.accel_mps2 = {acc(rng), acc(rng), 9.81 + acc(rng)};
      CanFrame fr;
      fr.extended = true;
      fr.dlc = 8;
      fr.id = encode_j1939_id({3, kPgnAngularRate, 0x80, kJ1939GlobalAddress}).value();
      encode_angular_rate(ari, std::span<std::uint8_t, 8>(fr.data));
      fr.stamp_ns = t;
      ASSERT_TRUE(w->write(fr, "can0"));
      CanFrame fa = fr;
      fa.id = encode_j1939_id({2, kPgnAcceleration, 0x80, kJ1939GlobalAddress}).value();
      encode_acceleration(accs, std::span<std::uint8_t, 8>(fa.data));
      fa.stamp_ns = t + 150'000;
      ASSERT_TRUE(w->write(fa, "can0"));
      ImuSample s;
      s.stamp_ns = t;
      s.gyro_radps = Eigen::Vector3d(ari.rate_dps[0], ari.rate_dps[1], ari.rate_dps[2]) *
                     (std::numbers::pi / 180.0);
      s.accel_mps2 = Eigen::Vector3d(accs.accel_mps2[0], accs.accel_mps2[1], accs.accel_mps2[2]);
      truth.push_back(s);
    }
    ASSERT_TRUE(w->close());
  }
  auto reader = CandumpReader::open(path);
  ASSERT_TRUE(reader);
  CanImuAssembler a({});
  CandumpRecord rec;
  std::size_t n = 0;
  while (true) {
    const auto r = reader->next(rec);
    ASSERT_TRUE(r) << r.error();
    if (!*r) break;
    if (const auto s = a.push(rec.frame)) {
      ASSERT_LT(n, truth.size());
      EXPECT_EQ(s->imu.stamp_ns, truth[n].stamp_ns);
      EXPECT_LE((s->imu.gyro_radps - truth[n].gyro_radps).cwiseAbs().maxCoeff(),
                0.5 / 128.0 * std::numbers::pi / 180.0 + 1e-12);
      EXPECT_LE((s->imu.accel_mps2 - truth[n].accel_mps2).cwiseAbs().maxCoeff(), 0.005 + 1e-9);
      ++n;
    }
  }
  EXPECT_EQ(n, truth.size());
  EXPECT_EQ(a.counters().unpaired_rate + a.counters().unpaired_accel, 0u);
  std::filesystem::remove(path);
}

TEST(Candump, MutatedLinesNeverCrash) {
  std::mt19937 rng(12);
  const std::vector<std::string> seeds = {"(1700000000.123456) can0 18F02D80#0102030405060708",
                                          "(1.000000) can0 7FF#R8",
                                          "(1.000001) can0 20000004#0010000000000000"};
  std::uniform_int_distribution<int> byte(0, 255);
  std::size_t parsed = 0;
  for (int i = 0; i < 30000; ++i) {
    std::string line = seeds[static_cast<std::size_t>(i) % seeds.size()];
    const std::size_t cut = std::uniform_int_distribution<std::size_t>(0, line.size())(rng);
    line.resize(cut);
    const int flips = std::uniform_int_distribution<int>(0, 3)(rng);
    for (int k = 0; k < flips && !line.empty(); ++k) {
      line[std::uniform_int_distribution<std::size_t>(0, line.size() - 1)(rng)] =
          static_cast<char>(byte(rng));
    }
    CanFrame f;
    std::string_view iface;
    if (parse_candump_line(line, f, iface)) {
      ++parsed;
      ASSERT_LE(f.dlc, 8);
      ASSERT_LE(f.id, kExtendedIdMask);
      ASSERT_GE(f.stamp_ns, 0);
    }
  }
  EXPECT_GT(parsed, 0u);
}

}  // namespace
}  // namespace liod::drivers::can
