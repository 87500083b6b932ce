/// @file test_hesai.cpp
/// Hesai decoder: model names, correction CSVs (vendor files + malformed input), timing formulas,
/// date fields, nebula reference clouds of PandarXT32 / XT16 / Pandar64 / Pandar40P / QT64,
/// stream counters, PandarXT32 encoder round trip, truncation / bit-flip robustness.

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>

#include "liod/drivers/hesai/hesai.hpp"
#include "liod/drivers/io/pcap_reader.hpp"

namespace hs = liod::drivers::hesai;
using liod::StampNs;

namespace {

const std::string kNebula = std::string(LIOD_REAL_DATA_DIR) + "/nebula/src/nebula_hesai/";
const std::string kNebulaCalib = kNebula + "nebula_hesai_decoders/calibration/";
const std::string kTruth = kNebula + "nebula_hesai/test_resources/decoder_ground_truth/";
const std::string kSdk = std::string(LIOD_REAL_DATA_DIR) + "/hesai-sdk2/correction/";
const std::string kSdkAngle = kSdk + "angle_correction/";
const std::string kSdkFire = kSdk + "firetime_correction/";

bool exists(const std::string& p) {
  return std::filesystem::exists(p);
}

struct Capture {
  std::vector<std::vector<std::uint8_t>> payloads;
  std::vector<StampNs> capture_ns;
};

Capture read_capture(const std::string& path) {
  Capture c;
  auto reader = liod::drivers::io::PcapReader::open(path);
  if (!reader) return c;
  liod::drivers::io::UdpDatagram d;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    c.payloads.emplace_back(d.payload.begin(), d.payload.end());
    c.capture_ns.push_back(d.capture_ns);
  }
  return c;
}

struct Xyz {
  float x, y, z;
};

/// x y z of a binary PCD whose first fields are x y z (test-only reader).
std::vector<Xyz> read_pcd_xyz(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::string line;
  std::size_t points = 0, stride = 0;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "SIZE") {
      std::size_t s = 0;
      while (ls >> s) stride += s;
    } else if (key == "POINTS") {
      ls >> points;
    } else if (key == "DATA") {
      break;
    }
  }
  std::vector<char> buf(points * stride);
  in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
  std::vector<Xyz> out(points);
  for (std::size_t i = 0; i < points; ++i) std::memcpy(&out[i], buf.data() + i * stride, 12);
  return out;
}

/// One nebula reference case: the bag (as pcap), its .pcd, the calibration and decoder
/// parameters of nebula's hesai_ros_decoder_test_main.cpp TEST_CONFIGS (return mode "Dual",
/// cut 0 deg, FoV 0..360, dual_return_distance_threshold 0.1).
struct RefCase {
  hs::Model model;
  std::string dir, bag, pcd, calib;
  double min_range_m, max_range_m;
  std::string pcap() const { return kTruth + dir + "/" + bag + "/" + bag + "_0_extracted.pcap"; }
  std::string pcd_path() const { return kTruth + dir + "/" + pcd + ".pcd"; }
  StampNs pcd_stamp() const { return std::stoll(pcd); }
};

const std::vector<RefCase>& ref_cases() {
  static const std::vector<RefCase> cases = {
      {hs::Model::kPandarXT32, "xt32", "1673400677802009732", "1673400678101968885",
       "PandarXT32.csv", 0.05, 120.0},
      {hs::Model::kPandarXT16, "xt16", "1732848127890747768", "1732848128093928016",
       "PandarXT16.csv", 0.05, 120.0},
      {hs::Model::kPandar64, "64", "1673403880599376836", "1673403880898440686", "Pandar64.csv",
       0.3, 200.0},
      {hs::Model::kPandar40P, "40p", "1673400149412331409", "1673400149711850138", "Pandar40P.csv",
       0.3, 200.0},
      {hs::Model::kPandarQT64, "qt64", "1673401195788312575", "1673401196087570870",
       "PandarQT64.csv", 0.1, 60.0},
  };
  return cases;
}

hs::Calibration nebula_calibration(const RefCase& rc) {
  auto angles = hs::load_angle_csv(kNebulaCalib + rc.calib);
  EXPECT_TRUE(angles.has_value()) << angles.error();
  auto cal = hs::make_calibration(rc.model, *angles, hs::default_firetime_correction(rc.model));
  EXPECT_TRUE(cal.has_value()) << cal.error();
  return *cal;
}

hs::Decoder nebula_decoder(const RefCase& rc) {
  hs::DecoderConfig cfg;
  cfg.model = rc.model;
  cfg.min_range_m = rc.min_range_m;
  cfg.max_range_m = rc.max_range_m;
  return hs::Decoder(cfg, nebula_calibration(rc));
}

struct Comparison {
  std::size_t ours = 0, ref = 0;
  double max_err_m = 0.0;
};

template <typename P>
Comparison compare_in_order(const std::vector<P>& ours, const std::vector<Xyz>& ref) {
  Comparison c{ours.size(), ref.size(), 0.0};
  const std::size_t n = std::min(ours.size(), ref.size());
  for (std::size_t i = 0; i < n; ++i) {
    const double e = std::max({std::fabs(ours[i].x - ref[i].x), std::fabs(ours[i].y - ref[i].y),
                               std::fabs(ours[i].z - ref[i].z)});
    c.max_err_m = std::max(c.max_err_m, e);
  }
  return c;
}

/// Test-side model of tier4/nebula's 2024 Hesai scan cutting (hesai_decoder.hpp unpack /
/// convert_returns with angle_corrector_calibration_based.hpp, float-azimuth version), which
/// produced the Pandar64 / Pandar40P / PandarQT64 / PandarXT32 reference clouds: encoder emit
/// angle = cut - min offset, reset angle = cut - max offset (offsets rounded away from zero to
/// 0.01 deg); a point whose firing (or the previous one) lies in [reset, emit] and whose spatial
/// azimuth is in [cut, cut + 20 deg] goes to the next cloud; the cloud is swapped when a firing
/// passes the emit angle and published after the whole packet, so overlap points decoded after
/// the swap in the same packet stay in the published cloud.
class NebulaCutModel {
 public:
  explicit NebulaCutModel(const hs::Calibration& cal) {
    int lo = 1 << 30, hi = -(1 << 30);
    for (double off : cal.angles.azimuth_offset_deg) {
      const double v = static_cast<double>(static_cast<float>(off)) * 100.0;
      const int r = static_cast<int>(v < 0 ? std::floor(v) : std::ceil(v));
      lo = std::min(lo, r);
      hi = std::max(hi, r);
    }
    emit_ = (36000 - lo) % 36000;
    reset_ = (36000 - hi) % 36000;
  }

