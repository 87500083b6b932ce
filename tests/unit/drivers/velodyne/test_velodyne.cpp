/// @file test_velodyne.cpp
/// Velodyne decoder: calibration, timing formulas, synthetic packets, nebula reference clouds
/// (VLP-16 dual, VLP-32C strongest), mrpt captures (HDL-32E, VLP-16 + position packets), fuzz.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"

namespace vel = liod::drivers::velodyne;
using liod::StampNs;

namespace {

const std::string kNebula = std::string(LIOD_REAL_DATA_DIR) + "/nebula/src/nebula_velodyne/";
const std::string kNebulaCalib = kNebula + "nebula_velodyne_decoders/calibration/";
const std::string kNebulaTruth = kNebula + "nebula_velodyne/test_resources/decoder_ground_truth/";
const std::string kMrpt = std::string(LIOD_REAL_DATA_DIR) + "/mrpt/modules/mrpt_data/tests/";
constexpr std::uint16_t kDataPort = 2368;
constexpr std::uint16_t kPositionPort = 8308;

bool exists(const std::string& p) {
  return std::filesystem::exists(p);
}

struct UdpPayload {
  StampNs pcap_ns = 0;  ///< capture time [ns since epoch]
  std::uint16_t dst_port = 0;
  std::vector<std::uint8_t> data;
};

/// Every UDP datagram of `path` in file order, read with the product pcap reader; empty when the
/// file is missing or unreadable.
std::vector<UdpPayload> read_udp_payloads(const std::string& path) {
  std::vector<UdpPayload> out;
  auto reader = liod::drivers::io::PcapReader::open(path);
  if (!reader) return out;
  liod::drivers::io::UdpDatagram d;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    out.push_back({d.capture_ns, d.destination_port,
                   std::vector<std::uint8_t>(d.payload.begin(), d.payload.end())});
  }
  return out;
}

struct Xyz {
  float x, y, z;
};

/// x y z of a binary PCD file (test-only reader; fields x y z first).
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

/// Test-side model of tier4/nebula's scan cutting (velodyne_scan_decoder.hpp
/// check_and_handle_scan_complete, vlp16/vlp32 get_pointcloud / reset_overflow) over our decoded
/// points: whole packets are cut where the phased first/last block azimuth wraps, trailing points
/// less than 90 deg past the phase move into the next cloud, plus nebula's FOV filter. (The
/// reference clouds of the snapshot need the 90 deg window; an older nebula version compared
/// integer degrees with pi/2 and moved only [0, 2) deg.)
class NebulaCutModel {
 public:
  NebulaCutModel(double phase_deg, int fov_min_deg, int fov_max_deg, bool vlp16)
      : phase_deg_(phase_deg),
        phase_cdeg_(static_cast<std::uint32_t>(std::lround(phase_deg * 100))),
        min_(fov_min_deg * 100),
        max_(fov_max_deg * 100),
        vlp16_(vlp16) {}

  std::optional<std::vector<vel::DecodedPoint>> feed(const std::vector<std::uint8_t>& pkt,
                                                     const std::vector<vel::DecodedPoint>& pts,
                                                     double packet_s) {
    if (has_scanned_) {
      processed_ = 0;
      scan_.clear();
      reset_overflow(packet_s);
    }
    has_scanned_ = false;
    ++processed_;
    const std::uint32_t first = pkt[2] | pkt[3] << 8;
    const std::uint32_t last = pkt[1102] | pkt[1103] << 8;
    const std::uint32_t fp = (36000 + first - phase_cdeg_) % 36000;
    const std::uint32_t lp = (36000 + last - phase_cdeg_) % 36000;
    has_scanned_ = processed_ > 1 && (lp < fp || fp < prev_first_);
    prev_first_ = fp;
    if (scan_ts_ < 0) scan_ts_ = packet_s;
    for (const vel::DecodedPoint& p : pts) {
      if (!in_fov(p)) continue;
      last_block_ts_ = packet_s;
      Entry e{p, static_cast<std::uint32_t>(
                     std::max(0.0, packet_s - scan_ts_ + 1e-9 * p.packet_offset_ns) * 1e9)};
      scan_.push_back(e);
    }
    if (!has_scanned_) return std::nullopt;
    const double phase = phase_deg_ * std::numbers::pi / 180.0;
    while (!scan_.empty()) {
      const double az = azimuth_rad(scan_.back().p);
      const double diff = std::fmod(2 * std::numbers::pi + az - phase, 2 * std::numbers::pi);
      if (!(diff < std::numbers::pi / 2)) break;
      overflow_.push_back(scan_.back());
      scan_.pop_back();
    }
    std::vector<vel::DecodedPoint> out;
    for (const Entry& e : scan_) out.push_back(e.p);
    return out;
  }

