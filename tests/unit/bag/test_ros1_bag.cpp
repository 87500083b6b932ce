#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "liod/bag/bag.hpp"
#include "liod/bag/ros_messages.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "unit/bag/bag_test_writer.hpp"

namespace {

using liod::bag::BagMessage;
using liod::test_support::Ros1BagWriter;

const std::filesystem::path kOusterBag =
    std::filesystem::path(LIOD_REAL_DATA_DIR) / "ouster-sdk/tests/bags/512x10_raw.bag";

std::filesystem::path temp(const std::string& name) {
  return std::filesystem::temp_directory_path() /
         ("liod_ros1_" + name + "_" + std::to_string(::getpid()) + ".bag");
}

std::vector<BagMessage> read_all(liod::bag::BagReader& r, std::string* error = nullptr) {
  std::vector<BagMessage> out;
  BagMessage m;
  while (true) {
    auto more = r.next(m);
    if (!more) {
      if (error != nullptr) *error = more.error();
      break;
    }
    if (!*more) break;
    out.push_back(m);
  }
  return out;
}

TEST(Ros1Bag, RealOusterBagTopicsTypesCounts) {
  if (!std::filesystem::exists(kOusterBag)) {
    GTEST_SKIP() << "no real data at " << kOusterBag;
  }
  auto r = liod::bag::open_bag(kOusterBag);
  ASSERT_TRUE(r) << r.error();
  const auto& t = (*r)->topics();
  ASSERT_EQ(t.size(), 3U);
  std::map<std::string, std::pair<std::string, std::uint64_t>> m;
  for (const auto& x : t) m[x.name] = {x.type, x.count};
  EXPECT_EQ(m["/os_node0/lidar_packets"],
            std::make_pair(std::string("ouster_ros/PacketMsg"), std::uint64_t{32}));
  EXPECT_EQ(m["/os_node0/imu_packets"],
            std::make_pair(std::string("ouster_ros/PacketMsg"), std::uint64_t{10}));
  EXPECT_EQ(m["/os_node0/metadata"],
            std::make_pair(std::string("std_msgs/String"), std::uint64_t{1}));
  std::string err;
  const auto msgs = read_all(**r, &err);
  EXPECT_TRUE(err.empty()) << err;
  ASSERT_EQ(msgs.size(), 43U);
  std::map<std::size_t, std::set<std::size_t>> sizes;
  for (std::size_t i = 0; i < msgs.size(); ++i) {
    if (i > 0) {
      EXPECT_LE(msgs[i - 1].log_time_ns, msgs[i].log_time_ns);
    }
    sizes[msgs[i].topic].insert(msgs[i].data.size());
  }
  const int lidar = liod::bag::find_topic(**r, "/os_node0/lidar_packets");
  const int imu = liod::bag::find_topic(**r, "/os_node0/imu_packets");
  EXPECT_EQ(sizes[static_cast<std::size_t>(lidar)], std::set<std::size_t>{8452});
  EXPECT_EQ(sizes[static_cast<std::size_t>(imu)], std::set<std::size_t>{52});
  EXPECT_EQ((*r)->counters().chunks, 1U);
}

// No pcap in ouster-sdk/tests/pcaps holds these packets (none of their payloads matches), so
// the bag's packets through the driver are compared with the same payloads pushed directly.
TEST(Ros1Bag, RealOusterPacketsThroughTheDriver) {
  if (!std::filesystem::exists(kOusterBag)) {
    GTEST_SKIP() << "no real data at " << kOusterBag;
  }
  auto r = liod::bag::open_bag(kOusterBag);
  ASSERT_TRUE(r) << r.error();
  const auto msgs = read_all(**r);
  const int meta_topic = liod::bag::find_topic(**r, "/os_node0/metadata");
  const int imu = liod::bag::find_topic(**r, "/os_node0/imu_packets");
  std::string meta;
  for (const auto& m : msgs) {
    if (m.topic == static_cast<std::size_t>(meta_topic)) {
      meta = *liod::bag::decode_string(liod::bag::Encoding::kRos1, m.data);
    }
  }
  ASSERT_NE(meta.find("lidar_mode"), std::string::npos);
  const auto meta_path = temp("meta");
  std::ofstream(meta_path) << meta;
  liod::drivers::sensor::SensorSpec spec;
  spec.model = "auto";
  spec.metadata_path = meta_path.string();
  auto s = liod::drivers::sensor::make_lidar_stream(spec);
  ASSERT_TRUE(s) << s.error();
  struct Sink : liod::drivers::sensor::Sink {
    void on_scan(const liod::LidarScan& sc, const liod::drivers::sensor::SweepInfo&) override {
      scans.push_back(sc);
    }
    void on_imu(const liod::ImuSample& x) override { imu.push_back(x); }
    std::vector<liod::LidarScan> scans;
    std::vector<liod::ImuSample> imu;
  } sink;
  std::size_t lidar_packets = 0;
  for (const auto& m : msgs) {
    if (m.topic == static_cast<std::size_t>(meta_topic)) continue;
    auto p = liod::bag::decode_packets(liod::bag::MessageKind::kOusterPacket,
                                       liod::bag::Encoding::kRos1, m.data);
    ASSERT_TRUE(p) << p.error();
    ASSERT_EQ(p->size(), 1U);
    EXPECT_EQ(p->front().bytes.size() + 4, m.data.size());
    liod::drivers::io::UdpDatagram d;
    d.capture_ns = m.log_time_ns;
    const bool is_imu = m.topic == static_cast<std::size_t>(imu);
    d.destination_port = is_imu ? *(*s)->ports().imu : (*s)->ports().lidar;
    d.payload = p->front().bytes;
    const auto res = (*s)->push(d, sink);
    EXPECT_EQ(res, is_imu ? liod::drivers::sensor::PushResult::kImu
                          : liod::drivers::sensor::PushResult::kLidar);
    lidar_packets += is_imu ? 0 : 1;
  }
  (*s)->flush(sink);
  std::filesystem::remove(meta_path);
  EXPECT_EQ(lidar_packets, 32U);
  ASSERT_EQ(sink.scans.size(), 1U);
  EXPECT_GT(sink.scans[0].points.size(), 20000U);  // 512 x 128 columns, returns with range only
  ASSERT_EQ(sink.imu.size(), 10U);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& x : sink.imu) mean += x.accel_mps2 / 10.0;
  EXPECT_NEAR(mean.norm(), 9.8, 1.0);  // m/s^2 (the sensor was moving a little)
}