  /// Feeds one packet's points (decoder order); returns the published cloud, if any.
  std::optional<std::vector<hs::DecodedPoint>> feed(const std::vector<hs::DecodedPoint>& pts,
                                                    const hs::PacketInfo& info) {
    bool swapped = false;
    std::size_t k = 0;
    for (int g = 0; g < info.blocks; g += info.returns) {
      const int az = info.block_azimuth_cdeg[static_cast<std::size_t>(g)];
      const bool overlap = between(reset_, emit_, az) || between(reset_, emit_, last_);
      while (k < pts.size() && pts[k].block < g + info.returns) {
        const hs::DecodedPoint& p = pts[k++];
        const bool next = overlap && p.azimuth_deg >= 0.0F && p.azimuth_deg <= 20.0F;
        (next ? output_ : decode_).push_back(p);
      }
      if (between(last_, az, emit_, false)) {
        std::swap(decode_, output_);
        swapped = true;
      }
      last_ = az;
    }
    if (!swapped) return std::nullopt;
    std::vector<hs::DecodedPoint> out;
    std::swap(out, output_);
    return out;
  }

 private:
  static bool between(int start, int end, int a, bool start_inclusive = true) {
    if (start == end && start == a) return true;
    if (start == end) return true;
    if (!start_inclusive && a == start) return false;
    if (end < start) return a <= end || start <= a;
    return start <= a && a <= end;
  }

  int emit_ = 0, reset_ = 0, last_ = 0;
  std::vector<hs::DecodedPoint> decode_, output_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------
// Models, layouts, timing

TEST(HesaiModel, ParsesVendorNames) {
  EXPECT_EQ(hs::parse_model("PandarXT32").value(), hs::Model::kPandarXT32);
  EXPECT_EQ(hs::parse_model("PandarXT16").value(), hs::Model::kPandarXT16);
  EXPECT_EQ(hs::parse_model("Pandar64").value(), hs::Model::kPandar64);
  EXPECT_EQ(hs::parse_model("Pandar40P").value(), hs::Model::kPandar40P);
  EXPECT_EQ(hs::parse_model("PandarQT64").value(), hs::Model::kPandarQT64);
  const auto bad = hs::parse_model("PandarXT-32");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().find("PandarXT-32"), std::string::npos);
  EXPECT_EQ(hs::to_string(hs::Model::kPandar40P), "Pandar40P");
}

TEST(HesaiModel, LayoutSizesMatchSensorFormats) {
  // drivers/FORMATS.md §4.1: XT32 1080 with sequence; §4.2: Pandar64 1194 (+4 with sequence).
  EXPECT_EQ(hs::layout(hs::Model::kPandarXT32).size_with_sequence, 1080U);
  EXPECT_EQ(hs::layout(hs::Model::kPandar64).size_without_sequence, 1194U);
  EXPECT_EQ(hs::layout(hs::Model::kPandar64).size_with_sequence, 1198U);
  // Real captures: XT16 568, Pandar40P 1262 (no sequence), QT64 1072 bytes.
  EXPECT_EQ(hs::layout(hs::Model::kPandarXT16).size_with_sequence, 568U);
  EXPECT_EQ(hs::layout(hs::Model::kPandar40P).size_without_sequence, 1262U);
  EXPECT_EQ(hs::layout(hs::Model::kPandarQT64).size_with_sequence, 1072U);
  EXPECT_EQ(hs::returns_of(0x37), 1);
  EXPECT_EQ(hs::returns_of(0x39), 2);
  EXPECT_EQ(hs::returns_of(0x3D), 0);  // triple return: not produced by these models
  EXPECT_EQ(hs::returns_of(0x00), 0);
}

TEST(HesaiTiming, Xt32OffsetsFollowTheFactSheetFormula) {
  // drivers/FORMATS.md §4.1: 5632 - 50000 floor((8 - b - 1) / n) + 368 + 1512 c [ns].
  const auto cal = hs::default_calibration(hs::Model::kPandarXT32);
  ASSERT_TRUE(cal.has_value());
  for (int n = 1; n <= 2; ++n) {
    for (int b = 0; b < 8; ++b) {
      for (int c = 0; c < 32; ++c) {
        const int expected = 5632 - 50000 * ((8 - b - 1) / n) + 368 + 1512 * c;
        EXPECT_EQ(hs::point_offset_ns(*cal, n, b, c), expected) << n << " " << b << " " << c;
      }
    }
  }
}

TEST(HesaiTiming, Pandar64OffsetsFollowTheFactSheetFormulaAndVendorSheet) {
  const std::string path = kSdkFire + "Pandar64_Firetime Correction File.csv";
  if (!exists(path)) GTEST_SKIP() << "no " << path;
  const auto fire = hs::load_firetime_csv(path);
  ASSERT_TRUE(fire.has_value()) << fire.error();
  ASSERT_EQ(fire->firetime_us.size(), 64U);
  // Built-in table equals the vendor sheet.
  const auto builtin = hs::default_firetime_correction(hs::Model::kPandar64);
  for (std::size_t c = 0; c < 64; ++c)
    EXPECT_DOUBLE_EQ(builtin.firetime_us[c], fire->firetime_us[c]);
  hs::AngleCorrection angles{std::vector<double>(64, 0.0), std::vector<double>(64, 0.0)};
  const auto cal = hs::make_calibration(hs::Model::kPandar64, angles, *fire);
  ASSERT_TRUE(cal.has_value());
  // drivers/FORMATS.md §4.2: -42580 - 55560 floor((6 - b - 1) / n) + per-channel table [ns].
  for (int n = 1; n <= 2; ++n) {
    for (int b = 0; b < 6; ++b) {
      for (int c = 0; c < 64; ++c) {
        const long expected = -42580 - 55560 * ((6 - b - 1) / n) +
                              std::lround(fire->firetime_us[static_cast<std::size_t>(c)] * 1000);
        EXPECT_EQ(hs::point_offset_ns(*cal, n, b, c), expected);
      }
    }
  }
}

