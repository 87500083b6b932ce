#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "liod/dataset/pcd.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/pcap_writer.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#ifdef LIOD_HAVE_LIVOX
#include "liod/drivers/livox/livox.hpp"
#endif

namespace {

namespace sensor = liod::drivers::sensor;
namespace io = liod::drivers::io;
using sensor::PushResult;

const std::string kOuster = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/";
const std::string kMrpt = std::string(LIOD_REAL_DATA_DIR) + "/mrpt/modules/mrpt_data/tests/";

#define REQUIRE_REAL(path) \
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "real capture absent: " << (path)

/// A spec without the designated-initializer noise (-Wmissing-field-initializers).
sensor::SensorSpec spec_of(std::string model, std::string metadata = "",
                           std::string calibration = "",
                           std::optional<std::uint16_t> lidar_port = std::nullopt,
                           std::optional<std::uint16_t> imu_port = std::nullopt) {
  sensor::SensorSpec spec;
  spec.model = std::move(model);
  spec.metadata_path = std::move(metadata);
  spec.calibration_path = std::move(calibration);
  spec.lidar_port = lidar_port;
  spec.imu_port = imu_port;
  return spec;
}

struct SweepCopy {
  liod::LidarScan scan;
  sensor::SweepInfo info;
};

/// Keeps copies of everything a stream emits.
class CollectSink final : public sensor::Sink {
 public:
  void on_scan(const liod::LidarScan& scan, const sensor::SweepInfo& info) override {
    sweeps.push_back({scan, info});
  }
  void on_imu(const liod::ImuSample& sample) override { imu.push_back(sample); }
  void on_notice(std::string_view message) override { notices.emplace_back(message); }
  std::vector<SweepCopy> sweeps;
  std::vector<liod::ImuSample> imu;
  std::vector<std::string> notices;
};

struct StreamRun {
  CollectSink sink;
  std::vector<PushResult> results;
  std::vector<liod::StampNs> capture_ns;
};

StreamRun run_pcap(sensor::LidarStream& stream, const std::string& pcap, bool flush = true) {
  StreamRun run;
  auto reader = io::PcapReader::open(pcap);
  EXPECT_TRUE(reader.has_value()) << reader.error();
  if (!reader) return run;
  io::UdpDatagram d;
  while (reader->next(d) == io::ReadStatus::kDatagram) {
    run.results.push_back(stream.push(d, run.sink));
    run.capture_ns.push_back(d.capture_ns);
  }
  if (flush) stream.flush(run.sink);
  return run;
}

std::unique_ptr<sensor::LidarStream> make(const sensor::SensorSpec& spec) {
  auto s = sensor::make_lidar_stream(spec);
  EXPECT_TRUE(s.has_value()) << s.error();
  return s ? std::move(*s) : nullptr;
}

void expect_balanced(const sensor::CommonCounters& c) {
  EXPECT_EQ(c.datagrams, c.lidar_packets + c.imu_packets + c.auxiliary_packets + c.malformed +
                             c.dropped + c.other_port);
  EXPECT_EQ(c.drops.total(), c.malformed + c.dropped);
}

std::uint64_t stat(const sensor::LidarStream& s, const std::string& name) {
  for (const sensor::Counter& c : s.stats()) {
    if (c.name == name) return c.value;
  }
  ADD_FAILURE() << "no counter " << name;
  return 0;
}

// ---------------- factory ----------------

TEST(SensorFactory, ModelNamesAsVendorsWriteThem) {
  ASSERT_NE(sensor::find_model("OS1-64"), nullptr);
  EXPECT_EQ(sensor::find_model("OS1-64"), sensor::find_model("OS-1-64"));
  EXPECT_EQ(sensor::find_model("os1_64"), sensor::find_model("OS1-64"));
  EXPECT_EQ(sensor::find_model("OS1-64")->beams, 64);
  EXPECT_EQ(sensor::find_model("OS0-128")->beams, 128);
  ASSERT_NE(sensor::find_model("VLP-16"), nullptr);
  EXPECT_EQ(sensor::find_model("vlp16")->vendor, sensor::Vendor::kVelodyne);
  EXPECT_EQ(sensor::find_model("HDL-32E")->beams, 32);
  EXPECT_EQ(sensor::find_model("VLP-64"), nullptr);
  EXPECT_EQ(sensor::find_model(""), nullptr);
  const std::string list = sensor::known_model_list();
  for (const sensor::KnownModel& m : sensor::known_models()) {
    EXPECT_NE(list.find(std::string(m.name)), std::string::npos) << m.name;
  }
}

TEST(SensorFactory, ErrorsNameTheProblem) {
  auto unknown = sensor::make_lidar_stream(spec_of("XYZ-9"));
  ASSERT_FALSE(unknown.has_value());
  EXPECT_NE(unknown.error().find("XYZ-9"), std::string::npos);
  EXPECT_NE(unknown.error().find("OS1-64"), std::string::npos);
  EXPECT_NE(unknown.error().find("VLP-16"), std::string::npos);

  auto no_meta = sensor::make_lidar_stream(spec_of("OS1-64"));
  ASSERT_FALSE(no_meta.has_value());
  EXPECT_NE(no_meta.error().find("metadata"), std::string::npos);

  auto missing = sensor::make_lidar_stream(spec_of("OS1-64", "/no/such.json"));
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().find("/no/such.json"), std::string::npos);

  auto missing_cal = sensor::make_lidar_stream(spec_of("VLP-16", "", "/no/such.yaml"));
  ASSERT_FALSE(missing_cal.has_value());
  EXPECT_NE(missing_cal.error().find("/no/such.yaml"), std::string::npos);

  const std::string meta64 = kOuster + "pcaps/OS-1-64_sensor_config_reduced.json";
  REQUIRE_REAL(meta64);
  auto beams = sensor::make_lidar_stream(spec_of("OS1-128", meta64));
  ASSERT_FALSE(beams.has_value());
  EXPECT_NE(beams.error().find("pixels_per_column 64"), std::string::npos) << beams.error();

  // The product line must fit the model: an OS-1-32-G metadata is no OS2-32.
  const std::string meta32 = kOuster + "pcaps/OS-1-32-G_v2.1.1_1024x10.json";
  auto line = sensor::make_lidar_stream(spec_of("OS2-32", meta32));
  ASSERT_FALSE(line.has_value());
  EXPECT_NE(line.error().find("prod_line"), std::string::npos) << line.error();
  EXPECT_TRUE(sensor::make_lidar_stream(spec_of("OS1-32", meta32)).has_value());

  // ouster-sdk's malformed fixtures: an error naming the file, never a stream.
  for (const auto& entry : std::filesystem::directory_iterator(kOuster + "metadata/malformed")) {
    auto bad = sensor::make_lidar_stream(spec_of("OS1-64", entry.path().string()));
    ASSERT_FALSE(bad.has_value()) << entry.path();
    EXPECT_NE(bad.error().find(entry.path().filename().string()), std::string::npos) << bad.error();
  }
}