 private:
  struct Entry {
    vel::DecodedPoint p;
    std::uint32_t time_ns;
  };
  double azimuth_rad(const vel::DecodedPoint& p) const {
    const std::uint16_t cdeg = vlp16_ ? p.azimuth_cdeg : p.block_azimuth_cdeg;
    return static_cast<double>(static_cast<float>(0.01 * cdeg * std::numbers::pi / 180.0));
  }
  bool in_fov(const vel::DecodedPoint& p) const {
    const int block = p.block_azimuth_cdeg;
    if (vlp16_) {
      const bool block_ok = (min_ < max_ && block >= min_ && block <= max_) || min_ > max_;
      const int c = p.azimuth_cdeg;
      const bool point_ok =
          (min_ < max_ && c >= min_ && c <= max_) || (min_ > max_ && (c <= max_ || c >= min_));
      return block_ok && point_ok;
    }
    return (min_ < max_ && block >= min_ && block <= max_) ||
           (min_ > max_ && (block <= max_ || block >= min_));
  }
  void reset_overflow(double packet_s) {
    if (overflow_.empty()) {
      scan_ts_ = -1;
      return;
    }
    const double last_overflow = scan_ts_ + 1e-9 * overflow_.back().time_ns;
    if (packet_s - last_overflow > 0.05) {
      scan_ts_ = -1;
      overflow_.clear();
      return;
    }
    while (!overflow_.empty()) {
      scan_.push_back(overflow_.back());
      overflow_.pop_back();
    }
    scan_ts_ = last_block_ts_;
  }

  double phase_deg_;
  std::uint32_t phase_cdeg_;
  int min_, max_;
  bool vlp16_;
  bool has_scanned_ = false;
  std::size_t processed_ = 0;
  std::uint32_t prev_first_ = 0;
  double scan_ts_ = -1;
  double last_block_ts_ = 0;
  std::vector<Entry> scan_, overflow_;
};

struct CompareResult {
  std::size_t reference = 0, decoded = 0, exact = 0;
  double max_err_m = 0.0;
};

/// Decodes `pcap` with nebula's parameters and compares the cloud emitted for the bag message
/// stamped `pcd_ns` with the reference .pcd point by point.
CompareResult compare_with_nebula(const std::string& pcap, const std::string& pcd, StampNs pcd_ns,
                                  vel::DecoderConfig config, const vel::Calibration& calibration,
                                  double phase_deg, int fov_min, int fov_max) {
  const auto packets = read_udp_payloads(pcap);
  const vel::Decoder decoder(config, calibration);
  NebulaCutModel model(phase_deg, fov_min, fov_max, config.model == vel::Model::kVlp16);
  std::vector<vel::DecodedPoint> pts;
  std::vector<vel::DecodedPoint> cloud;
  for (const auto& pkt : packets) {
    if (pkt.dst_port != kDataPort || pkt.pcap_ns > pcd_ns) continue;
    pts.clear();
    if (decoder.decode(pkt.data, pkt.pcap_ns, pts) != vel::PacketStatus::kOk) continue;
    const auto packet_s = static_cast<double>(pkt.pcap_ns / liod::kNsPerSecond);
    if (auto c = model.feed(pkt.data, pts, packet_s)) cloud = std::move(*c);
  }
  const auto ref = read_pcd_xyz(pcd);
  CompareResult r;
  r.reference = ref.size();
  r.decoded = cloud.size();
  for (std::size_t i = 0; i < std::min(ref.size(), cloud.size()); ++i) {
    const double e = std::max({std::abs(ref[i].x - cloud[i].x), std::abs(ref[i].y - cloud[i].y),
                               std::abs(ref[i].z - cloud[i].z)});
    r.max_err_m = std::max(r.max_err_m, e);
    const auto feq = [](float a, float b) {
      return std::abs(a - b) <=
             4 * std::numeric_limits<float>::epsilon() * std::max({1.0F, std::abs(a), std::abs(b)});
    };
    if (feq(ref[i].x, cloud[i].x) && feq(ref[i].y, cloud[i].y) && feq(ref[i].z, cloud[i].z)) {
      ++r.exact;
    }
  }
  return r;
}

/// A synthetic data packet: all blocks flagged, azimuth az0 + step*b, given return mode/product.
std::vector<std::uint8_t> synthetic_packet(std::uint16_t az0, std::uint16_t step, std::uint32_t us,
                                           std::uint8_t mode, std::uint8_t product) {
  std::vector<std::uint8_t> p(vel::kDataPacketSize, 0);
  for (int b = 0; b < vel::kBlocksPerPacket; ++b) {
    const std::size_t o = 100 * static_cast<std::size_t>(b);
    const int az_step = mode == 0x39 ? b / 2 : b;
    const auto az = static_cast<std::uint16_t>((az0 + step * az_step) % 36000);
    p[o] = 0xFF;
    p[o + 1] = 0xEE;
    p[o + 2] = static_cast<std::uint8_t>(az & 0xFF);
    p[o + 3] = static_cast<std::uint8_t>(az >> 8);
  }
  std::memcpy(p.data() + 1200, &us, 4);
  p[1204] = mode;
  p[1205] = product;
  return p;
}

void set_slot(std::vector<std::uint8_t>& p, int block, int slot, std::uint16_t raw,
              std::uint8_t intensity) {
  const std::size_t o =
      100 * static_cast<std::size_t>(block) + 4 + 3 * static_cast<std::size_t>(slot);
  p[o] = static_cast<std::uint8_t>(raw & 0xFF);
  p[o + 1] = static_cast<std::uint8_t>(raw >> 8);
  p[o + 2] = intensity;
}

constexpr StampNs kRef = 1'700'000'000LL * liod::kNsPerSecond;  // an arbitrary host time

}  // namespace