TEST(HesaiTiming, BuiltInFiretimesEqualTheVendorSheets) {
  const std::vector<std::pair<hs::Model, std::string>> sheets = {
      {hs::Model::kPandarXT32, "PandarXT-32_Firetime Correction File.csv"},
      {hs::Model::kPandarXT16, "PandarXT-16_Firetime Correction File.csv"},
      {hs::Model::kPandar40P, "Pandar40P_Firetime Correction File.csv"},
      {hs::Model::kPandarQT64, "PandarQT_Firetime Correction File.csv"},
  };
  for (const auto& [model, file] : sheets) {
    if (!exists(kSdkFire + file)) GTEST_SKIP() << "no " << file;
    const auto fire = hs::load_firetime_csv(kSdkFire + file);
    ASSERT_TRUE(fire.has_value()) << fire.error();
    const auto builtin = hs::default_firetime_correction(model);
    ASSERT_EQ(fire->firetime_us.size(), builtin.firetime_us.size()) << file;
    for (std::size_t c = 0; c < builtin.firetime_us.size(); ++c) {
      EXPECT_NEAR(builtin.firetime_us[c], fire->firetime_us[c], 1e-9) << file << " ch " << c + 1;
    }
  }
}

TEST(HesaiTiming, DateFieldsToUtc) {
  using namespace std::chrono;
  // 2019-07-25 03:19:29 (year byte 119 = 1900 + 119) + 618141 us, as in the XT32 capture.
  const std::uint8_t xt_date[6] = {119, 7, 25, 3, 19, 29};
  StampNs t = 0;
  ASSERT_TRUE(hs::packet_time_ns(xt_date, 618141, t));
  const auto expected =
      sys_days{year{2019} / 7 / 25} + hours{3} + minutes{19} + seconds{29} + microseconds{618141};
  EXPECT_EQ(t, duration_cast<nanoseconds>(expected.time_since_epoch()).count());
  // Pandar40P year byte 17 = 2000 + 17; leap day.
  const std::uint8_t p40_date[6] = {24, 2, 29, 23, 59, 59};
  ASSERT_TRUE(hs::packet_time_ns(p40_date, 0, t));
  const auto leap = sys_days{year{2024} / 2 / 29} + hours{23} + minutes{59} + seconds{59};
  EXPECT_EQ(t, duration_cast<nanoseconds>(leap.time_since_epoch()).count());
  // Zero year byte: bytes 1..5 are big-endian seconds since the epoch.
  const std::uint8_t secs[6] = {0, 0, 0x65, 0x00, 0x00, 0x01};
  ASSERT_TRUE(hs::packet_time_ns(secs, 5, t));
  EXPECT_EQ(t, 0x65000001LL * liod::kNsPerSecond + 5000);
  const std::uint8_t bad_day[6] = {123, 2, 30, 0, 0, 0};
  EXPECT_FALSE(hs::packet_time_ns(bad_day, 0, t));
  const std::uint8_t bad_month[6] = {123, 13, 1, 0, 0, 0};
  EXPECT_FALSE(hs::packet_time_ns(bad_month, 0, t));
  EXPECT_FALSE(hs::packet_time_ns(xt_date, 1'000'000, t));
}

// ---------------------------------------------------------------------------------------------
// Correction files

TEST(HesaiCorrection, VendorAndNebulaFilesParse) {
  const std::vector<std::tuple<hs::Model, std::string, std::string>> files = {
      {hs::Model::kPandarXT32, kSdkAngle + "PandarXT_Angle Correction File.csv",
       kNebulaCalib + "PandarXT32.csv"},
      {hs::Model::kPandarXT16, kSdkAngle + "PandarXT-16_Angle Correction File.csv",
       kNebulaCalib + "PandarXT16.csv"},
      {hs::Model::kPandar64, kSdkAngle + "Pandar64_Angle Correction File.csv",
       kNebulaCalib + "Pandar64.csv"},
      {hs::Model::kPandar40P, kSdkAngle + "Pandar40P_Angle Correction File.csv",
       kNebulaCalib + "Pandar40P.csv"},
      {hs::Model::kPandarQT64, kSdkAngle + "PandarQT_Angle Correction File.csv",
       kNebulaCalib + "PandarQT64.csv"},
  };
  for (const auto& [model, sdk, neb] : files) {
    for (const std::string& path : {sdk, neb}) {
      if (!exists(path)) GTEST_SKIP() << "no " << path;
      const auto a = hs::load_angle_csv(path);
      ASSERT_TRUE(a.has_value()) << a.error();
      const auto cal = hs::make_calibration(model, *a, hs::default_firetime_correction(model));
      ASSERT_TRUE(cal.has_value()) << cal.error();
      // Ring 0 is the lowest beam, the highest ring the highest one.
      std::size_t lowest = 0, highest = 0;
      for (std::size_t c = 0; c < a->elevation_deg.size(); ++c) {
        if (a->elevation_deg[c] < a->elevation_deg[lowest]) lowest = c;
        if (a->elevation_deg[c] > a->elevation_deg[highest]) highest = c;
      }
      EXPECT_EQ(cal->rings[lowest], 0) << path;
      EXPECT_EQ(cal->rings[highest], a->elevation_deg.size() - 1) << path;
    }
  }
  // Spot values from the files: nebula PandarXT32.csv channel 1 = 14.972363, 0.082385;
  // QT sheet channel 64 elevation.
  const auto xt = hs::load_angle_csv(kNebulaCalib + "PandarXT32.csv");
  ASSERT_TRUE(xt.has_value());
  EXPECT_DOUBLE_EQ(xt->elevation_deg[0], 14.972363);
  EXPECT_DOUBLE_EQ(xt->azimuth_offset_deg[0], 0.082385);
}