TEST(SensorFactory, PortsFromMetadataVendorDefaultsAndOverrides) {
  auto vlp = make(spec_of("VLP-16"));
  ASSERT_NE(vlp, nullptr);
  EXPECT_EQ(vlp->ports().lidar, 2368);
  EXPECT_EQ(vlp->ports().position, std::optional<std::uint16_t>(8308));
  EXPECT_FALSE(vlp->ports().imu.has_value());
  auto vlp_port = make(spec_of("VLP-16", "", "", 2370));
  EXPECT_EQ(vlp_port->ports().lidar, 2370);
  EXPECT_EQ(vlp_port->ports().all(), (std::vector<std::uint16_t>{2370, 8308}));

  const std::string meta = kOuster + "pcaps/OS-1-64_sensor_config_reduced.json";
  REQUIRE_REAL(meta);
  auto os = make(spec_of("OS1-64", meta));
  ASSERT_NE(os, nullptr);
  EXPECT_EQ(os->ports().lidar, 7502);
  EXPECT_EQ(os->ports().imu, std::optional<std::uint16_t>(7503));
  auto os_port = make(spec_of("OS1-64", meta, "", 9000, 9001));
  EXPECT_EQ(os_port->ports().all(), (std::vector<std::uint16_t>{9000, 9001}));
  // windowed_frame1: the metadata moves the lidar port to 53750.
  auto windowed = make(spec_of("OS0-128", kOuster + "pcaps/windowed_frame1_0.json"));
  ASSERT_NE(windowed, nullptr);
  EXPECT_EQ(windowed->ports().lidar, 53750);
}

// ---------------- Ouster on real captures ----------------

TEST(SensorOuster, LegacyFw20OneFrameAndImu) {
  const std::string pcap = kOuster + "pcaps/OS-1-64_1024x10_fw20.pcap";
  REQUIRE_REAL(pcap);
  const std::string meta_path = kOuster + "pcaps/OS-1-64_sensor_config_reduced.json";
  auto stream = make(spec_of("OS1-64", meta_path));
  ASSERT_NE(stream, nullptr);
  const StreamRun run = run_pcap(*stream, pcap);
  // PROVENANCE: LEGACY 64 x 12608 B (frame 189) + 11 IMU; ouster-sdk test_pcap: 1 frame.
  ASSERT_EQ(run.sink.sweeps.size(), 1u);
  const SweepCopy& s = run.sink.sweeps[0];
  EXPECT_EQ(s.info.frame_id, std::optional<std::uint32_t>(189));
  EXPECT_TRUE(s.info.complete);
  EXPECT_EQ(s.info.index, 0u);
  EXPECT_EQ(run.sink.imu.size(), 11u);
  const sensor::CommonCounters& c = stream->counters();
  EXPECT_EQ(c.lidar_packets, 64u);
  EXPECT_EQ(c.imu_packets, 11u);
  EXPECT_EQ(c.malformed + c.dropped + c.other_port, 0u);
  EXPECT_EQ(c.points, s.scan.points.size());
  expect_balanced(c);
  EXPECT_EQ(stat(*stream, "ouster.sweeps"), 1u);
  EXPECT_EQ(stat(*stream, "lidar_packets"), 64u);

  // Same sweep as the frame assembler on its own (the stream adds no points, drops none).
  auto meta = liod::drivers::ouster::load_metadata(meta_path);
  ASSERT_TRUE(meta.has_value());
  auto assembler = liod::drivers::ouster::FrameAssembler::create(*meta);
  ASSERT_TRUE(assembler.has_value());
  liod::drivers::ouster::Sweep direct;
  io::PcapFilter lidar_only;
  lidar_only.destination_ports = {7502};
  auto reader = io::PcapReader::open(pcap, lidar_only);
  io::UdpDatagram d;
  int direct_sweeps = 0;
  while (reader->next(d) == io::ReadStatus::kDatagram)
    direct_sweeps += assembler->add_packet(d.payload, direct);
  ASSERT_EQ(direct_sweeps, 1);
  EXPECT_EQ(direct.points.size(), s.scan.points.size());
  EXPECT_EQ(direct.start_ns, s.scan.start_ns);
  EXPECT_EQ(direct.end_ns, s.scan.end_ns);

  // Sensor clock, not capture time; a 10 Hz frame spans < 100 ms; rings below 64.
  EXPECT_NE(s.scan.start_ns / liod::kNsPerSecond, run.capture_ns.front() / liod::kNsPerSecond);
  EXPECT_GT(s.scan.end_ns, s.scan.start_ns);
  EXPECT_LT(s.scan.end_ns - s.scan.start_ns, 100'000'000);
  for (const liod::LidarPoint& p : s.scan.points) {
    EXPECT_LT(p.ring, 64);
    EXPECT_LE(static_cast<liod::StampNs>(p.offset_ns), s.scan.end_ns - s.scan.start_ns);
  }
  // The IMU is on the same clock: its ~100 Hz samples surround the frame, monotonic, ~1 g.
  for (std::size_t i = 0; i < run.sink.imu.size(); ++i) {
    const liod::ImuSample& m = run.sink.imu[i];
    if (i > 0) {
      EXPECT_GT(m.stamp_ns, run.sink.imu[i - 1].stamp_ns);
    }
    EXPECT_LT(std::abs(m.stamp_ns - s.scan.start_ns), 200'000'000);
    EXPECT_NEAR(m.accel_mps2.norm(), 9.81, 1.5);
  }
}

TEST(SensorOuster, ThreeFramesOfTheMovingCapture) {
  const std::string pcap = kOuster + "pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  REQUIRE_REAL(pcap);
  auto stream = make(spec_of("OS1-128", kOuster + "pcaps/OS-1-128_v2.3.0_1024x10.json"));
  ASSERT_NE(stream, nullptr);
  const StreamRun run = run_pcap(*stream, pcap);
  // PROVENANCE: 192 x 8448 B = 3 complete frames (1795-1797) + 30 IMU packets (~100 Hz).
  ASSERT_EQ(run.sink.sweeps.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(run.sink.sweeps[i].info.frame_id, std::optional<std::uint32_t>(1795 + i));
    EXPECT_TRUE(run.sink.sweeps[i].info.complete);
    EXPECT_EQ(run.sink.sweeps[i].info.index, i);
    if (i > 0) {
      // 10 Hz: consecutive frames start ~100 ms apart on the sensor clock.
      const liod::StampNs dt =
          run.sink.sweeps[i].scan.start_ns - run.sink.sweeps[i - 1].scan.start_ns;
      EXPECT_NEAR(static_cast<double>(dt), 1e8, 2e6);
    }
  }
  EXPECT_EQ(run.sink.imu.size(), 30u);
  EXPECT_EQ(stream->counters().complete_sweeps, 3u);
  expect_balanced(stream->counters());
  // IMU stamps lie within the frames' span (± one IMU period): one clock for both.
  const liod::StampNs first = run.sink.sweeps.front().scan.start_ns;
  const liod::StampNs last = run.sink.sweeps.back().scan.end_ns;
  for (const liod::ImuSample& m : run.sink.imu) {
    EXPECT_GT(m.stamp_ns, first - 20'000'000);
    EXPECT_LT(m.stamp_ns, last + 20'000'000);
  }
}