/// A bag of `n` messages on two topics, their log times out of add() order across chunks.
Ros1BagWriter sample_bag(std::size_t n) {
  Ros1BagWriter w;
  const auto a = w.add_connection("/a", "std_msgs/String");
  const auto b = w.add_connection("/b", "std_msgs/String");
  const auto a2 = w.add_connection("/a", "std_msgs/String");  // a second connection, same topic
  for (std::size_t i = 0; i < n; ++i) {
    // Chunks of 4 with times interleaved: chunk k holds times 10k+{0,5,2,7} (+ offsets).
    const std::int64_t t = 1'700'000'000'000'000'000 + static_cast<std::int64_t>(i) * 1'000'000 +
                           (i % 2 == 1 ? 3'500'000 : 0);
    liod::test_support::MsgWriter m(liod::bag::Encoding::kRos1);
    m.string("msg" + std::to_string(i));
    w.add(i % 3 == 0 ? a : (i % 3 == 1 ? b : a2), t, m.bytes());
  }
  return w;
}

void expect_sample(liod::bag::BagReader& r, std::size_t n) {
  ASSERT_EQ(r.topics().size(), 2U);
  EXPECT_EQ(r.topics()[0].count + r.topics()[1].count, n);
  std::string err;
  const auto msgs = read_all(r, &err);
  EXPECT_TRUE(err.empty()) << err;
  ASSERT_EQ(msgs.size(), n);
  std::set<std::string> seen;
  for (std::size_t i = 0; i < msgs.size(); ++i) {
    if (i > 0) {
      EXPECT_LE(msgs[i - 1].log_time_ns, msgs[i].log_time_ns) << i;
    }
    seen.insert(*liod::bag::decode_string(liod::bag::Encoding::kRos1, msgs[i].data));
  }
  EXPECT_EQ(seen.size(), n);
}