TEST(HesaiCorrection, DefaultsExistOnlyForGenericSheets) {
  EXPECT_TRUE(hs::default_calibration(hs::Model::kPandarXT32).has_value());
  EXPECT_TRUE(hs::default_calibration(hs::Model::kPandarXT16).has_value());
  const auto p64 = hs::default_calibration(hs::Model::kPandar64);
  ASSERT_FALSE(p64.has_value());
  EXPECT_NE(p64.error().find("Pandar64"), std::string::npos);
  const auto xt = hs::default_angle_correction(hs::Model::kPandarXT32);
  EXPECT_DOUBLE_EQ(xt->elevation_deg.front(), 15.0);  // drivers/FORMATS.md §4.1: +15 .. -16 deg
  EXPECT_DOUBLE_EQ(xt->elevation_deg.back(), -16.0);
}

TEST(HesaiCorrection, MalformedAngleFilesFailCleanly) {
  struct Bad {
    std::string text, expect;
  };
  const std::vector<Bad> bad = {
      {"", "no channel rows"},
      {"Channel,Elevation,Azimuth\r\n", "no channel rows"},
      {"Channel,Elevation,Azimuth\n1,15,0\n2,14\n", "x.csv:3: expected 3 fields"},
      {"Channel,Elevation,Azimuth\n1,abc,0\n", "x.csv:2: field 'elevation'"},
      {"Channel,Elevation,Azimuth\n1,15,0.1.2\n", "x.csv:2: field 'azimuth'"},
      {"Channel,Elevation,Azimuth\n1,95,0\n", "field 'elevation'"},
      {"Channel,Elevation,Azimuth\n1,15,0\n3,13,0\n", "x.csv:3: field 'channel' is 3, expected 2"},
      {"Channel,Elevation,Azimuth\n1,15,0\nx,13,0\n", "field 'channel' is not an integer"},
      {"Channel,Elevation,Azimuth\n1,nan,0\n", "field 'elevation'"},
  };
  for (const Bad& b : bad) {
    const auto r = hs::parse_angle_csv(b.text, "x.csv");
    ASSERT_FALSE(r.has_value()) << b.text;
    EXPECT_NE(r.error().find(b.expect), std::string::npos) << r.error();
  }
  // Accepted variants: BOM, CRLF, blank lines, no trailing newline, no header.
  const auto ok = hs::parse_angle_csv(
      "\xEF\xBB\xBFLaser id,Elevation,Azimuth\r\n1,1.5,-0.5\r\n\r\n2,-2,0", "ok.csv");
  ASSERT_TRUE(ok.has_value()) << ok.error();
  EXPECT_EQ(ok->elevation_deg.size(), 2U);
  EXPECT_DOUBLE_EQ(ok->azimuth_offset_deg[0], -0.5);
  EXPECT_TRUE(hs::parse_angle_csv("1,1,1\n", "nohdr").has_value());
  // Channel count mismatch is caught by make_calibration.
  const auto cal = hs::make_calibration(hs::Model::kPandarXT32, *ok,
                                        hs::default_firetime_correction(hs::Model::kPandarXT32));
  ASSERT_FALSE(cal.has_value());
  EXPECT_NE(cal.error().find("2 channels, expected 32"), std::string::npos);
  EXPECT_FALSE(hs::load_angle_csv("/nonexistent/file.csv").has_value());
}

TEST(HesaiCorrection, MalformedFiretimeFilesFailCleanly) {
  struct Bad {
    std::string text, expect;
  };
  const std::vector<Bad> bad = {
      {"Channel,fire time(us)\n", "no channel rows"},
      {"Channel,fire time(us)\n1,2.5\n1,3.5\n", "f.csv:3: field 'channel' 1 appears twice"},
      {"Channel,fire time(us)\n1,2.5\n3,3.5\n", "channel 2 is missing"},
      {"Channel,fire time(us)\n1,2.5,7\n", "f.csv:2: expected 2 fields"},
      {"Channel,fire time(us)\n0,2.5\n", "field 'channel'"},
      {"Channel,fire time(us)\n1,fast\n", "f.csv:2: field 'firetime'"},
  };
  for (const Bad& b : bad) {
    const auto r = hs::parse_firetime_csv(b.text, "f.csv");
    ASSERT_FALSE(r.has_value()) << b.text;
    EXPECT_NE(r.error().find(b.expect), std::string::npos) << r.error();
  }
  // Rows in any order (the Pandar64 sheet is sorted by time).
  const auto ok =
      hs::parse_firetime_csv("Channel,fire time(\xCE\xBCs)\r\n2,-3.62\r\n1,-4.5\r\n", "ok");
  ASSERT_TRUE(ok.has_value()) << ok.error();
  EXPECT_DOUBLE_EQ(ok->firetime_us[0], -4.5);
  EXPECT_DOUBLE_EQ(ok->firetime_us[1], -3.62);
}

// ---------------------------------------------------------------------------------------------
// Real packets

TEST(HesaiDecoder, RealPacketHeaders) {
  for (const RefCase& rc : ref_cases()) {
    if (!exists(rc.pcap())) GTEST_SKIP() << "no " << rc.pcap();
    const Capture cap = read_capture(rc.pcap());
    ASSERT_FALSE(cap.payloads.empty()) << rc.pcap();
    const hs::Decoder dec = nebula_decoder(rc);
    std::vector<hs::DecodedPoint> pts;
    hs::PacketInfo first, info;
    ASSERT_EQ(dec.decode(cap.payloads.front(), pts, &first), hs::PacketStatus::kOk) << rc.dir;
    // The captures run dual return (0x39, QT64 0x3B) at 600 rpm; all but the 40P carry the
    // UDP sequence, which increases by one per packet.
    EXPECT_EQ(first.returns, 2) << rc.dir;
    EXPECT_EQ(first.return_mode, rc.model == hs::Model::kPandarQT64 ? 0x3B : 0x39) << rc.dir;
    EXPECT_NEAR(first.motor_rpm, 600, 3) << rc.dir;
    EXPECT_EQ(first.has_sequence, rc.model != hs::Model::kPandar40P) << rc.dir;
    const hs::PacketLayout& l = hs::layout(rc.model);
    const double period_ns = l.column_period_ns * l.blocks / 2;
    for (std::size_t i = 1; i < cap.payloads.size(); ++i) {
      pts.clear();
      ASSERT_EQ(dec.decode(cap.payloads[i], pts, &info), hs::PacketStatus::kOk) << rc.dir << i;
      if (info.has_sequence) {
        EXPECT_EQ(info.sequence, first.sequence + i) << rc.dir;
      }
      // Packet timestamps advance by the packet period (motor speed jitter < 1 %).
      EXPECT_NEAR(static_cast<double>(info.stamp_ns - first.stamp_ns) / static_cast<double>(i),
                  period_ns, 0.01 * period_ns)
          << rc.dir << " packet " << i;
      for (const hs::DecodedPoint& p : pts) {
        ASSERT_GE(p.range_m, rc.min_range_m);
        ASSERT_LE(p.range_m, rc.max_range_m);
        ASSERT_NEAR(std::sqrt(p.x * p.x + p.y * p.y + p.z * p.z), p.range_m, 1e-3);
      }
    }
  }
}