TEST(SensorOuster, Os2128RewrittenWithFragmentsDecodesTheSame) {
  // OS-2-128 RNG19 packets (24832 B) exceed a 1500-byte MTU: PcapWriter fragments them, the
  // reader reassembles them, and the stream sees the same frame as from the original capture.
  const std::string pcap = kOuster + "pcaps/OS-2-128-U1_v2.3.0_1024x10.pcap";
  REQUIRE_REAL(pcap);
  const std::string meta = kOuster + "pcaps/OS-2-128-U1_v2.3.0_1024x10.json";
  const std::string rewritten = testing::TempDir() + "/os2_128_fragmented.pcap";
  {
    auto reader = io::PcapReader::open(pcap);
    ASSERT_TRUE(reader.has_value());
    auto writer = io::PcapWriter::create(rewritten);
    ASSERT_TRUE(writer.has_value()) << writer.error();
    io::UdpDatagram d;
    while (reader->next(d) == io::ReadStatus::kDatagram) ASSERT_TRUE(writer->write(d).has_value());
    EXPECT_EQ(writer->counters().datagrams_fragmented, 64u);  // PROVENANCE: 64 x 24832 B
    ASSERT_TRUE(writer->close().has_value());
  }
  auto original = make(spec_of("OS2-128", meta));
  auto fragmented = make(spec_of("OS2-128", meta));
  ASSERT_TRUE(original && fragmented);
  const StreamRun a = run_pcap(*original, pcap);
  const StreamRun b = run_pcap(*fragmented, rewritten);
  ASSERT_EQ(a.sink.sweeps.size(), 1u);
  ASSERT_EQ(b.sink.sweeps.size(), 1u);
  EXPECT_EQ(b.sink.sweeps[0].info.frame_id, std::optional<std::uint32_t>(1259));  // PROVENANCE
  EXPECT_TRUE(b.sink.sweeps[0].info.complete);
  EXPECT_EQ(b.sink.sweeps[0].scan.start_ns, a.sink.sweeps[0].scan.start_ns);
  ASSERT_EQ(b.sink.sweeps[0].scan.points.size(), a.sink.sweeps[0].scan.points.size());
  for (std::size_t i = 0; i < a.sink.sweeps[0].scan.points.size(); ++i) {
    ASSERT_EQ(b.sink.sweeps[0].scan.points[i].x, a.sink.sweeps[0].scan.points[i].x);
  }
  EXPECT_EQ(b.sink.imu.size(), a.sink.imu.size());
  EXPECT_EQ(fragmented->counters().malformed, 0u);
}

TEST(SensorOuster, WrongPortsAndGarbageAreCounted) {
  const std::string meta = kOuster + "pcaps/OS-1-64_sensor_config_reduced.json";
  REQUIRE_REAL(meta);
  auto stream = make(spec_of("OS1-64", meta));
  ASSERT_NE(stream, nullptr);
  CollectSink sink;
  std::vector<std::uint8_t> junk(100, 0xAB);
  io::UdpDatagram d;
  d.payload = junk;
  d.destination_port = 7502;
  EXPECT_EQ(stream->push(d, sink), PushResult::kMalformed);
  d.destination_port = 7503;
  EXPECT_EQ(stream->push(d, sink), PushResult::kMalformed);
  d.destination_port = 1234;
  EXPECT_EQ(stream->push(d, sink), PushResult::kOtherPort);
  stream->flush(sink);
  EXPECT_TRUE(sink.sweeps.empty());
  EXPECT_TRUE(sink.imu.empty());
  EXPECT_EQ(stream->counters().malformed, 2u);
  EXPECT_EQ(stream->counters().other_port, 1u);
  EXPECT_EQ(stat(*stream, "ouster.imu_wrong_size"), 1u);
  expect_balanced(stream->counters());
}

// ---------------- Velodyne on real captures ----------------

TEST(SensorVelodyne, MrptVlp16FourWrapsAndGps) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  auto stream = make(spec_of("VLP-16"));
  ASSERT_NE(stream, nullptr);
  StreamRun run = run_pcap(*stream, pcap, /*flush=*/false);
  // mrpt CVelodyneScanner_unittest: 4 scans (PROVENANCE: 4 azimuth wraps).
  EXPECT_EQ(run.sink.sweeps.size(), 4u);
  EXPECT_EQ(stream->counters().lidar_packets, 293u);
  EXPECT_EQ(stream->counters().auxiliary_packets, 57u);
  EXPECT_EQ(stat(*stream, "velodyne.gprmc_fixes"), 57u);
  stream->flush(run.sink);
  ASSERT_EQ(run.sink.sweeps.size(), 5u);
  // The recording starts and ends mid-revolution.
  EXPECT_FALSE(run.sink.sweeps.front().info.complete);
  EXPECT_FALSE(run.sink.sweeps.back().info.complete);
  // Stamps: the GPRMC date (2016-01-21, PROVENANCE) with the packets' microseconds.
  const liod::StampNs day_ns = 1453334400LL * liod::kNsPerSecond;
  for (std::size_t i = 0; i < run.sink.sweeps.size(); ++i) {
    const SweepCopy& s = run.sink.sweeps[i];
    EXPECT_EQ(s.info.index, i);
    EXPECT_GE(s.scan.start_ns, day_ns);
    EXPECT_LT(s.scan.start_ns, day_ns + 86400LL * liod::kNsPerSecond);
    for (const liod::LidarPoint& p : s.scan.points) EXPECT_LT(p.ring, 16);
    if (i > 0 && i + 1 < run.sink.sweeps.size()) {
      EXPECT_TRUE(s.info.complete);
      EXPECT_NEAR(static_cast<double>(s.scan.end_ns - s.scan.start_ns), 1e8, 5e6);
    }
  }
  expect_balanced(stream->counters());
}

TEST(SensorVelodyne, CalibrationFileMustFitTheModel) {
  const std::string dir = std::string(LIOD_REAL_DATA_DIR) +
                          "/nebula/src/nebula_velodyne/nebula_velodyne_decoders/calibration/";
  REQUIRE_REAL(dir + "VLP16.yaml");
  auto wrong = sensor::make_lidar_stream(spec_of("VLP-16", "", dir + "VLP32.yaml"));
  ASSERT_FALSE(wrong.has_value());
  EXPECT_NE(wrong.error().find("VLP32.yaml"), std::string::npos) << wrong.error();
  EXPECT_NE(wrong.error().find("32 lasers"), std::string::npos) << wrong.error();
  // With the unit's file the mrpt capture decodes as with the built-in table: same sweep cuts.
  auto with_file = make(spec_of("VLP-16", "", dir + "VLP16.yaml"));
  ASSERT_NE(with_file, nullptr);
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  const StreamRun run = run_pcap(*with_file, pcap, /*flush=*/false);
  EXPECT_EQ(run.sink.sweeps.size(), 4u);
  EXPECT_EQ(with_file->counters().malformed, 0u);
}