TEST(Ros1Bag, CompressedChunksInTimeOrderAcrossChunks) {
  for (const char* c : {"none", "bz2", "lz4"}) {
    SCOPED_TRACE(c);
    const auto path = temp(c);
    ASSERT_TRUE(sample_bag(40).write(path.string(), c, 4));
    auto r = liod::bag::open_bag(path);
    ASSERT_TRUE(r) << r.error();
    EXPECT_EQ((*r)->format(), "ros1 bag");
    expect_sample(**r, 40);
    EXPECT_EQ((*r)->counters().chunks, 10U);
    std::filesystem::remove(path);
  }
}

TEST(Ros1Bag, SelectDecompressesOnlyTheChunksNeeded) {
  Ros1BagWriter w;
  const auto a = w.add_connection("/a", "std_msgs/String");
  const auto b = w.add_connection("/b", "std_msgs/String");
  for (int i = 0; i < 12; ++i) w.add(i < 8 ? a : b, 1'000'000'000LL * (i + 1), {0, 0, 0, 0});
  const auto path = temp("select");
  ASSERT_TRUE(w.write(path.string(), "lz4", 4));
  auto r = liod::bag::open_bag(path);
  ASSERT_TRUE(r) << r.error();
  (*r)->select({static_cast<std::size_t>(liod::bag::find_topic(**r, "/b"))});
  EXPECT_EQ(read_all(**r).size(), 4U);
  EXPECT_EQ((*r)->counters().chunks, 1U);  // chunks 0 and 1 hold only /a
  std::filesystem::remove(path);
}

TEST(Ros1Bag, UnindexedBagIsScanned) {
  const auto path = temp("unindexed");
  ASSERT_TRUE(sample_bag(30).write(path.string(), "bz2", 4, false));
  auto r = liod::bag::open_bag(path);
  ASSERT_TRUE(r) << r.error();
  EXPECT_NE((*r)->format().find("unindexed"), std::string::npos);
  expect_sample(**r, 30);
  std::filesystem::remove(path);
}

TEST(Ros1Bag, TruncatedBagKeepsTheMessagesBefore) {
  const auto path = temp("trunc");
  ASSERT_TRUE(sample_bag(40).write(path.string(), "none", 4, false));
  const auto full = std::filesystem::file_size(path);
  for (std::uintmax_t cut : {full - 3, full / 2, std::uintmax_t{4200}, std::uintmax_t{20}}) {
    SCOPED_TRACE(cut);
    std::filesystem::resize_file(path, cut);
    auto r = liod::bag::open_bag(path);
    if (!r) {
      EXPECT_FALSE(r.error().empty());
      continue;
    }
    std::string err;
    const auto msgs = read_all(**r, &err);
    EXPECT_LT(msgs.size(), 40U);
    EXPECT_NE(err.find("cut off"), std::string::npos) << err;
  }
  std::filesystem::remove(path);
}

TEST(Ros1Bag, CorruptBytesNeverCrash) {
  const auto path = temp("corrupt");
  ASSERT_TRUE(sample_bag(16).write(path.string(), "lz4", 4));
  std::vector<char> bytes(std::filesystem::file_size(path));
  std::ifstream(path, std::ios::binary)
      .read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  std::uint32_t seed = 12345;
  for (int k = 0; k < 1000; ++k) {
    auto b = bytes;
    for (int j = 0; j < 4; ++j) {
      seed = seed * 1664525U + 1013904223U;
      b[seed % b.size()] = static_cast<char>(seed >> 24);
    }
    std::ofstream(path, std::ios::binary).write(b.data(), static_cast<std::streamsize>(b.size()));
    auto r = liod::bag::open_bag(path);
    if (r) (void)read_all(**r);
  }
  std::filesystem::remove(path);
}

TEST(Ros1Bag, NotABag) {
  const auto path = temp("text");
  std::ofstream(path) << "hello";
  auto r = liod::bag::open_bag(path);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("not a ROS 1 bag"), std::string::npos) << r.error();
  std::filesystem::remove(path);
}

}  // namespace