/// All five models: the ScanAssembler's sweep (per-channel cut at 0 deg) is nebula's reference
/// cloud, point by point in order.
TEST(HesaiReference, AssemblerMatchesNebulaAllModels) {
  for (const RefCase& rc : ref_cases()) {
    if (!exists(rc.pcap()) || !exists(rc.pcd_path())) GTEST_SKIP() << "no " << rc.pcap();
    const Capture cap = read_capture(rc.pcap());
    const std::vector<Xyz> ref = read_pcd_xyz(rc.pcd_path());
    ASSERT_GT(ref.size(), 10000U);
    hs::ScanAssembler asm_(nebula_decoder(rc));
    liod::LidarScan sweep, chosen;
    int completed = 0;
    for (std::size_t i = 0; i < cap.payloads.size(); ++i) {
      if (!asm_.push(cap.payloads[i], cap.capture_ns[i])) continue;
      asm_.take_sweep(sweep);
      ++completed;
      // nebula names the .pcd after the bag message that completed the cloud: the reference is
      // the last sweep completed by a packet captured at or before that time.
      if (cap.capture_ns[i] <= rc.pcd_stamp()) chosen = sweep;
    }
    EXPECT_EQ(completed, 4) << rc.dir;
    EXPECT_EQ(asm_.stats().lost, 0U);
    EXPECT_EQ(asm_.stats().duplicates, 0U);
    EXPECT_EQ(asm_.stats().reordered, 0U);
    EXPECT_EQ(asm_.stats().partial_sweeps, 1U);  // the first one
    // One turn at 600 rpm (100 ms) plus the time the rotor needs to cover the spread of the
    // channels' azimuth offsets (each channel is cut at its own spatial azimuth).
    const auto& off = nebula_calibration(rc).angles.azimuth_offset_deg;
    const double spread_deg =
        *std::max_element(off.begin(), off.end()) - *std::min_element(off.begin(), off.end());
    EXPECT_NEAR(static_cast<double>(chosen.end_ns - chosen.start_ns) * 1e-9,
                0.1 * (1.0 + spread_deg / 360.0), 0.0015)
        << rc.dir;
    const Comparison c = compare_in_order(chosen.points, ref);
    EXPECT_EQ(c.ours, c.ref) << rc.dir;
    EXPECT_LT(c.max_err_m, 1e-3) << rc.dir;
    RecordProperty(rc.dir + "_points", static_cast<int>(c.ours));
    std::printf("[ref] %s assembler: %zu / %zu points, max xyz error %.3g m\n", rc.dir.c_str(),
                c.ours, c.ref, c.max_err_m);
  }
}

/// Cross-check of the decoder alone: its points cut by the test-side model of nebula's 2024 cutting
/// equal the references too (XT16, whose offsets are all 0, was recorded with nebula's later cut,
/// for which the 2024 overlap window degenerates; the assembler test above covers it).
TEST(HesaiReference, DecoderPointsMatchNebulaWithItsCut) {
  for (const RefCase& rc : ref_cases()) {
    if (rc.model == hs::Model::kPandarXT16) continue;
    if (!exists(rc.pcap()) || !exists(rc.pcd_path())) GTEST_SKIP() << "no " << rc.pcap();
    const Capture cap = read_capture(rc.pcap());
    const std::vector<Xyz> ref = read_pcd_xyz(rc.pcd_path());
    const hs::Decoder dec = nebula_decoder(rc);
    NebulaCutModel cut(dec.calibration());
    std::vector<hs::DecodedPoint> pts, chosen;
    hs::PacketInfo info;
    for (std::size_t i = 0; i < cap.payloads.size(); ++i) {
      pts.clear();
      ASSERT_EQ(dec.decode(cap.payloads[i], pts, &info), hs::PacketStatus::kOk);
      auto cloud = cut.feed(pts, info);
      if (cloud && cap.capture_ns[i] <= rc.pcd_stamp()) chosen = std::move(*cloud);
    }
    const Comparison c = compare_in_order(chosen, ref);
    EXPECT_EQ(c.ours, c.ref) << rc.dir;
    EXPECT_LT(c.max_err_m, 1e-3) << rc.dir;
    std::printf("[ref] %s nebula-cut model: %zu / %zu points, max xyz error %.3g m\n",
                rc.dir.c_str(), c.ours, c.ref, c.max_err_m);
  }
}

// ---------------------------------------------------------------------------------------------
// Encoder, stream counters

namespace {

hs::Xt32EncodePacket random_xt32_packet(std::mt19937& rng, std::uint16_t first_azimuth_cdeg,
                                        hs::ReturnMode mode, StampNs stamp_ns,
                                        std::uint32_t sequence) {
  std::uniform_real_distribution<float> range(0.06F, 119.0F);
  std::uniform_int_distribution<int> refl(0, 255);
  std::bernoulli_distribution no_return(0.1);
  hs::Xt32EncodePacket pkt;
  pkt.return_mode = mode;
  pkt.stamp_ns = stamp_ns;
  pkt.sequence = sequence;
  const int returns = hs::returns_of(static_cast<std::uint8_t>(mode));
  constexpr int kColumnStepCdeg = 18;  // 0.18 deg per column at 600 rpm
  for (int b = 0; b < 8; ++b) {
    hs::Xt32EncodeBlock& blk = pkt.blocks[static_cast<std::size_t>(b)];
    blk.azimuth_cdeg =
        static_cast<std::uint16_t>((first_azimuth_cdeg + kColumnStepCdeg * (b / returns)) % 36000);
    for (std::size_t c = 0; c < 32; ++c) {
      blk.range_m[c] = no_return(rng) ? 0.0F : range(rng);
      blk.intensity[c] = static_cast<std::uint8_t>(refl(rng));
    }
  }
  return pkt;
}

}  // namespace