TEST(SensorVelodyne, MrptHdl32eThreeWrapsAndWrongModelIsMalformed) {
  const std::string pcap = kMrpt + "sample_velodyne_hdl32.pcap";
  REQUIRE_REAL(pcap);
  auto stream = make(spec_of("HDL-32E"));
  ASSERT_NE(stream, nullptr);
  const StreamRun run = run_pcap(*stream, pcap, /*flush=*/false);
  EXPECT_EQ(run.sink.sweeps.size(), 3u);  // mrpt CVelodyneScanner_unittest: 3 scans
  EXPECT_EQ(stream->counters().lidar_packets, 500u);
  for (const SweepCopy& s : run.sink.sweeps) {
    for (const liod::LidarPoint& p : s.scan.points) ASSERT_LT(p.ring, 32);
  }
  // The same packets announced as a VLP-16: the configured model is the user's word, so they
  // are decoded as VLP-16 packets, the mismatch is counted and named once.
  auto wrong = make(spec_of("VLP-16"));
  const StreamRun bad = run_pcap(*wrong, pcap);
  EXPECT_FALSE(bad.sink.sweeps.empty());
  EXPECT_EQ(wrong->counters().malformed, 0u);
  EXPECT_EQ(stat(*wrong, "velodyne.product_mismatch"), 500u);
  ASSERT_EQ(bad.sink.notices.size(), 1u);
  EXPECT_NE(bad.sink.notices[0].find("0x21"), std::string::npos) << bad.sink.notices[0];
  EXPECT_NE(bad.sink.notices[0].find("0x22"), std::string::npos) << bad.sink.notices[0];
  expect_balanced(wrong->counters());
}

// ---------------- robustness ----------------

/// Truncations, bit flips and random bytes of real packets on the stream's own ports: no crash,
/// counters balanced, every emitted point finite with a ring below the beam count.
void fuzz_stream(sensor::LidarStream& stream, const std::string& pcap, int beams) {
  std::vector<std::vector<std::uint8_t>> payloads;
  std::vector<std::uint16_t> ports;
  auto reader = io::PcapReader::open(pcap);
  ASSERT_TRUE(reader.has_value());
  io::UdpDatagram d;
  while (reader->next(d) == io::ReadStatus::kDatagram && payloads.size() < 80) {
    payloads.emplace_back(d.payload.begin(), d.payload.end());
    ports.push_back(d.destination_port);
  }
  ASSERT_FALSE(payloads.empty());
  std::mt19937 rng(1234);
  CollectSink sink;
  for (int round = 0; round < 600; ++round) {
    const std::size_t k = rng() % payloads.size();
    std::vector<std::uint8_t> p = payloads[k];
    switch (rng() % 4) {
      case 0:
        p.resize(rng() % (p.size() + 1));
        break;
      case 1:
        for (int f = 0; f < 8; ++f)
          p[rng() % p.size()] ^= static_cast<std::uint8_t>(1u << (rng() % 8));
        break;
      case 2:
        for (auto& b : p) b = static_cast<std::uint8_t>(rng());
        break;
      default:
        p.resize(p.size() + rng() % 64, 0x5A);
        break;
    }
    io::UdpDatagram m;
    m.capture_ns = 1'500'000'000LL * liod::kNsPerSecond + round * 1'000'000LL;
    m.destination_port = ports[k];
    m.payload = p;
    stream.push(m, sink);
    if (sink.sweeps.size() > 4) sink.sweeps.erase(sink.sweeps.begin(), sink.sweeps.end() - 1);
    for (const SweepCopy& s : sink.sweeps) {
      for (const liod::LidarPoint& pt : s.scan.points) {
        ASSERT_TRUE(std::isfinite(pt.x) && std::isfinite(pt.y) && std::isfinite(pt.z));
        ASSERT_LT(pt.ring, beams);
      }
    }
  }
  stream.flush(sink);
  EXPECT_EQ(stream.counters().datagrams, 600u);
  EXPECT_GT(stream.counters().malformed, 0u);
  expect_balanced(stream.counters());
}

TEST(SensorRobustness, MutatedOusterPackets) {
  const std::string pcap = kOuster + "pcaps/OS-1-64_1024x10_fw20.pcap";
  REQUIRE_REAL(pcap);
  auto stream = make(spec_of("OS1-64", kOuster + "pcaps/OS-1-64_sensor_config_reduced.json"));
  ASSERT_NE(stream, nullptr);
  fuzz_stream(*stream, pcap, 64);
}

TEST(SensorRobustness, MutatedVelodynePackets) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  auto stream = make(spec_of("VLP-16"));
  ASSERT_NE(stream, nullptr);
  fuzz_stream(*stream, pcap, 16);
}

// ---------------- Hesai (when its library is in the build) ----------------

#ifdef LIOD_HAVE_HESAI
const std::string kNebulaHesai = std::string(LIOD_REAL_DATA_DIR) + "/nebula/src/nebula_hesai/";

struct HesaiCase {
  const char* model;
  const char* dir;
  const char* bag;  ///< first message stamp of the bag [ns]
  const char* pcd;  ///< stamp of the message nebula's reference cloud was decoded from [ns]
  const char* calibration;
};

TEST(SensorHesai, NebulaReferenceCloudsThroughTheStream) {
  const HesaiCase cases[] = {
      {"PandarXT32", "xt32", "1673400677802009732", "1673400678101968885", "PandarXT32.csv"},
      {"PandarXT16", "xt16", "1732848127890747768", "1732848128093928016", "PandarXT16.csv"},
      {"Pandar64", "64", "1673403880599376836", "1673403880898440686", "Pandar64.csv"},
      {"Pandar40P", "40p", "1673400149412331409", "1673400149711850138", "Pandar40P.csv"},
      {"PandarQT64", "qt64", "1673401195788312575", "1673401196087570870", "PandarQT64.csv"},
  };
  for (const HesaiCase& c : cases) {
    SCOPED_TRACE(c.model);
    const std::string truth =
        kNebulaHesai + "nebula_hesai/test_resources/decoder_ground_truth/" + c.dir + "/";
    const std::string pcap = truth + c.bag + "/" + c.bag + "_0_extracted.pcap";
    REQUIRE_REAL(pcap);
    auto stream = make(
        spec_of(c.model, "", kNebulaHesai + "nebula_hesai_decoders/calibration/" + c.calibration));
    ASSERT_NE(stream, nullptr);
    EXPECT_EQ(stream->ports().lidar, 2368);
    const StreamRun run = run_pcap(*stream, pcap);
    EXPECT_EQ(stream->counters().malformed, 0u);
    expect_balanced(stream->counters());
    // One scan message per 10 Hz turn from the bag's start: the reference is scan k.
    const auto k = static_cast<std::size_t>(
        std::llround(static_cast<double>(std::stoll(c.pcd) - std::stoll(c.bag)) / 1e8));
    ASSERT_GT(run.sink.sweeps.size(), k);
    const SweepCopy& s = run.sink.sweeps[k];
    EXPECT_TRUE(s.info.complete);
    auto ref = liod::dataset::read_pcd(truth + c.pcd + ".pcd");
    ASSERT_TRUE(ref.has_value()) << ref.error();
    ASSERT_EQ(s.scan.points.size(), ref->points.size());
    float max_err_m = 0.0F;
    for (std::size_t i = 0; i < ref->points.size(); ++i) {
      const liod::LidarPoint& a = s.scan.points[i];
      const liod::LidarPoint& b = ref->points[i];
      max_err_m =
          std::max({max_err_m, std::abs(a.x - b.x), std::abs(a.y - b.y), std::abs(a.z - b.z)});
    }
    EXPECT_LT(max_err_m, 1e-3F);
    // The first sweep starts mid-turn; the stream is stamped on the sensor's UTC clock.
    EXPECT_FALSE(run.sink.sweeps.front().info.complete);
    EXPECT_NE(s.scan.start_ns / liod::kNsPerSecond, run.capture_ns.front() / liod::kNsPerSecond);
  }
}