TEST(VelodyneCalibration, NebulaYamlMatchesBuiltInTables) {
  const std::string dir = kNebulaCalib;
  if (!exists(dir + "VLP16.yaml")) GTEST_SKIP() << "no nebula calibration files";
  const std::pair<const char*, vel::Model> cases[] = {{"VLP16.yaml", vel::Model::kVlp16},
                                                      {"VLP32.yaml", vel::Model::kVlp32c},
                                                      {"HDL32.yaml", vel::Model::kHdl32e}};
  for (const auto& [file, model] : cases) {
    const auto loaded = vel::load_calibration_yaml(dir + file);
    ASSERT_TRUE(loaded.has_value()) << loaded.error();
    const vel::Calibration def = vel::default_calibration(model);
    ASSERT_EQ(loaded->lasers.size(), def.lasers.size()) << file;
    EXPECT_DOUBLE_EQ(loaded->distance_resolution_m, def.distance_resolution_m) << file;
    for (std::size_t i = 0; i < def.lasers.size(); ++i) {
      EXPECT_NEAR(loaded->lasers[i].vert_correction_rad, def.lasers[i].vert_correction_rad, 1e-4)
          << file << " laser " << i;
      EXPECT_NEAR(loaded->lasers[i].rot_correction_rad, def.lasers[i].rot_correction_rad, 1e-4)
          << file << " laser " << i;
      EXPECT_EQ(loaded->lasers[i].ring, def.lasers[i].ring) << file << " laser " << i;
    }
  }
}

TEST(VelodyneCalibration, RingsSortedByElevation) {
  for (auto model : {vel::Model::kVlp16, vel::Model::kVlp32c, vel::Model::kHdl32e}) {
    const vel::Calibration c = vel::default_calibration(model);
    std::vector<int> by_ring(c.lasers.size(), -1);
    for (const auto& l : c.lasers) by_ring.at(l.ring) = l.laser_id;
    for (std::size_t r = 1; r < by_ring.size(); ++r) {
      ASSERT_GE(by_ring[r], 0);
      EXPECT_LE(c.lasers[static_cast<std::size_t>(by_ring[r - 1])].vert_correction_rad,
                c.lasers[static_cast<std::size_t>(by_ring[r])].vert_correction_rad);
    }
  }
  const vel::Calibration v16 = vel::default_calibration(vel::Model::kVlp16);
  EXPECT_EQ(v16.lasers[0].ring, 0);    // -15 deg
  EXPECT_EQ(v16.lasers[15].ring, 15);  // +15 deg
  EXPECT_EQ(v16.lasers[1].ring, 8);    // +1 deg
}

TEST(VelodyneCalibration, ErrorsNameFileAndKey) {
  const auto missing = vel::parse_calibration_yaml(
      "lasers:\n  - {laser_id: 0, rot_correction: 0.0}\nnum_lasers: 1\n", "cal.yaml");
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().find("cal.yaml"), std::string::npos) << missing.error();
  EXPECT_NE(missing.error().find("vert_correction"), std::string::npos) << missing.error();

  const auto count = vel::parse_calibration_yaml(
      "lasers:\n  - {laser_id: 0, rot_correction: 0.0, vert_correction: 0.1}\nnum_lasers: 2\n",
      "c2.yaml");
  ASSERT_FALSE(count.has_value());
  EXPECT_NE(count.error().find("num_lasers"), std::string::npos) << count.error();

  const auto dup = vel::parse_calibration_yaml(
      "lasers:\n  - {laser_id: 0, rot_correction: 0, vert_correction: 0}\n"
      "  - {laser_id: 0, rot_correction: 0, vert_correction: 0.1}\n",
      "d.yaml");
  ASSERT_FALSE(dup.has_value());
  EXPECT_NE(dup.error().find("laser_id"), std::string::npos) << dup.error();

  const auto bad = vel::parse_calibration_yaml("lasers: [ {", "b.yaml");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().find("b.yaml"), std::string::npos);

  const auto nofile = vel::load_calibration_yaml("/nonexistent/x.yaml");
  ASSERT_FALSE(nofile.has_value());
  EXPECT_NE(nofile.error().find("/nonexistent/x.yaml"), std::string::npos);
}

TEST(VelodyneTiming, FiringOffsetsFollowTheModelFormulas) {
  // VLP-16 single: seq = 2b + floor(j/16); t = 55.296 us * seq + 2.304 us * (j mod 16).
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp16, false, 0, 0), 0U);
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp16, false, 0, 17), 55296U + 2304U);
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp16, false, 11, 31), 23U * 55296U + 15U * 2304U);
  // VLP-16 dual: blocks 2k and 2k+1 share times.
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp16, true, 3, 5),
            vel::firing_offset_ns(vel::Model::kVlp16, true, 2, 5));
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp16, true, 11, 31), 11U * 55296U + 15U * 2304U);
  // VLP-32C: pairs fire together.
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp32c, false, 4, 6),
            vel::firing_offset_ns(vel::Model::kVlp32c, false, 4, 7));
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp32c, false, 11, 31), 11U * 55296U + 15U * 2304U);
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kVlp32c, true, 11, 31), 5U * 55296U + 15U * 2304U);
  // HDL-32E: one laser at a time, 46.08 us blocks.
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kHdl32e, false, 11, 31), 11U * 46080U + 31U * 1152U);
  EXPECT_EQ(vel::firing_offset_ns(vel::Model::kHdl32e, true, 11, 31), 5U * 46080U + 31U * 1152U);
}