TEST(HesaiEncoder, Xt32RoundTrip) {
  std::mt19937 rng(7);
  const auto cal = hs::default_calibration(hs::Model::kPandarXT32);
  ASSERT_TRUE(cal.has_value());
  hs::DecoderConfig cfg;
  cfg.dual_return_distance_threshold_m = -1.0;  // keep both returns
  const hs::Decoder dec(cfg, *cal);
  std::vector<std::uint8_t> buf(hs::kXt32PacketSize);
  std::vector<hs::DecodedPoint> pts;
  for (hs::ReturnMode mode : {hs::ReturnMode::kStrongest, hs::ReturnMode::kLastStrongest}) {
    for (int trial = 0; trial < 20; ++trial) {
      const StampNs stamp = 1'700'000'000'123'456'000LL + trial * 1'000'000'037LL;
      const auto pkt = random_xt32_packet(rng, static_cast<std::uint16_t>(trial * 1777 % 36000),
                                          mode, stamp, 1000U + static_cast<std::uint32_t>(trial));
      ASSERT_TRUE(hs::encode_xt32_packet(pkt, buf));
      pts.clear();
      hs::PacketInfo info;
      ASSERT_EQ(dec.decode(buf, pts, &info), hs::PacketStatus::kOk);
      EXPECT_EQ(info.return_mode, static_cast<std::uint8_t>(mode));
      EXPECT_EQ(info.sequence, 1000U + static_cast<std::uint32_t>(trial));
      EXPECT_EQ(info.stamp_ns, (stamp + 500) / 1000 * 1000);
      EXPECT_EQ(info.motor_rpm, 600);
      std::size_t expected = 0;
      for (const auto& blk : pkt.blocks) {
        for (float r : blk.range_m) expected += (r > 0.0F) ? 1 : 0;
      }
      // Both returns of a dual pair survive unless they are bit-identical (random ranges never
      // are).
      ASSERT_EQ(pts.size(), expected);
      for (const hs::DecodedPoint& p : pts) {
        const hs::Xt32EncodeBlock& blk = pkt.blocks[p.block];
        EXPECT_NEAR(p.range_m, blk.range_m[p.channel], 0.002 + 1e-6);
        EXPECT_EQ(p.intensity, blk.intensity[p.channel]);
        EXPECT_EQ(p.block_azimuth_cdeg,
                  pkt.blocks[p.block / info.returns * info.returns].azimuth_cdeg);
        EXPECT_EQ(p.stamp_ns,
                  info.stamp_ns + hs::point_offset_ns(*cal, info.returns, p.block, p.channel));
        // Geometry: nominal elevation 15 - c deg, azimuth = block azimuth (offsets 0).
        const double el = std::asin(p.z / p.range_m) * 180.0 / std::numbers::pi;
        EXPECT_NEAR(el, 15.0 - p.channel, 1e-3);
        double az = std::atan2(p.x, p.y) * 180.0 / std::numbers::pi;
        if (az < 0) az += 360.0;
        EXPECT_NEAR(std::remainder(az - p.block_azimuth_cdeg * 0.01, 360.0), 0.0, 1e-3);
      }
    }
  }
}

TEST(HesaiEncoder, DualReturnKindsFollowTheBlockOrder) {
  const auto cal = hs::default_calibration(hs::Model::kPandarXT32);
  ASSERT_TRUE(cal.has_value());
  const hs::Decoder dec({}, *cal);
  std::vector<std::uint8_t> buf(hs::kXt32PacketSize);
  hs::Xt32EncodePacket pkt;
  pkt.stamp_ns = 1'700'000'000LL * liod::kNsPerSecond;
  for (int b = 0; b < 8; ++b) {
    auto& blk = pkt.blocks[static_cast<std::size_t>(b)];
    blk.azimuth_cdeg = static_cast<std::uint16_t>(b / 2 * 18);
    // Even blocks: 10 m, weak; odd blocks: 20 m, strong. Channel 1: both returns 5 cm apart
    // (below the 0.1 m dual threshold: only the second is kept). Channel 2: identical.
    blk.range_m[0] = b % 2 == 0 ? 10.0F : 20.0F;
    blk.intensity[0] = b % 2 == 0 ? 10 : 200;
    blk.range_m[1] = b % 2 == 0 ? 10.0F : 10.05F;
    blk.range_m[2] = 30.0F;
    blk.intensity[2] = 7;
  }
  std::vector<hs::DecodedPoint> pts;
  const auto kinds = [&](hs::ReturnMode mode, int channel) {
    pkt.return_mode = mode;
    EXPECT_TRUE(hs::encode_xt32_packet(pkt, buf));
    pts.clear();
    EXPECT_EQ(dec.decode(buf, pts), hs::PacketStatus::kOk);
    std::vector<std::pair<int, hs::ReturnKind>> out;
    for (const auto& p : pts) {
      if (p.channel == channel) out.emplace_back(p.block, p.kind);
    }
    return out;
  };
  using K = hs::ReturnKind;
  auto lsk = kinds(hs::ReturnMode::kLastStrongest, 0);
  ASSERT_EQ(lsk.size(), 8U);
  EXPECT_EQ(lsk[0], std::make_pair(0, K::kLast));
  EXPECT_EQ(lsk[1], std::make_pair(1, K::kStrongest));
  // XT sends the last return first in first+last mode (nebula flips the labels likewise).
  auto fl = kinds(hs::ReturnMode::kFirstLast, 0);
  EXPECT_EQ(fl[0], std::make_pair(0, K::kLast));
  EXPECT_EQ(fl[1], std::make_pair(1, K::kFirst));
  auto close = kinds(hs::ReturnMode::kLastStrongest, 1);
  ASSERT_EQ(close.size(), 4U);
  for (const auto& [block, kind] : close) EXPECT_EQ(block % 2, 1);
  auto same = kinds(hs::ReturnMode::kLastStrongest, 2);
  ASSERT_EQ(same.size(), 4U);
  auto single = kinds(hs::ReturnMode::kStrongest, 0);
  ASSERT_EQ(single.size(), 8U);
  EXPECT_EQ(single[0].second, K::kStrongest);
}