TEST(SensorRobustness, MutatedHesaiPackets) {
  const std::string pcap = kNebulaHesai +
                           "nebula_hesai/test_resources/decoder_ground_truth/xt32/"
                           "1673400677802009732/1673400677802009732_0_extracted.pcap";
  REQUIRE_REAL(pcap);
  auto stream = make(spec_of("PandarXT32"));
  ASSERT_NE(stream, nullptr);
  fuzz_stream(*stream, pcap, 32);
}

TEST(SensorHesai, CalibrationErrors) {
  // Pandar64 is calibrated per unit: without the unit's file the error says so.
  auto no_file = sensor::make_lidar_stream(spec_of("Pandar64"));
  ASSERT_FALSE(no_file.has_value());
  EXPECT_NE(no_file.error().find("Pandar64"), std::string::npos) << no_file.error();
  auto missing = sensor::make_lidar_stream(spec_of("PandarXT32", "", "/no/xt32.csv"));
  ASSERT_FALSE(missing.has_value());
  EXPECT_NE(missing.error().find("/no/xt32.csv"), std::string::npos);
  // A 64-channel sheet for a 32-channel sensor.
  const std::string p64 = kNebulaHesai + "nebula_hesai_decoders/calibration/Pandar64.csv";
  REQUIRE_REAL(p64);
  auto wrong = sensor::make_lidar_stream(spec_of("PandarXT32", "", p64));
  ASSERT_FALSE(wrong.has_value());
  EXPECT_NE(wrong.error().find("Pandar64.csv"), std::string::npos) << wrong.error();
  EXPECT_TRUE(sensor::make_lidar_stream(spec_of("PandarXT32")).has_value());
}
#endif

// ---------------- Livox (when its library is in the build) ----------------

#ifdef LIOD_HAVE_LIVOX
TEST(SensorLivox, SimulatedMid360PointsAndImu) {
  namespace lx = liod::drivers::livox;
  auto stream = make(spec_of("Mid-360"));
  ASSERT_NE(stream, nullptr);
  EXPECT_EQ(stream->ports().lidar, 56301);
  EXPECT_EQ(stream->ports().imu, std::optional<std::uint16_t>(56401));
  EXPECT_FALSE(sensor::make_lidar_stream(spec_of("Mid-360", "meta.json")).has_value());

  // 0.25 s of points from 30 ms into a 10 Hz window of the sensor clock, and a 200 Hz IMU.
  const liod::StampNs window0_ns = 1'700'000'000'000'000'000LL;
  const liod::StampNs t0_ns = window0_ns + 30'000'000;
  constexpr std::int64_t kPoints = 50'000;
  std::vector<std::vector<std::uint8_t>> packets;
  lx::PointEncoderConfig config;
  config.has_grid_origin = true;
  config.grid_origin_ns = t0_ns;
  auto encoder = lx::PointEncoder::create(config, [&](liod::drivers::Bytes b, liod::StampNs) {
    packets.emplace_back(b.begin(), b.end());
  });
  ASSERT_TRUE(encoder.has_value()) << encoder.error();
  for (std::int64_t n = 0; n < kPoints; ++n) {
    liod::LidarPoint p;
    p.x = 5.0F;
    p.y = static_cast<float>(n % 100) * 0.01F;
    p.intensity = 20.0F;
    encoder->push(p, t0_ns + n * lx::kMid360PointPeriodNs);
  }
  encoder->flush();
  CollectSink sink;
  io::UdpDatagram d;
  d.destination_port = 56301;
  for (const auto& p : packets) {
    d.payload = p;
    EXPECT_EQ(stream->push(d, sink), PushResult::kLidar);
  }
  std::vector<std::uint8_t> imu_packet(64);
  constexpr int kImuSamples = 50;
  for (int i = 0; i < kImuSamples; ++i) {
    liod::ImuSample m;
    m.stamp_ns = t0_ns + i * 5'000'000LL;
    m.accel_mps2 = Eigen::Vector3d(0.0, 0.0, 9.80665);
    m.gyro_radps = Eigen::Vector3d(0.01 * i, 0.0, 0.0);
    const std::size_t n =
        lx::encode_imu_packet(m, static_cast<std::uint16_t>(i), lx::TimeType::kPtp, imu_packet);
    ASSERT_GT(n, 0u);
    d.destination_port = 56401;
    d.payload = liod::drivers::Bytes(imu_packet.data(), n);
    EXPECT_EQ(stream->push(d, sink), PushResult::kImu);
  }
  stream->flush(sink);
  // Windows: the last 70 ms of the first (partial), one full, the first 80 ms of the third.
  ASSERT_EQ(sink.sweeps.size(), 3u);
  EXPECT_FALSE(sink.sweeps[0].info.complete);
  EXPECT_TRUE(sink.sweeps[1].info.complete);
  EXPECT_FALSE(sink.sweeps[2].info.complete);
  std::size_t total = 0;
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(sink.sweeps[k].scan.start_ns,
              window0_ns + static_cast<liod::StampNs>(k) * 100'000'000);
    total += sink.sweeps[k].scan.points.size();
    for (const liod::LidarPoint& p : sink.sweeps[k].scan.points) ASSERT_LT(p.ring, 4);
  }
  EXPECT_EQ(total, static_cast<std::size_t>(kPoints));
  EXPECT_EQ(sink.sweeps[1].scan.points.size(), 20'000u);  // 100 ms at 200 000 points/s
  ASSERT_EQ(sink.imu.size(), static_cast<std::size_t>(kImuSamples));
  for (int i = 0; i < kImuSamples; ++i) {
    EXPECT_EQ(sink.imu[i].stamp_ns, t0_ns + i * 5'000'000LL);
    EXPECT_NEAR(sink.imu[i].accel_mps2.z(), 9.80665, 1e-4);
  }
  EXPECT_EQ(stream->counters().points, static_cast<std::uint64_t>(kPoints));
  expect_balanced(stream->counters());
  // Garbage on both ports is counted, not decoded.
  std::vector<std::uint8_t> junk(30, 0x11);
  d.payload = junk;
  EXPECT_EQ(stream->push(d, sink), PushResult::kMalformed);
  d.destination_port = 56301;
  EXPECT_EQ(stream->push(d, sink), PushResult::kMalformed);
  EXPECT_EQ(stat(*stream, "livox.bad_imu_packets"), 1u);
}
#endif