TEST(VelodyneTiming, HourAmbiguityResolvedAgainstTheReference) {
  constexpr StampNs kHour = 3600LL * liod::kNsPerSecond;
  const StampNs hour = 400000LL * kHour;
  // Reference 10 min into the hour, packet 12 min: same hour.
  EXPECT_EQ(vel::resolve_hour(720'000'000U, hour + 600LL * liod::kNsPerSecond),
            hour + 720LL * liod::kNsPerSecond);
  // Reference 1 min into the hour, packet stamped 59 min: previous hour.
  EXPECT_EQ(vel::resolve_hour(3'540'000'000U, hour + 60LL * liod::kNsPerSecond),
            hour - 60LL * liod::kNsPerSecond);
  // Reference 59 min, packet 1 min: next hour.
  EXPECT_EQ(vel::resolve_hour(60'000'000U, hour + 3540LL * liod::kNsPerSecond),
            hour + kHour + 60LL * liod::kNsPerSecond);
}

TEST(VelodyneDecoder, SyntheticPacketGeometryAndFilters) {
  const vel::Calibration cal = vel::default_calibration(vel::Model::kVlp16);
  vel::DecoderConfig cfg;
  cfg.model = vel::Model::kVlp16;
  cfg.min_range_m = 0.5;
  cfg.max_range_m = 100.0;
  const vel::Decoder decoder(cfg, cal);
  auto pkt = synthetic_packet(9000, 20, 1'000'000, 0x37, 0x22);  // 90 deg, 0.2 deg per block
  set_slot(pkt, 0, 1, 5000, 77);                                 // laser 1 (+1 deg), 10 m
  set_slot(pkt, 0, 2, 100, 1);                                   // 0.2 m: below min range
  set_slot(pkt, 0, 3, 60000, 1);                                 // 120 m: beyond max range
  set_slot(pkt, 5, 16 + 15, 2500, 9);  // block 5, sequence 1, laser 15 (+15 deg), 5 m
  std::vector<vel::DecodedPoint> out;
  vel::PacketInfo info;
  ASSERT_EQ(decoder.decode(pkt, kRef, out, &info), vel::PacketStatus::kOk);
  ASSERT_EQ(out.size(), 2U);
  EXPECT_EQ(info.return_mode, vel::ReturnMode::kStrongest);
  const double d2r = std::numbers::pi / 180.0;
  // Laser 1 fires 2.304 us after the block: azimuth 90 + 0.2 * 2.304 / 110.592 deg.
  const double az0 = std::round((9000 + 20 * 2.304 / 110.592)) / 100.0 * d2r;
  EXPECT_NEAR(out[0].x, 10.0 * std::cos(1 * d2r) * std::cos(az0), 1e-5);
  EXPECT_NEAR(out[0].y, -10.0 * std::cos(1 * d2r) * std::sin(az0), 1e-5);
  EXPECT_NEAR(out[0].z, 10.0 * std::sin(1 * d2r), 1e-5);
  EXPECT_EQ(out[0].intensity, 77);
  EXPECT_EQ(out[0].ring, 8);
  const StampNs stamp0 = vel::resolve_hour(1'000'000U, kRef);
  EXPECT_EQ(out[0].stamp_ns, stamp0 + 2304);
  const double az1 = std::round(9100 + 20 * (55.296 + 15 * 2.304) / 110.592) / 100.0 * d2r;
  EXPECT_NEAR(out[1].x, 5.0 * std::cos(15 * d2r) * std::cos(az1), 1e-5);
  EXPECT_NEAR(out[1].y, -5.0 * std::cos(15 * d2r) * std::sin(az1), 1e-5);
  EXPECT_EQ(out[1].stamp_ns, stamp0 + 11 * 55296 + 15 * 2304);
  EXPECT_EQ(out[1].ring, 15);
}

TEST(VelodyneDecoder, DualReturnPairsDeduplicated) {
  const vel::Decoder decoder({.model = vel::Model::kVlp32c, .min_range_m = 0.1},
                             vel::default_calibration(vel::Model::kVlp32c));
  auto pkt = synthetic_packet(100, 30, 5'000'000, 0x39, 0x28);
  set_slot(pkt, 0, 4, 2500, 10);  // last echo 10 m
  set_slot(pkt, 1, 4, 1250, 50);  // strongest echo 5 m
  set_slot(pkt, 2, 7, 3000, 10);  // single echo: identical in both blocks
  set_slot(pkt, 3, 7, 3000, 10);
  std::vector<vel::DecodedPoint> out;
  ASSERT_EQ(decoder.decode(pkt, kRef, out), vel::PacketStatus::kOk);
  ASSERT_EQ(out.size(), 3U);
  EXPECT_EQ(out[0].kind, vel::ReturnKind::kDualLast);
  EXPECT_NEAR(out[0].range_m, 10.0, 1e-5);
  EXPECT_EQ(out[1].kind, vel::ReturnKind::kDualSecond);
  EXPECT_NEAR(out[1].range_m, 5.0, 1e-5);
  EXPECT_EQ(out[0].packet_offset_ns, out[1].packet_offset_ns);
  EXPECT_EQ(out[2].block, 2);
  EXPECT_EQ(out[2].packet_offset_ns, 55296U + 3 * 2304U);  // pair 1, laser pair 3
}

TEST(VelodyneDecoder, MalformedPacketsRejected) {
  const vel::Decoder decoder({.model = vel::Model::kVlp16},
                             vel::default_calibration(vel::Model::kVlp16));
  std::vector<vel::DecodedPoint> out;
  auto pkt = synthetic_packet(0, 20, 1, 0x37, 0x22);
  set_slot(pkt, 0, 0, 5000, 1);
  EXPECT_EQ(decoder.decode(liod::drivers::Bytes(pkt).first(1205), kRef, out),
            vel::PacketStatus::kWrongSize);
  auto flag = pkt;
  flag[500] = 0xDD;
  EXPECT_EQ(decoder.decode(flag, kRef, out), vel::PacketStatus::kBadBlockFlag);
  auto az = pkt;
  az[302] = 0xFF;
  az[303] = 0xFF;
  EXPECT_EQ(decoder.decode(az, kRef, out), vel::PacketStatus::kBadAzimuth);
  auto mode = pkt;
  mode[1204] = 0x40;
  EXPECT_EQ(decoder.decode(mode, kRef, out), vel::PacketStatus::kUnknownReturnMode);
  auto product = pkt;
  product[1205] = 0x99;  // no Velodyne product
  EXPECT_EQ(decoder.decode(product, kRef, out), vel::PacketStatus::kWrongProduct);
  auto ts = pkt;
  const std::uint32_t big = 3'600'000'000U;
  std::memcpy(ts.data() + 1200, &big, 4);
  EXPECT_EQ(decoder.decode(ts, kRef, out), vel::PacketStatus::kBadTimestamp);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(decoder.decode(pkt, kRef, out), vel::PacketStatus::kOk);
  EXPECT_EQ(out.size(), 1U);
  // Another Velodyne product's id (early VLP-16 firmware writes the HDL-32E's 0x21): decoded as
  // the configured model, the same points, flagged.
  auto early = pkt;
  early[1205] = 0x21;
  vel::PacketInfo info;
  EXPECT_EQ(decoder.decode(early, kRef, out, &info), vel::PacketStatus::kOk);
  ASSERT_EQ(out.size(), 2U);
  EXPECT_TRUE(info.product_mismatch);
  EXPECT_EQ(info.product_id, 0x21);
  EXPECT_EQ(out[1].x, out[0].x);
  EXPECT_EQ(out[1].z, out[0].z);
}

TEST(VelodyneScanAssembler, ATimeJumpWithoutAWrapEndsTheSweep) {
  // Found by fuzz_velodyne: stamps that advance by seconds while the azimuth never crosses the
  // cut made one sweep span > 2^32 ns, wrapping the 32-bit point offsets.
  vel::ScanAssembler assembler(
      vel::Decoder({.model = vel::Model::kVlp16}, vel::default_calibration(vel::Model::kVlp16)));
  liod::LidarScan scan;
  std::uint32_t us = 1000;
  int emitted = 0;
  for (int i = 0; i < 20; ++i) {
    auto pkt = synthetic_packet(static_cast<std::uint16_t>(1000 + 10 * i), 20, us, 0x37, 0x22);
    for (int b = 0; b < 12; ++b) set_slot(pkt, b, 0, 5000, 1);
    if (assembler.push(pkt, kRef)) {
      assembler.take_sweep(scan);
      ++emitted;
      // Every point of an emitted sweep lies within a second of its start.
      for (const auto& p : scan.points) ASSERT_LT(p.offset_ns, 1'000'000'000U);
    }
    us += 1'700'000;  // 1.7 s per packet, azimuth creeping forward: no wrap
  }
  EXPECT_GE(emitted, 18);
  EXPECT_EQ(assembler.stats().partial_sweeps, static_cast<std::uint64_t>(emitted));
}

TEST(VelodyneScanAssembler, CutsAtTheCutAngleAndCountsStreamFaults) {
  vel::ScanAssembler assembler(
      vel::Decoder({.model = vel::Model::kVlp16}, vel::default_calibration(vel::Model::kVlp16)),
      {.cut_azimuth_deg = 90.0});
  // 0.2 deg per block, 2.4 deg per packet, 1327.104 us per packet.
  constexpr std::uint32_t kPeriodUs = 1327;
  std::uint32_t us = 1000;
  std::uint16_t az = 0;
  int sweeps = 0;
  liod::LidarScan scan;
  std::vector<std::uint8_t> previous;
  for (int i = 0; i < 400; ++i) {
    auto pkt = synthetic_packet(az, 20, us, 0x37, 0x22);
    for (int b = 0; b < 12; ++b) set_slot(pkt, b, 0, 5000, 1);
    if (i == 100) {
      const vel::ScanAssembler::Status dup = assembler.push(previous, kRef);
      ASSERT_FALSE(dup);
      EXPECT_EQ(dup.verdict, liod::drivers::PacketVerdict::kDuplicate);
    }
    if (i == 200) {  // two packets lost
      us += 2 * kPeriodUs;
      az = static_cast<std::uint16_t>((az + 480) % 36000);
      pkt = synthetic_packet(az, 20, us, 0x37, 0x22);
      for (int b = 0; b < 12; ++b) set_slot(pkt, b, 0, 5000, 1);
    }
    if (assembler.push(pkt, kRef)) {
      assembler.take_sweep(scan);
      ++sweeps;
      // Every completed sweep after the first starts at the cut angle: 90 deg -> first point's
      // azimuth is the block at 90.0 deg (laser 0 at -15 deg, 10 m): y = -10 cos15 sin90.
      if (sweeps > 1) {
        ASSERT_FALSE(scan.points.empty());
        EXPECT_NEAR(scan.points.front().y, -10.0 * std::cos(15.0 * std::numbers::pi / 180), 1e-3);
        EXPECT_EQ(scan.points.front().offset_ns, 0U);
        EXPECT_GT(scan.points.back().offset_ns, 95'000'000U);  // a 600 rpm sweep is ~100 ms
      }
    }
    previous = pkt;
    us += kPeriodUs;
    az = static_cast<std::uint16_t>((az + 240) % 36000);
  }
  // 400 packets * 2.4 deg = 960 deg (+4.8 deg lost) from 0: crossings of 90 deg at 90, 450, 810.
  EXPECT_EQ(sweeps, 3);
  const auto reordered = synthetic_packet(0, 20, 500, 0x37, 0x22);
  const vel::ScanAssembler::Status late = assembler.push(reordered, kRef);
  EXPECT_FALSE(late);
  EXPECT_EQ(late.verdict, liod::drivers::PacketVerdict::kReordered);
  EXPECT_EQ(assembler.stats().duplicates, 1U);
  EXPECT_EQ(assembler.stats().lost, 2U);
  EXPECT_EQ(assembler.stats().reordered, 1U);
  EXPECT_EQ(assembler.stats().sweeps, 3U);
  EXPECT_EQ(assembler.stats().packets, 400U);
}

TEST(VelodyneNebula, Vlp16DualMatchesReferenceCloud) {
  const std::string dir = kNebulaTruth + "vlp16/";
  const std::string pcap = dir + "1673400471837873222/1673400471837873222_extracted.pcap";
  if (!exists(pcap)) GTEST_SKIP() << "no nebula VLP-16 capture";
  const auto cal = vel::load_calibration_yaml(kNebulaCalib + "VLP16.yaml");
  ASSERT_TRUE(cal.has_value()) << cal.error();
  // nebula velodyne_ros_decoder_test_vlp16.cpp: Dual, scan_phase 0, min 0.3 m, max 300 m,
  // cloud angles 0..359 deg.
  vel::DecoderConfig cfg{.model = vel::Model::kVlp16,
                         .min_range_m = 0.3,
                         .max_range_m = 300.0,
                         .interpolation = vel::AzimuthInterpolation::kNebulaCompat};
  const auto r = compare_with_nebula(pcap, dir + "1673400472138016708.pcd", 1673400472138016708LL,
                                     cfg, *cal, 0.0, 0, 359);
  EXPECT_EQ(r.reference, 14831U);
  EXPECT_EQ(r.decoded, r.reference);
  EXPECT_EQ(r.exact, r.reference) << "max error " << r.max_err_m << " m";
  EXPECT_LT(r.max_err_m, 1e-5);
}

TEST(VelodyneNebula, Vlp32cStrongestMatchesReferenceCloud) {
  const std::string dir = kNebulaTruth + "vlp32/";
  const std::string pcap = dir + "1713492677464078412/1713492677464078412_extracted.pcap";
  if (!exists(pcap)) GTEST_SKIP() << "no nebula VLP-32C capture";
  const auto cal = vel::load_calibration_yaml(kNebulaCalib + "VLP32.yaml");
  ASSERT_TRUE(cal.has_value()) << cal.error();
  // nebula velodyne_ros_decoder_test_vlp32.cpp: SingleStrongest, scan_phase 180, min 0.4 m,
  // max 50 m, cloud angles 270..90 deg.
  vel::DecoderConfig cfg{.model = vel::Model::kVlp32c,
                         .min_range_m = 0.4,
                         .max_range_m = 50.0,
                         .interpolation = vel::AzimuthInterpolation::kNebulaCompat};
  const auto r = compare_with_nebula(pcap, dir + "1713492677464078412.pcd", 1713492677464078412LL,
                                     cfg, *cal, 180.0, 270, 90);
  EXPECT_EQ(r.reference, 26216U);
  EXPECT_EQ(r.decoded, r.reference);
  EXPECT_EQ(r.exact, r.reference) << "max error " << r.max_err_m << " m";
  EXPECT_LT(r.max_err_m, 1e-5);
}

TEST(VelodyneNebula, FiringTimeInterpolationStaysCloseToNebula) {
  // The default interpolation differs from nebula's (per pair, not per slot, on VLP-32C; the last
  // block reuses the previous step instead of zero): same points, azimuth within ~0.3 deg.
  const std::string dir = kNebulaTruth + "vlp32/";
  const std::string pcap = dir + "1713492677464078412/1713492677464078412_extracted.pcap";
  if (!exists(pcap)) GTEST_SKIP() << "no nebula VLP-32C capture";
  const auto cal = vel::load_calibration_yaml(kNebulaCalib + "VLP32.yaml");
  ASSERT_TRUE(cal.has_value()) << cal.error();
  vel::DecoderConfig cfg{.model = vel::Model::kVlp32c, .min_range_m = 0.4, .max_range_m = 50.0};
  const auto r = compare_with_nebula(pcap, dir + "1713492677464078412.pcd", 1713492677464078412LL,
                                     cfg, *cal, 180.0, 270, 90);
  EXPECT_EQ(r.decoded, r.reference);
  EXPECT_GT(r.max_err_m, 1e-4);  // the two conventions do differ
  EXPECT_LT(r.max_err_m, 50.0 * 0.3 * std::numbers::pi / 180.0);
}

namespace {

struct MrptRun {
  std::size_t sweeps = 0;
  std::size_t points = 0;
  vel::StreamStats stats;
  std::vector<vel::PositionPacket> positions;
  std::vector<StampNs> position_host_ns;
};

MrptRun run_mrpt(const std::string& file, vel::Model model) {
  MrptRun run;
  vel::ScanAssembler assembler(vel::Decoder({.model = model}, vel::default_calibration(model)));
  liod::LidarScan scan;
  for (const auto& pkt : read_udp_payloads(file)) {
    if (pkt.dst_port == kDataPort) {
      if (assembler.push(pkt.data, pkt.pcap_ns)) {
        assembler.take_sweep(scan);
        ++run.sweeps;
        run.points += scan.points.size();
        for (const auto& p : scan.points) {
          EXPECT_LT(p.offset_ns, 200'000'000U);  // a sweep lasts ~100 ms at 600 rpm
          EXPECT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
        }
      }
    } else if (pkt.dst_port == kPositionPort) {
      vel::PositionPacket pos;
      EXPECT_EQ(vel::parse_position_packet(pkt.data, pos), vel::PositionStatus::kOk);
      run.positions.push_back(pos);
      run.position_host_ns.push_back(pkt.pcap_ns);
    }
  }
  run.stats = assembler.stats();
  return run;
}

}  // namespace

TEST(VelodyneMrpt, Hdl32eCaptureHasThreeSweeps) {
  const std::string file = kMrpt + "sample_velodyne_hdl32.pcap";
  if (!exists(file)) GTEST_SKIP() << "no mrpt HDL-32E capture";
  const MrptRun run = run_mrpt(file, vel::Model::kHdl32e);
  EXPECT_EQ(run.sweeps, 3U);  // mrpt CVelodyneScanner_unittest: 3 scans
  EXPECT_EQ(run.stats.packets, 500U);
  EXPECT_EQ(run.stats.malformed, 0U);
  EXPECT_EQ(run.stats.duplicates + run.stats.reordered, 0U);
  EXPECT_EQ(run.stats.lost, 0U);  // packets 552.96 us apart (12 x 46.08 us)
  EXPECT_GT(run.points, 3U * 30000U);
}

TEST(VelodyneMrpt, Vlp16GpsCaptureHasFourSweepsAndGprmc) {
  const std::string file = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  if (!exists(file)) GTEST_SKIP() << "no mrpt VLP-16 capture";
  const MrptRun run = run_mrpt(file, vel::Model::kVlp16);
  EXPECT_EQ(run.sweeps, 4U);  // mrpt CVelodyneScanner_unittest: 4 scans
  EXPECT_EQ(run.stats.packets, 293U);
  EXPECT_EQ(run.stats.malformed, 0U);
  EXPECT_EQ(run.stats.lost, 0U);  // packets 1327.104 us apart (24 x 55.296 us)
  ASSERT_EQ(run.positions.size(), 57U);
  // PROVENANCE: GPRMC 2016-01-21 08:18:02 UTC = 1453334400 s (2016-01-21) + 29882 s.
  const StampNs first_fix_ns = (1453334400LL + 8 * 3600 + 18 * 60 + 2) * liod::kNsPerSecond;
  for (const auto& pos : run.positions) {
    EXPECT_TRUE(pos.is_gprmc) << pos.nmea;
    EXPECT_TRUE(pos.checksum_ok) << pos.nmea;
    EXPECT_EQ(pos.pps, vel::PpsStatus::kLocked);
    const auto t = vel::gprmc_time_ns(pos.nmea);
    ASSERT_TRUE(t.has_value()) << t.error();
    EXPECT_GE(*t, first_fix_ns);
    EXPECT_LT(*t - first_fix_ns, 2 * liod::kNsPerSecond);
    // PPS-locked: the us-past-hour counter follows GPRMC's minutes and seconds.
    const StampNs stamp = vel::resolve_hour(pos.us_past_hour, *t);
    EXPECT_LT(std::abs(stamp - *t), liod::kNsPerSecond) << pos.nmea;
  }
}

TEST(VelodynePosition, RejectsBadPacketsAndChecksums) {
  std::vector<std::uint8_t> pkt(vel::kPositionPacketSize, 0);
  const std::string s = "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\r\n";
  std::memcpy(pkt.data() + 206, s.data(), s.size());
  pkt[202] = 1;
  vel::PositionPacket pos;
  ASSERT_EQ(vel::parse_position_packet(pkt, pos), vel::PositionStatus::kOk);
  EXPECT_EQ(pos.nmea, s.substr(0, s.size() - 2));
  EXPECT_TRUE(pos.checksum_ok);
  EXPECT_EQ(pos.pps, vel::PpsStatus::kSynchronizing);
  const auto t = vel::gprmc_time_ns(pos.nmea);
  ASSERT_TRUE(t.has_value()) << t.error();
  // 1994-03-23 12:35:19 UTC = 764426119 s.
  EXPECT_EQ(*t, 764426119LL * liod::kNsPerSecond);
  pkt[210] ^= 0x01;  // corrupt one character
  ASSERT_EQ(vel::parse_position_packet(pkt, pos), vel::PositionStatus::kOk);
  EXPECT_FALSE(pos.checksum_ok);
  pkt[202] = 7;
  EXPECT_EQ(vel::parse_position_packet(pkt, pos), vel::PositionStatus::kBadPps);
  EXPECT_EQ(vel::parse_position_packet(liod::drivers::Bytes(pkt).first(511), pos),
            vel::PositionStatus::kWrongSize);
  EXPECT_FALSE(vel::gprmc_time_ns("$GPRMC,12x519,A,,,,,,,230394").has_value());
  EXPECT_FALSE(vel::gprmc_time_ns("$GPRMC,123519,A,,,,,,,231394").has_value());
}

TEST(VelodyneFuzz, TruncatedAndBitFlippedRealPacketsNeverCrash) {
  const std::string pcap =
      kNebulaTruth + "vlp16/1673400471837873222/1673400471837873222_extracted.pcap";
  if (!exists(pcap)) GTEST_SKIP() << "no nebula VLP-16 capture";
  auto packets = read_udp_payloads(pcap);
  ASSERT_GT(packets.size(), 100U);
  packets.resize(100);
  std::mt19937 rng(42);
  const vel::Decoder decoder({.model = vel::Model::kVlp16},
                             vel::default_calibration(vel::Model::kVlp16));
  vel::ScanAssembler assembler(decoder);
  std::vector<vel::DecodedPoint> out;
  std::size_t rejected = 0, fed = 0;
  for (int iter = 0; iter < 3000; ++iter) {
    std::vector<std::uint8_t> data = packets[rng() % packets.size()].data;
    const StampNs ref = packets.front().pcap_ns;
    if (iter % 2 == 0) {
      data.resize(rng() % (data.size() + 1));
    } else {
      const int flips = 1 + static_cast<int>(rng() % 8);
      for (int f = 0; f < flips; ++f)
        data[rng() % data.size()] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
    }
    out.clear();
    vel::PacketInfo info;
    const vel::PacketStatus st = decoder.decode(data, ref, out, &info);
    if (data.size() != vel::kDataPacketSize) {
      EXPECT_EQ(st, vel::PacketStatus::kWrongSize);
    }
    if (st != vel::PacketStatus::kOk) {
      ++rejected;
      EXPECT_TRUE(out.empty());
    } else {
      for (const auto& p : out) {
        ASSERT_TRUE(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z));
        ASSERT_LT(p.azimuth_cdeg, 36000);
        ASSERT_GE(p.stamp_ns, info.stamp_ns);
        ASSERT_LT(p.stamp_ns - info.stamp_ns, 1'400'000);  // within one packet's firings
      }
    }
    (void)assembler.push(data, ref);
    ++fed;
    vel::PositionPacket pos;
    (void)vel::parse_position_packet(data, pos);
  }
  EXPECT_GT(rejected, 1000U);
  const auto& s = assembler.stats();
  EXPECT_EQ(s.malformed, rejected);
  EXPECT_EQ(s.packets + s.malformed + s.duplicates + s.reordered, fed);
}

TEST(VelodyneTiming, RealPacketSpacingMatchesTheFiringTables) {
  struct Case {
    std::string file;
    vel::Model model;
    bool dual;
  };
  const Case cases[] = {
      {kMrpt + "sample_velodyne_hdl32.pcap", vel::Model::kHdl32e, false},
      {kMrpt + "sample_velodyne_vlp16_gps.pcap", vel::Model::kVlp16, false},
      {kNebulaTruth + "vlp16/1673400471837873222/1673400471837873222_extracted.pcap",
       vel::Model::kVlp16, true},
      {kNebulaTruth + "vlp32/1713492677464078412/1713492677464078412_extracted.pcap",
       vel::Model::kVlp32c, false},
  };
  int checked = 0;
  for (const Case& c : cases) {
    if (!exists(c.file)) continue;
    const vel::Decoder decoder({.model = c.model}, vel::default_calibration(c.model));
    std::vector<vel::DecodedPoint> out;
    std::vector<std::int64_t> deltas;
    std::int64_t previous = -1;
    for (const auto& pkt : read_udp_payloads(c.file)) {
      if (pkt.dst_port != kDataPort) continue;
      out.clear();
      vel::PacketInfo info;
      ASSERT_EQ(decoder.decode(pkt.data, pkt.pcap_ns, out, &info), vel::PacketStatus::kOk);
      EXPECT_EQ(info.return_mode == vel::ReturnMode::kDual, c.dual) << c.file;
      if (previous >= 0) deltas.push_back(info.stamp_ns - previous);
      previous = info.stamp_ns;
    }
    ASSERT_GT(deltas.size(), 10U);
    std::nth_element(deltas.begin(),
                     deltas.begin() + static_cast<std::ptrdiff_t>(deltas.size() / 2), deltas.end());
    const auto median = static_cast<double>(deltas[deltas.size() / 2]);
    // One packet spans 12 blocks (6 block pairs in dual mode) of the model's firing table.
    const auto period =
        static_cast<double>(vel::firing_offset_ns(c.model, c.dual, vel::kBlocksPerPacket, 0));
    EXPECT_NEAR(median, period, 2000.0) << c.file;  // stamps are whole microseconds
    ++checked;
  }
  if (checked == 0) GTEST_SKIP() << "no captures";
}