TEST(HesaiEncoder, RejectsInvalidInput) {
  std::vector<std::uint8_t> buf(hs::kXt32PacketSize);
  hs::Xt32EncodePacket pkt;
  pkt.stamp_ns = 1'700'000'000LL * liod::kNsPerSecond;
  EXPECT_TRUE(hs::encode_xt32_packet(pkt, buf));
  std::vector<std::uint8_t> small(hs::kXt32PacketSize - 1);
  EXPECT_FALSE(hs::encode_xt32_packet(pkt, small));
  auto bad = pkt;
  bad.blocks[3].azimuth_cdeg = 36000;
  EXPECT_FALSE(hs::encode_xt32_packet(bad, buf));
  bad = pkt;
  bad.distance_unit_mm = 0;
  EXPECT_FALSE(hs::encode_xt32_packet(bad, buf));
  bad = pkt;
  bad.stamp_ns = 946'684'799LL * liod::kNsPerSecond;  // 1999-12-31 23:59:59
  EXPECT_FALSE(hs::encode_xt32_packet(bad, buf));
}

namespace {

/// `turns` turns of single-return XT32 packets (1.44 deg per packet, 250 packets per turn).
std::vector<std::vector<std::uint8_t>> synthetic_turns(int turns, std::uint32_t first_seq = 0,
                                                       int gap_before = -1, StampNs gap_ns = 0) {
  std::mt19937 rng(11);
  std::vector<std::vector<std::uint8_t>> out;
  const StampNs t0 = 1'700'000'000LL * liod::kNsPerSecond;
  constexpr int kPacketsPerTurn = 250;
  constexpr StampNs kPacketNs = 400'000;  // 8 columns x 50 us
  for (int i = 0; i < turns * kPacketsPerTurn; ++i) {
    const auto az = static_cast<std::uint16_t>((i % kPacketsPerTurn) * 144 + 10);
    const StampNs gap = gap_before >= 0 && i >= gap_before ? gap_ns : 0;
    const auto pkt =
        random_xt32_packet(rng, az, hs::ReturnMode::kStrongest, t0 + i * kPacketNs + gap,
                           first_seq + static_cast<std::uint32_t>(i));
    std::vector<std::uint8_t> buf(hs::kXt32PacketSize);
    EXPECT_TRUE(hs::encode_xt32_packet(pkt, buf));
    out.push_back(std::move(buf));
  }
  return out;
}

hs::ScanAssembler xt32_assembler(double cut_deg = 0.0) {
  hs::ScanAssemblerConfig cfg;
  cfg.cut_azimuth_deg = cut_deg;
  return hs::ScanAssembler(hs::Decoder({}, *hs::default_calibration(hs::Model::kPandarXT32)), cfg);
}

}  // namespace

TEST(HesaiAssembler, SweepsCoverOneTurnAtTheCutAngle) {
  const auto pkts = synthetic_turns(4);
  for (double cut : {0.0, 90.0, 271.5}) {
    auto a = xt32_assembler(cut);
    liod::LidarScan scan;
    std::vector<liod::LidarScan> sweeps;
    for (const auto& p : pkts) {
      if (a.push(p, 0)) {
        a.take_sweep(scan);
        sweeps.push_back(scan);
        EXPECT_EQ(a.sweep_partial(), sweeps.size() == 1) << cut;
      }
    }
    ASSERT_EQ(sweeps.size(), cut == 0.0 ? 3U : 4U) << cut;
    for (std::size_t s = 1; s < sweeps.size(); ++s) {
      const liod::LidarScan& sw = sweeps[s];
      // Full turn: 250 packets x 8 columns of 32 channels, 10 % without return.
      EXPECT_NEAR(static_cast<double>(sw.points.size()), 250.0 * 8 * 32 * 0.9,
                  250.0 * 8 * 32 * 0.02);
      double min_phase = 1e9, max_phase = -1e9;
      std::uint32_t max_offset = 0;
      for (const liod::LidarPoint& p : sw.points) {
        double az = std::atan2(p.x, p.y) * 180.0 / std::numbers::pi - cut;
        az = std::fmod(az + 720.0, 360.0);
        min_phase = std::min(min_phase, az);
        max_phase = std::max(max_phase, az);
        max_offset = std::max(max_offset, p.offset_ns);
      }
      EXPECT_LT(min_phase, 1.5) << cut;
      EXPECT_GT(max_phase, 358.5) << cut;
      // One turn at 10 Hz: offsets span ~100 ms.
      EXPECT_NEAR(max_offset * 1e-9, 0.1, 0.002);
      EXPECT_EQ(sw.end_ns - sw.start_ns, max_offset);
    }
    liod::LidarScan rest;
    EXPECT_TRUE(a.flush(rest));
    EXPECT_TRUE(a.sweep_partial());
    const auto& st = a.stats();
    EXPECT_EQ(st.packets, pkts.size());
    EXPECT_EQ(st.lost + st.duplicates + st.reordered + st.malformed, 0U);
  }
}