TEST(SensorFactory, OptionalVendorsFollowTheBuild) {
#ifdef LIOD_HAVE_HESAI
  ASSERT_NE(sensor::find_model("PandarXT32"), nullptr);
  EXPECT_EQ(sensor::find_model("pandar-xt32")->vendor, sensor::Vendor::kHesai);
  EXPECT_EQ(sensor::find_model("Pandar40P")->beams, 40);
#else
  EXPECT_EQ(sensor::find_model("PandarXT32"), nullptr);
#endif
#ifdef LIOD_HAVE_LIVOX
  ASSERT_NE(sensor::find_model("Mid-360"), nullptr);
  EXPECT_EQ(sensor::find_model("MID360")->vendor, sensor::Vendor::kLivox);
#else
  EXPECT_EQ(sensor::find_model("Mid-360"), nullptr);
#endif
}

// ---------------- early VLP-16 firmware, drop reasons, lidar.model auto ----------------

/// Copies a classic little-endian pcap, letting `edit` change each Ethernet frame in place.
template <typename Edit>
void rewrite_pcap(const std::string& from, const std::string& to, Edit&& edit) {
  std::ifstream in(from, std::ios::binary);
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), {});
  ASSERT_GE(bytes.size(), 24u);
  ASSERT_EQ(bytes[0], 0xD4);  // classic pcap, little endian, microseconds
  constexpr std::size_t kRecordHeader = 16;
  for (std::size_t at = 24; at + kRecordHeader <= bytes.size();) {
    std::uint32_t caplen = 0;
    std::memcpy(&caplen, bytes.data() + at + 8, 4);
    ASSERT_LE(at + kRecordHeader + caplen, bytes.size());
    edit(std::span<std::uint8_t>(bytes.data() + at + kRecordHeader, caplen));
    at += kRecordHeader + caplen;
  }
  std::ofstream out(to, std::ios::binary);
  out.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size()));
}

/// What early VLP-16 firmware sends: factory bytes 0x37 / 0x21 in the data packets, the data
/// packets' IPv4 total length (1234) in the 554-byte position packets (IPv4 checksum updated).
void early_vlp16_firmware(std::span<std::uint8_t> frame) {
  constexpr std::size_t kIp = 14;
  constexpr std::size_t kUdpPayload = kIp + 20 + 8;
  if (frame.size() == kUdpPayload + 1206) {
    ASSERT_EQ(frame[kUdpPayload + 1204], 0x37);
    frame[kUdpPayload + 1205] = 0x21;
  } else if (frame.size() == 554) {
    frame[kIp + 2] = 1234 >> 8;
    frame[kIp + 3] = 1234 & 0xFF;
    frame[kIp + 10] = frame[kIp + 11] = 0;
    std::uint32_t sum = 0;
    for (std::size_t i = 0; i < 20; i += 2) sum += (frame[kIp + i] << 8) | frame[kIp + i + 1];
    while (sum >> 16) sum = (sum & 0xFFFF) + (sum >> 16);
    frame[kIp + 10] = static_cast<std::uint8_t>(~sum >> 8);
    frame[kIp + 11] = static_cast<std::uint8_t>(~sum & 0xFF);
  }
}

struct PcapRun {
  StreamRun run;
  io::PcapCounters pcap;
};

PcapRun run_pcap_counted(sensor::LidarStream& stream, const std::string& pcap) {
  PcapRun out;
  auto reader = io::PcapReader::open(pcap);
  EXPECT_TRUE(reader.has_value());
  if (!reader) return out;
  io::UdpDatagram d;
  while (reader->next(d) == io::ReadStatus::kDatagram)
    out.run.results.push_back(stream.push(d, out.run.sink));
  stream.flush(out.run.sink);
  out.pcap = reader->counters();
  return out;
}

void expect_same_sweeps(const StreamRun& a, const StreamRun& b) {
  ASSERT_EQ(a.sink.sweeps.size(), b.sink.sweeps.size());
  for (std::size_t i = 0; i < a.sink.sweeps.size(); ++i) {
    const auto& pa = a.sink.sweeps[i].scan.points;
    const auto& pb = b.sink.sweeps[i].scan.points;
    ASSERT_EQ(pa.size(), pb.size()) << "sweep " << i;
    EXPECT_EQ(a.sink.sweeps[i].scan.start_ns, b.sink.sweeps[i].scan.start_ns);
    for (std::size_t k = 0; k < pa.size(); ++k) {
      ASSERT_EQ(pa[k].x, pb[k].x);
      ASSERT_EQ(pa[k].y, pb[k].y);
      ASSERT_EQ(pa[k].z, pb[k].z);
      ASSERT_EQ(pa[k].offset_ns, pb[k].offset_ns);
    }
  }
}

TEST(SensorVelodyne, EarlyFirmwareFactoryBytesAndPositionLengthDecodeAsTheOriginal) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  const std::string early = testing::TempDir() + "liod_early_vlp16.pcap";
  rewrite_pcap(pcap, early, early_vlp16_firmware);

  auto original = make(spec_of("VLP-16"));
  auto quirky = make(spec_of("VLP-16"));
  ASSERT_TRUE(original && quirky);
  const PcapRun a = run_pcap_counted(*original, pcap);
  const PcapRun b = run_pcap_counted(*quirky, early);
  EXPECT_EQ(a.run.sink.sweeps.size(), 5u);
  expect_same_sweeps(a.run, b.run);
  // The mismatch is decoded as configured, counted, and named once with both ids.
  EXPECT_EQ(stat(*quirky, "velodyne.product_mismatch"), 293u);
  EXPECT_EQ(stat(*original, "velodyne.product_mismatch"), 0u);
  ASSERT_EQ(b.run.sink.notices.size(), 1u);
  EXPECT_NE(b.run.sink.notices[0].find("0x21"), std::string::npos) << b.run.sink.notices[0];
  EXPECT_NE(b.run.sink.notices[0].find("0x22"), std::string::npos) << b.run.sink.notices[0];
  // The position packets with the wrong IPv4 total length still carry their GPRMC fixes.
  EXPECT_EQ(b.pcap.ipv4_length_quirks, 57u);
  EXPECT_EQ(b.pcap.malformed, 0u);
  EXPECT_EQ(a.pcap.ipv4_length_quirks, 0u);
  EXPECT_EQ(stat(*quirky, "velodyne.gprmc_fixes"), 57u);
  EXPECT_EQ(quirky->counters().auxiliary_packets, 57u);
  EXPECT_EQ(quirky->counters().malformed, 0u);
  expect_balanced(quirky->counters());

  // lidar.model auto on the same capture: the timing, not the 0x21, decides.
  auto detected = make(spec_of("auto"));
  ASSERT_NE(detected, nullptr);
  const PcapRun c = run_pcap_counted(*detected, early);
  EXPECT_EQ(detected->model().name, "VLP-16");
  EXPECT_NE(detected->detection().find("110.6 us"), std::string::npos) << detected->detection();
  EXPECT_NE(detected->detection().find("early VLP-16 firmware"), std::string::npos)
      << detected->detection();
  expect_same_sweeps(a.run, c.run);
  EXPECT_EQ(stat(*detected, "velodyne.gprmc_fixes"), 57u);
}

