// The live path end to end on loopback: a real capture replayed by io::replay_udp, received by
// io::UdpReceiver, decoded by the sensor's LidarStream, gives the same sweeps and IMU samples as
// decoding the pcap directly.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_receiver.hpp"
#include "liod/drivers/io/udp_replayer.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"

namespace {

namespace sensor = liod::drivers::sensor;
namespace io = liod::drivers::io;

const std::string kOuster = std::string(LIOD_REAL_DATA_DIR) + "/ouster-sdk/tests/pcaps/";
const std::string kMrpt = std::string(LIOD_REAL_DATA_DIR) + "/mrpt/modules/mrpt_data/tests/";
constexpr liod::StampNs kHourNs = 3600LL * liod::kNsPerSecond;

struct Sweep {
  liod::StampNs start_ns;
  liod::StampNs end_ns;
  std::vector<liod::LidarPoint> points;
  bool complete;
};

class CollectSink final : public sensor::Sink {
 public:
  void on_scan(const liod::LidarScan& scan, const sensor::SweepInfo& info) override {
    sweeps.push_back({scan.start_ns, scan.end_ns, scan.points, info.complete});
  }
  void on_imu(const liod::ImuSample& sample) override { imu.push_back(sample); }
  std::vector<Sweep> sweeps;
  std::vector<liod::ImuSample> imu;
};

sensor::SensorSpec spec_of(const std::string& model, const std::string& metadata,
                           std::uint16_t lidar_port, std::uint16_t imu_port) {
  sensor::SensorSpec spec;
  spec.model = model;
  spec.metadata_path = metadata;
  spec.lidar_port = lidar_port;
  spec.imu_port = imu_port;
  return spec;
}

CollectSink decode_pcap(const sensor::SensorSpec& spec, const std::string& pcap) {
  CollectSink sink;
  auto stream = sensor::make_lidar_stream(spec);
  EXPECT_TRUE(stream.has_value()) << stream.error();
  auto reader = io::PcapReader::open(pcap);
  EXPECT_TRUE(reader.has_value());
  if (!stream || !reader) return sink;
  io::UdpDatagram d;
  while (reader->next(d) == io::ReadStatus::kDatagram) (*stream)->push(d, sink);
  (*stream)->flush(sink);
  return sink;
}

/// Replays the datagrams of `pcap` to `recorded_port` into `receiver` and pushes what arrives.
void replay_port(const std::string& pcap, std::uint16_t recorded_port, io::UdpReceiver& receiver,
                 sensor::LidarStream& stream, sensor::Sink& sink, std::uint64_t& sent) {
  io::PcapFilter filter;
  filter.destination_ports = {recorded_port};
  auto reader = io::PcapReader::open(pcap, filter);
  ASSERT_TRUE(reader.has_value());
  io::ReplayOptions options;
  options.port = receiver.bound_port();
  options.speed = 0.0;  // as fast as possible; loopback delivery is synchronous
  auto stats = io::replay_udp(*reader, options);
  ASSERT_TRUE(stats.has_value()) << stats.error();
  sent = stats->datagrams_sent;
  while (true) {
    auto batch = receiver.receive(0);
    ASSERT_TRUE(batch.has_value());
    if (batch->empty()) break;
    for (const io::UdpDatagram& d : *batch) stream.push(d, sink);
  }
}

io::UdpReceiver open_receiver() {
  io::UdpReceiverOptions options;
  options.bind_address = "127.0.0.1";
  options.source = io::IpAddress::v4(127, 0, 0, 1);
  auto r = io::UdpReceiver::open(options);
  EXPECT_TRUE(r.has_value()) << r.error();
  return std::move(*r);
}

void expect_same_sweeps(const CollectSink& live, const CollectSink& recorded, bool modulo_hour) {
  ASSERT_EQ(live.sweeps.size(), recorded.sweeps.size());
  for (std::size_t i = 0; i < live.sweeps.size(); ++i) {
    const Sweep& a = live.sweeps[i];
    const Sweep& b = recorded.sweeps[i];
    // Velodyne takes the hour from the receive time: only the time within the hour must agree.
    if (modulo_hour) {
      EXPECT_EQ(a.start_ns % kHourNs, b.start_ns % kHourNs) << i;
    } else {
      EXPECT_EQ(a.start_ns, b.start_ns) << i;
    }
    EXPECT_EQ(a.end_ns - a.start_ns, b.end_ns - b.start_ns) << i;
    EXPECT_EQ(a.complete, b.complete) << i;
    ASSERT_EQ(a.points.size(), b.points.size()) << i;
    for (std::size_t k = 0; k < a.points.size(); ++k) {
      ASSERT_EQ(a.points[k].x, b.points[k].x);
      ASSERT_EQ(a.points[k].offset_ns, b.points[k].offset_ns);
      ASSERT_EQ(a.points[k].ring, b.points[k].ring);
    }
  }
}

TEST(LiveStream, Vlp16ReplayedOverLoopbackMatchesThePcap) {
  const std::string pcap = kMrpt + "sample_velodyne_vlp16_gps.pcap";
  if (!std::filesystem::exists(pcap)) GTEST_SKIP() << "no mrpt VLP-16 capture";
  io::UdpReceiver data = open_receiver();
  const sensor::SensorSpec live_spec = spec_of("VLP-16", "", data.bound_port(), 0);
  auto stream = sensor::make_lidar_stream(live_spec);
  ASSERT_TRUE(stream.has_value()) << stream.error();
  CollectSink live;
  std::uint64_t sent = 0;
  replay_port(pcap, 2368, data, **stream, live, sent);
  (*stream)->flush(live);
  EXPECT_EQ(sent, 293u);
  EXPECT_EQ(data.counters().accepted, 293u);
  EXPECT_EQ(data.counters().kernel_drops, 0u);
  EXPECT_EQ((*stream)->counters().lidar_packets, 293u);

  sensor::SensorSpec recorded_spec;
  recorded_spec.model = "VLP-16";
  const CollectSink recorded = decode_pcap(recorded_spec, pcap);
  EXPECT_EQ(recorded.sweeps.size(), 5u);
  expect_same_sweeps(live, recorded, /*modulo_hour=*/true);
}

TEST(LiveStream, OusterLidarAndImuReplayedOverLoopbackMatchThePcap) {
  const std::string pcap = kOuster + "OS-1-64_1024x10_fw20.pcap";
  if (!std::filesystem::exists(pcap)) GTEST_SKIP() << "no Ouster capture";
  const std::string meta = kOuster + "OS-1-64_sensor_config_reduced.json";
  io::UdpReceiver lidar = open_receiver();
  io::UdpReceiver imu = open_receiver();
  auto stream =
      sensor::make_lidar_stream(spec_of("OS1-64", meta, lidar.bound_port(), imu.bound_port()));
  ASSERT_TRUE(stream.has_value()) << stream.error();
  CollectSink live;
  std::uint64_t sent_lidar = 0;
  std::uint64_t sent_imu = 0;
  replay_port(pcap, 7502, lidar, **stream, live, sent_lidar);
  replay_port(pcap, 7503, imu, **stream, live, sent_imu);
  (*stream)->flush(live);
  EXPECT_EQ(sent_lidar, 64u);
  EXPECT_EQ(sent_imu, 11u);
  EXPECT_EQ(lidar.counters().kernel_drops + imu.counters().kernel_drops, 0u);

  const CollectSink recorded = decode_pcap(spec_of("OS1-64", meta, 7502, 7503), pcap);
  ASSERT_EQ(recorded.sweeps.size(), 1u);
  // Ouster stamps come from the packets alone: identical to the nanosecond.
  expect_same_sweeps(live, recorded, /*modulo_hour=*/false);
  ASSERT_EQ(live.imu.size(), recorded.imu.size());
  for (std::size_t i = 0; i < live.imu.size(); ++i) {
    EXPECT_EQ(live.imu[i].stamp_ns, recorded.imu[i].stamp_ns);
    EXPECT_EQ(live.imu[i].accel_mps2, recorded.imu[i].accel_mps2);
    EXPECT_EQ(live.imu[i].gyro_radps, recorded.imu[i].gyro_radps);
  }
}

}  // namespace
