#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <random>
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
  std::vector<SweepCopy> sweeps;
  std::vector<liod::ImuSample> imu;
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
  // The same packets announced as a VLP-16: the product id disagrees, every packet is rejected.
  auto wrong = make(spec_of("VLP-16"));
  const StreamRun bad = run_pcap(*wrong, pcap);
  EXPECT_TRUE(bad.sink.sweeps.empty());
  EXPECT_EQ(wrong->counters().malformed, 500u);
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

}  // namespace