TEST(SensorVelodyne, TruncatedPositionPacketStaysMalformedInThePcapReader) {
  // The quirk is accepted only when the UDP length fits the captured bytes: a position packet
  // cut short by the capture (snap length) is still malformed.
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  const std::string cut = testing::TempDir() + "liod_cut_position.pcap";
  rewrite_pcap(pcap, cut, [](std::span<std::uint8_t> frame) {
    if (frame.size() == 554) {
      early_vlp16_firmware(frame);
      frame[14 + 20 + 5] = static_cast<std::uint8_t>(frame[14 + 20 + 5] + 8);  // UDP length + 8
    }
  });
  auto stream = make(spec_of("VLP-16"));
  const PcapRun r = run_pcap_counted(*stream, cut);
  EXPECT_EQ(r.pcap.ipv4_length_quirks, 0u);
  EXPECT_EQ(r.pcap.malformed, 57u);
  EXPECT_EQ(stat(*stream, "velodyne.gprmc_fixes"), 0u);
}

/// One datagram on `port` with `bytes` as payload.
io::UdpDatagram datagram_of(const std::vector<std::uint8_t>& bytes, std::uint16_t port,
                            liod::StampNs capture_ns) {
  io::UdpDatagram d;
  d.capture_ns = capture_ns;
  d.destination_port = port;
  d.payload = bytes;
  return d;
}

std::vector<std::vector<std::uint8_t>> payloads_on(const std::string& pcap, std::uint16_t port,
                                                   std::size_t n) {
  std::vector<std::vector<std::uint8_t>> out;
  auto reader = io::PcapReader::open(pcap);
  EXPECT_TRUE(reader.has_value());
  io::UdpDatagram d;
  while (reader && out.size() < n && reader->next(d) == io::ReadStatus::kDatagram) {
    if (d.destination_port == port) out.emplace_back(d.payload.begin(), d.payload.end());
  }
  return out;
}

TEST(SensorDrops, EveryVelodyneRejectionHasItsReason) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  REQUIRE_REAL(pcap);
  const auto data = payloads_on(pcap, 2368, 3);
  const auto position = payloads_on(pcap, 8308, 1);
  ASSERT_EQ(data.size(), 3u);
  ASSERT_EQ(position.size(), 1u);
  auto stream = make(spec_of("VLP-16"));
  CollectSink sink;
  const liod::StampNs t = 1453334400LL * liod::kNsPerSecond;
  auto push = [&](std::vector<std::uint8_t> p, std::uint16_t port = 2368) {
    return stream->push(datagram_of(p, port, t), sink);
  };
  auto mutated = [&](auto&& change) {
    std::vector<std::uint8_t> p = data[0];
    change(p);
    return p;
  };
  using R = sensor::DropReason;
  const std::pair<R, std::vector<std::uint8_t>> cases[] = {
      {R::kWrongSize, mutated([](auto& p) { p.resize(1000); })},
      {R::kBadBlockId, mutated([](auto& p) {
         p[500] = 0x00;
         p[501] = 0x00;
         p[400] = 0;
       })},
      {R::kBadAzimuth, mutated([](auto& p) {
         p[2] = 0xFF;
         p[3] = 0xFF;
       })},
      {R::kBadTimestamp, mutated([](auto& p) { p[1203] = 0xFF; })},
      {R::kUnknownReturnMode, mutated([](auto& p) { p[1204] = 0x99; })},
      {R::kWrongProduct, mutated([](auto& p) { p[1205] = 0x99; })},
  };
  for (const auto& [reason, bytes] : cases) {
    SCOPED_TRACE(std::string(sensor::to_string(reason)));
    const std::uint64_t before = stream->counters().drops[reason];
    EXPECT_EQ(push(bytes), PushResult::kMalformed);
    EXPECT_EQ(stream->counters().drops[reason], before + 1);
  }
  EXPECT_EQ(push(data[1]), PushResult::kLidar);
  EXPECT_EQ(push(data[1]), PushResult::kDropped);
  EXPECT_EQ(stream->counters().drops[R::kDuplicate], 1u);
  EXPECT_EQ(push(data[0]), PushResult::kDropped);
  EXPECT_EQ(stream->counters().drops[R::kReordered], 1u);
  std::vector<std::uint8_t> short_position = position[0];
  short_position.pop_back();
  EXPECT_EQ(push(short_position, 8308), PushResult::kMalformed);
  std::vector<std::uint8_t> bad_pps = position[0];
  bad_pps[202] = 7;
  EXPECT_EQ(push(bad_pps, 8308), PushResult::kMalformed);
  EXPECT_EQ(stream->counters().drops[R::kWrongSize], 2u);
  EXPECT_EQ(stream->counters().drops[R::kBadHeader], 1u);
  EXPECT_EQ(stream->counters().drops.dominant(), R::kWrongSize);
  expect_balanced(stream->counters());
}

#ifdef LIOD_HAVE_HESAI
TEST(SensorDrops, HesaiAndOusterRejectionsHaveTheirReasons) {
  const std::string pcap = kNebulaHesai +
                           "nebula_hesai/test_resources/decoder_ground_truth/xt32/"
                           "1673400677802009732/1673400677802009732_0_extracted.pcap";
  REQUIRE_REAL(pcap);
  const auto data = payloads_on(pcap, 2368, 1);
  ASSERT_EQ(data.size(), 1u);
  auto stream = make(spec_of("PandarXT32"));
  CollectSink sink;
  using R = sensor::DropReason;
  auto push = [&](std::vector<std::uint8_t> p) {
    return stream->push(datagram_of(p, 2368, 0), sink);
  };
  std::vector<std::uint8_t> sop = data[0];
  sop[0] = 0;
  std::vector<std::uint8_t> header = data[0];
  header[6] = 31;  // channels
  std::vector<std::uint8_t> size = data[0];
  size.resize(900);
  EXPECT_EQ(push(sop), PushResult::kMalformed);
  EXPECT_EQ(push(header), PushResult::kMalformed);
  EXPECT_EQ(push(size), PushResult::kMalformed);
  EXPECT_EQ(stream->counters().drops[R::kBadBlockId], 1u);
  EXPECT_EQ(stream->counters().drops[R::kBadHeader], 1u);
  EXPECT_EQ(stream->counters().drops[R::kWrongSize], 1u);
  expect_balanced(stream->counters());

  // Ouster: a short packet and a frame id from the past.
  const std::string os_pcap = kOuster + "pcaps/OS-1-128_v2.3.0_1024x10_lb_n3.pcap";
  const std::string os_meta = kOuster + "pcaps/OS-1-128_v2.3.0_1024x10.json";
  REQUIRE_REAL(os_pcap);
  auto os = make(spec_of("OS1-128", os_meta));
  ASSERT_NE(os, nullptr);
  const StreamRun run = run_pcap(*os, os_pcap, /*flush=*/false);
  const auto first = payloads_on(os_pcap, os->ports().lidar, 1);
  ASSERT_EQ(first.size(), 1u);
  EXPECT_EQ(os->push(datagram_of(first[0], os->ports().lidar, 0), sink), PushResult::kDropped);
  EXPECT_EQ(os->counters().drops[R::kStale], 1u);
  std::vector<std::uint8_t> cut = first[0];
  cut.resize(100);
  EXPECT_EQ(os->push(datagram_of(cut, os->ports().lidar, 0), sink), PushResult::kMalformed);
  EXPECT_EQ(os->counters().drops[R::kWrongSize], 1u);
  expect_balanced(os->counters());
}
#endif