TEST(HesaiAssembler, CountsLostDuplicatedReorderedAndMalformed) {
  auto pkts = synthetic_turns(3, 0xFFFFFF00U);  // sequence wraps around 2^32
  auto a = xt32_assembler();
  liod::LidarScan scan;
  int sweeps = 0, partial = 0;
  for (std::size_t i = 0; i < pkts.size(); ++i) {
    if (i == 300) continue;  // lost (second turn)
    if (i == 450) {
      const hs::ScanAssembler::Status late = a.push(pkts[i - 10], 0);
      ASSERT_FALSE(late);
      EXPECT_EQ(late.verdict, liod::drivers::PacketVerdict::kReordered);
    }
    if (i == 500) {
      std::vector<std::uint8_t> cut(pkts[i].begin(), pkts[i].end() - 1);
      const hs::ScanAssembler::Status bad = a.push(cut, 0);
      ASSERT_FALSE(bad);
      EXPECT_EQ(bad.verdict, liod::drivers::PacketVerdict::kMalformed);
      EXPECT_EQ(bad.packet, hs::PacketStatus::kWrongSize);
    }
    if (a.push(pkts[i], 0)) {
      a.take_sweep(scan);
      ++sweeps;
      partial += a.sweep_partial() ? 1 : 0;
    }
    if (i == 400) {
      const hs::ScanAssembler::Status dup = a.push(pkts[i], 0);
      EXPECT_FALSE(dup);
      EXPECT_EQ(dup.verdict, liod::drivers::PacketVerdict::kDuplicate);
    }
  }
  const auto& st = a.stats();
  EXPECT_EQ(st.lost, 1U);
  EXPECT_EQ(st.duplicates, 1U);
  EXPECT_EQ(st.reordered, 1U);
  EXPECT_EQ(st.malformed, 1U);
  EXPECT_EQ(sweeps, 2);
  EXPECT_EQ(partial, 2);  // the first, and the second with the lost packet
  EXPECT_EQ(st.partial_sweeps, 2U);
}

TEST(HesaiAssembler, StalledStreamEndsTheSweep) {
  // 5 s pause in the middle of the second turn (sequence continuous).
  const auto pkts = synthetic_turns(4, 0, 375, 5 * liod::kNsPerSecond);
  auto a = xt32_assembler();
  liod::LidarScan scan;
  std::vector<std::pair<std::size_t, bool>> sweeps;  // points, partial
  for (const auto& p : pkts) {
    if (a.push(p, 0)) {
      a.take_sweep(scan);
      EXPECT_LT(scan.end_ns - scan.start_ns, 110'000'000) << sweeps.size();
      sweeps.emplace_back(scan.points.size(), a.sweep_partial());
    }
  }
  // Sweeps: the first turn (partial: the stream's first), packets 250..374 ended by the gap,
  // 375..499 (partial: the stream restarted mid-turn), then the full turn 500..749.
  ASSERT_EQ(sweeps.size(), 4U);
  EXPECT_TRUE(sweeps[0].second);
  EXPECT_TRUE(sweeps[1].second);
  EXPECT_TRUE(sweeps[2].second);
  EXPECT_FALSE(sweeps[3].second);
  for (std::size_t k : {1U, 2U}) {
    EXPECT_NEAR(static_cast<double>(sweeps[k].first), 125 * 8 * 32 * 0.9, 125 * 8 * 32 * 0.03);
  }
  EXPECT_NEAR(static_cast<double>(sweeps[3].first), 250 * 8 * 32 * 0.9, 250 * 8 * 32 * 0.03);
  EXPECT_EQ(a.stats().lost, 0U);
  EXPECT_EQ(a.stats().partial_sweeps, 3U);
}

TEST(HesaiAssembler, TimestampChecksWithoutSequence) {
  const RefCase& rc = ref_cases()[3];
  ASSERT_EQ(rc.model, hs::Model::kPandar40P);
  if (!exists(rc.pcap())) GTEST_SKIP() << "no " << rc.pcap();
  const Capture cap = read_capture(rc.pcap());
  hs::ScanAssembler a(nebula_decoder(rc));
  liod::LidarScan scan;
  for (std::size_t i = 0; i < cap.payloads.size(); ++i) {
    if (i == 100 || i == 101) continue;  // two lost
    if (i == 200) {
      EXPECT_FALSE(a.push(cap.payloads[i - 2], 0));  // reordered
    }
    if (a.push(cap.payloads[i], 0)) a.take_sweep(scan);
    if (i == 300) {
      EXPECT_FALSE(a.push(cap.payloads[i], 0));  // duplicate
    }
  }
  EXPECT_EQ(a.stats().lost, 2U);
  EXPECT_EQ(a.stats().reordered, 1U);
  EXPECT_EQ(a.stats().duplicates, 1U);
  EXPECT_EQ(a.stats().sweeps, 4U);
}

// ---------------------------------------------------------------------------------------------
// Robustness

TEST(HesaiRobustness, TruncationsAndBitFlipsOfRealPackets) {
  std::mt19937 rng(1234);
  for (const RefCase& rc : ref_cases()) {
    if (!exists(rc.pcap())) GTEST_SKIP() << "no " << rc.pcap();
    const Capture cap = read_capture(rc.pcap());
    const hs::Decoder dec = nebula_decoder(rc);
    hs::ScanAssembler a(nebula_decoder(rc));
    std::vector<hs::DecodedPoint> pts;
    std::uniform_int_distribution<std::size_t> pick(0, cap.payloads.size() - 1);
    liod::LidarScan scan;
    int ok = 0, rejected = 0;
    for (int trial = 0; trial < 600; ++trial) {
      std::vector<std::uint8_t> pkt = cap.payloads[pick(rng)];
      const std::size_t full = pkt.size();
      if (trial % 3 == 0) {
        pkt.resize(std::uniform_int_distribution<std::size_t>(0, full - 1)(rng));
      } else {
        const int flips = 1 + trial % 8;
        for (int f = 0; f < flips; ++f) {
          pkt[std::uniform_int_distribution<std::size_t>(0, full - 1)(rng)] ^=
              static_cast<std::uint8_t>(1U << (rng() % 8));
        }
      }
      pts.clear();
      const hs::PacketStatus st = dec.decode(pkt, pts);
      if (pkt.size() != full && !(pkt.size() + 4 == full)) {
        EXPECT_EQ(st, hs::PacketStatus::kWrongSize);
      }
      if (st == hs::PacketStatus::kOk) {
        ++ok;
        for (const hs::DecodedPoint& p : pts) {
          ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
          ASSERT_GE(p.range_m, rc.min_range_m);
          ASSERT_LE(p.range_m, rc.max_range_m);
          ASSERT_LT(p.channel, hs::layout(rc.model).channels);
        }
      } else {
        ++rejected;
        EXPECT_TRUE(pts.empty());
      }
      if (a.push(pkt, 0)) a.take_sweep(scan);
    }
    EXPECT_GT(ok, 0) << rc.dir;
    EXPECT_GT(rejected, 200) << rc.dir;
    EXPECT_EQ(a.stats().malformed + a.stats().packets + a.stats().duplicates + a.stats().reordered,
              600U);
  }
}