TEST(SensorAuto, OusterModelFromMetadataOfEveryLine) {
  const std::pair<const char*, const char*> cases[] = {
      {"OS-0-32-U1_v2.2.0_1024x10", "OS0-32"},   {"OS-0-128-U1_v2.3.0_1024x10", "OS0-128"},
      {"OS-1-32-G_v2.1.1_1024x10", "OS1-32"},    {"OS-2-32-U0_v2.0.0_1024x10", "OS2-32"},
      {"OS-2-128-U1_v2.3.0_1024x10", "OS2-128"},
  };
  for (const auto& [file, model] : cases) {
    SCOPED_TRACE(file);
    const std::string base = kOuster + "pcaps/" + file;
    REQUIRE_REAL(base + ".pcap");
    auto stream = make(spec_of("auto", base + ".json"));
    ASSERT_NE(stream, nullptr);
    EXPECT_EQ(stream->model().name, model);
    EXPECT_NE(stream->detection().find("prod_line"), std::string::npos) << stream->detection();
    const StreamRun run = run_pcap(*stream, base + ".pcap");
    EXPECT_FALSE(run.sink.sweeps.empty());
    EXPECT_EQ(stream->counters().malformed, 0u);
    for (const SweepCopy& s : run.sink.sweeps) {
      for (const liod::LidarPoint& p : s.scan.points) ASSERT_LT(p.ring, stream->model().beams);
    }
  }
  // A reduced config has no prod_line: the vertical field of view names the line.
  auto reduced = make(spec_of("auto", kOuster + "pcaps/OS-1-64_sensor_config_reduced.json"));
  ASSERT_NE(reduced, nullptr);
  EXPECT_EQ(reduced->model().name, "OS1-64");
  EXPECT_NE(reduced->detection().find("33.2 deg"), std::string::npos) << reduced->detection();
  // An explicit model stays a check, and its error names what the metadata says.
  auto contradiction =
      sensor::make_lidar_stream(spec_of("OS1-64", kOuster + "pcaps/OS-1-32-G_v2.1.1_1024x10.json"));
  ASSERT_FALSE(contradiction.has_value());
  EXPECT_NE(contradiction.error().find("OS1-32"), std::string::npos) << contradiction.error();
}

TEST(SensorAuto, VelodyneModelsFromTheirPackets) {
  const std::string nebula_vlp16 =
      std::string(LIOD_REAL_DATA_DIR) +
      "/nebula/src/nebula_velodyne/nebula_velodyne/test_resources/decoder_ground_truth/vlp16/"
      "1673400471837873222/1673400471837873222_extracted.pcap";
  const std::string nebula_vlp32 =
      std::string(LIOD_REAL_DATA_DIR) +
      "/nebula/src/nebula_velodyne/nebula_velodyne/test_resources/decoder_ground_truth/vlp32/";
  struct Case {
    std::string pcap;
    const char* model;
    const char* evidence;
  };
  std::vector<Case> cases = {
      {kMrpt + "sample_velodyne_hdl32.pcap", "HDL-32E", "12 azimuths of 46.1 us (HDL-32E firing)"},
      {kMrpt + "sample_velodyne_vlp16_gps.pcap", "VLP-16", "12 azimuths of 110.6 us (VLP-16"},
      {nebula_vlp16, "VLP-16", "= 6 azimuths of 110.5 us (VLP-16"},  // dual return
  };
  if (std::filesystem::exists(nebula_vlp32)) {
    for (const auto& e : std::filesystem::recursive_directory_iterator(nebula_vlp32)) {
      if (e.path().extension() == ".pcap")
        cases.push_back({e.path().string(), "VLP-32C", "(VLP-32C firing)"});
    }
  }
  for (const Case& c : cases) {
    SCOPED_TRACE(c.pcap);
    REQUIRE_REAL(c.pcap);
    auto stream = make(spec_of("auto"));
    const StreamRun run = run_pcap(*stream, c.pcap);
    EXPECT_EQ(stream->model().name, c.model);
    EXPECT_NE(stream->detection().find(c.evidence), std::string::npos) << stream->detection();
    EXPECT_FALSE(run.sink.sweeps.empty());
    ASSERT_FALSE(run.sink.notices.empty());
    EXPECT_NE(run.sink.notices[0].find(c.model), std::string::npos);
    expect_balanced(stream->counters());
  }
  // A 16-laser calibration contradicts HDL-32E timing: no model, every datagram counted.
  const std::string cal = std::string(LIOD_REAL_DATA_DIR) +
                          "/nebula/src/nebula_velodyne/nebula_velodyne_decoders/calibration/"
                          "VLP16.yaml";
  auto contradicted = make(spec_of("auto", "", cal));
  const StreamRun bad = run_pcap(*contradicted, kMrpt + "sample_velodyne_hdl32.pcap");
  EXPECT_TRUE(bad.sink.sweeps.empty());
  EXPECT_NE(contradicted->detection().find("contradicts"), std::string::npos)
      << contradicted->detection();
  EXPECT_EQ(contradicted->counters().drops[sensor::DropReason::kWrongProduct], 500u);
  expect_balanced(contradicted->counters());
}

#ifdef LIOD_HAVE_HESAI
TEST(SensorAuto, HesaiModelsFromTheirHeaders) {
  const HesaiCase cases[] = {
      {"PandarXT32", "xt32", "1673400677802009732", "", "PandarXT32.csv"},
      {"PandarXT16", "xt16", "1732848127890747768", "", "PandarXT16.csv"},
      {"Pandar64", "64", "1673403880599376836", "", "Pandar64.csv"},
      {"Pandar40P", "40p", "1673400149412331409", "", "Pandar40P.csv"},
      {"PandarQT64", "qt64", "1673401195788312575", "", "PandarQT64.csv"},
  };
  for (const HesaiCase& c : cases) {
    SCOPED_TRACE(c.model);
    const std::string pcap = kNebulaHesai + "nebula_hesai/test_resources/decoder_ground_truth/" +
                             c.dir + "/" + c.bag + "/" + c.bag + "_0_extracted.pcap";
    REQUIRE_REAL(pcap);
    auto stream = make(
        spec_of("auto", "", kNebulaHesai + "nebula_hesai_decoders/calibration/" + c.calibration));
    const StreamRun run = run_pcap(*stream, pcap);
    EXPECT_EQ(stream->model().name, c.model);
    EXPECT_NE(stream->detection().find("channels x"), std::string::npos) << stream->detection();
    EXPECT_FALSE(run.sink.sweeps.empty());
    EXPECT_EQ(stream->counters().malformed, 0u);
    expect_balanced(stream->counters());
  }
}
#endif

}  // namespace
