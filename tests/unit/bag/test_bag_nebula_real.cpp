// The real nebula rosbag2 sqlite3 captures (../shared/data/real/nebula, see PROVENANCE.txt there):
// topics and counts as their metadata.yaml lists them, and the packets inside their scan messages
// byte-for-byte the UDP payloads of the *_extracted.pcap made from them, in the same order.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <filesystem>
#include <vector>

#include "liod/bag/bag.hpp"
#include "liod/bag/message_reader.hpp"
#include "liod/drivers/io/pcap_reader.hpp"

namespace {

namespace fs = std::filesystem;
using liod::bag::Encoding;
using liod::bag::MessageReader;

fs::path nebula_dir() {
  return fs::path(LIOD_REAL_DATA_DIR) / "nebula";
}

std::vector<fs::path> db3_files() {
  std::vector<fs::path> out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(nebula_dir(), ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    if (it->path().extension() == ".db3") out.push_back(it->path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

#define SKIP_WITHOUT_NEBULA()                                                                  \
  if (!fs::is_directory(nebula_dir())) {                                                       \
    GTEST_SKIP() << "no real captures at " << nebula_dir() << " (shared/data/real is absent)"; \
  }

// The packets of one scan message: nebula_msgs/msg/NebulaPackets (Header, NebulaPacket[]: Time
// stamp, uint8[] data), velodyne_msgs/msg/VelodyneScan (Header, VelodynePacket[]: Time stamp,
// uint8[1206] data), pandar_msgs/msg/PandarScan (Header, PandarPacket[]: Time stamp, uint8[1500]
// data, uint32 size: the first `size` bytes count), robosense_msgs/msg/RobosenseScan (Header,
// RobosensePacket[]: Time stamp, one uint8 (0 in this capture), uint8[1500] data, uint32 size;
// the layout found in the capture itself, its .msg is not in the snapshot).
bool decode_packets(const std::string& type, std::span<const std::uint8_t> msg,
                    std::vector<std::vector<std::uint8_t>>& packets, std::string& why) {
  auto r = MessageReader::open(Encoding::kCdr, msg);
  if (!r) {
    why = r.error();
    return false;
  }
  liod::bag::RosHeader h;
  std::uint32_t n = 0;
  r->header(h);
  r->length(n, 8);
  for (std::uint32_t i = 0; i < n && r->ok(); ++i) {
    std::int64_t stamp = 0;
    std::span<const std::uint8_t> data;
    r->stamp(stamp);
    if (type == "nebula_msgs/msg/NebulaPackets") {
      r->byte_array(data);
    } else if (type == "velodyne_msgs/msg/VelodyneScan") {
      r->bytes(data, 1206);
    } else if (type == "pandar_msgs/msg/PandarScan" || type == "robosense_msgs/msg/RobosenseScan") {
      std::uint32_t size = 0;
      std::uint8_t lead = 0;
      if (type == "robosense_msgs/msg/RobosenseScan") r->u8(lead);  // a byte before the data
      r->bytes(data, 1500);
      r->u32(size);
      if (size > data.size()) {
        why = "PandarPacket size over 1500";
        return false;
      }
      data = data.first(size);
    } else {
      why = "unknown type " + type;
      return false;
    }
    packets.emplace_back(data.begin(), data.end());
  }
  if (!r->ok()) why = "message malformed";
  return r->ok();
}

// The pcap extracted from `db3`: <stem>_extracted.pcap or, for the Velodyne ones, the stem
// without its "_0".
fs::path pcap_of(const fs::path& db3) {
  std::string stem = db3.stem().string();
  fs::path p = db3.parent_path() / (stem + "_extracted.pcap");
  if (fs::exists(p)) return p;
  if (stem.size() > 2 && stem.ends_with("_0")) stem.resize(stem.size() - 2);
  return db3.parent_path() / (stem + "_extracted.pcap");
}

TEST(BagNebulaReal, TopicsAndCountsAsMetadataYamlLists) {
  SKIP_WITHOUT_NEBULA();
  std::size_t dirs = 0;
  for (const fs::path& db3 : db3_files()) {
    const fs::path dir = db3.parent_path();
    if (!fs::exists(dir / "metadata.yaml")) continue;
    SCOPED_TRACE(dir.string());
    ++dirs;
    const YAML::Node info =
        YAML::LoadFile((dir / "metadata.yaml").string())["rosbag2_bagfile_information"];
    for (const fs::path& p : {dir, db3}) {  // the directory and the file alone
      auto bag = liod::bag::open_bag(p);
      ASSERT_TRUE(bag) << bag.error();
      EXPECT_EQ((*bag)->format(), "rosbag2 sqlite3");
      const auto& topics = (*bag)->topics();
      ASSERT_EQ(topics.size(), info["topics_with_message_count"].size());
      for (const YAML::Node& t : info["topics_with_message_count"]) {
        const int k = liod::bag::find_topic(**bag, t["topic_metadata"]["name"].as<std::string>());
        ASSERT_GE(k, 0);
        EXPECT_EQ(topics[k].type, t["topic_metadata"]["type"].as<std::string>());
        EXPECT_EQ(topics[k].count, t["message_count"].as<std::uint64_t>());
        EXPECT_EQ(topics[k].encoding, Encoding::kCdr);
      }
      // Iterating yields as many messages, in timestamp order.
      liod::bag::BagMessage m;
      std::uint64_t n = 0;
      std::int64_t last = INT64_MIN;
      while (true) {
        auto r = (*bag)->next(m);
        ASSERT_TRUE(r) << r.error();
        if (!*r) break;
        EXPECT_GE(m.log_time_ns, last);
        last = m.log_time_ns;
        ++n;
      }
      EXPECT_EQ(n, info["message_count"].as<std::uint64_t>());
      EXPECT_EQ((*bag)->counters().messages, n);
    }
  }
  EXPECT_GE(dirs, 10U) << "fewer rosbag2 directories than the 14 of PROVENANCE.txt";
}

TEST(BagNebulaReal, ScanPacketsAreTheExtractedPcapPayloads) {
  SKIP_WITHOUT_NEBULA();
  std::size_t compared_bags = 0;
  std::size_t compared_packets = 0;
  for (const fs::path& db3 : db3_files()) {
    const fs::path pcap = pcap_of(db3);
    if (!fs::exists(pcap)) continue;  // the radar captures have none
    SCOPED_TRACE(db3.string());
    auto bag = liod::bag::open_bag(db3);
    ASSERT_TRUE(bag) << bag.error();
    ASSERT_EQ((*bag)->topics().size(), 1U);
    const std::string type = (*bag)->topics()[0].type;
    auto reader = liod::drivers::io::PcapReader::open(pcap.string());
    ASSERT_TRUE(reader) << reader.error();
    liod::bag::BagMessage m;
    std::size_t packets = 0;
    while (true) {
      auto r = (*bag)->next(m);
      ASSERT_TRUE(r) << r.error();
      if (!*r) break;
      std::vector<std::vector<std::uint8_t>> pk;
      std::string why;
      ASSERT_TRUE(decode_packets(type, m.data, pk, why)) << why;
      for (const auto& p : pk) {
        liod::drivers::io::UdpDatagram d;
        ASSERT_EQ(reader->next(d), liod::drivers::io::ReadStatus::kDatagram)
            << "the pcap ends before packet " << packets;
        ASSERT_TRUE(std::equal(p.begin(), p.end(), d.payload.begin(), d.payload.end()))
            << "packet " << packets << ": " << p.size() << " vs " << d.payload.size() << " bytes";
        ++packets;
      }
    }
    liod::drivers::io::UdpDatagram d;
    EXPECT_EQ(reader->next(d), liod::drivers::io::ReadStatus::kEnd) << "the pcap has more packets";
    EXPECT_GT(packets, 0U);
    ++compared_bags;
    compared_packets += packets;
  }
  EXPECT_GE(compared_bags, 12U);
  std::printf("compared %zu bags, %zu packets byte for byte\n", compared_bags, compared_packets);
}

TEST(BagNebulaReal, NotABagIsAClearError) {
  SKIP_WITHOUT_NEBULA();
  // A pcap renamed .db3 is not sqlite; a .db3 opened as MCAP is not MCAP.
  const auto files = db3_files();
  ASSERT_FALSE(files.empty());
  const fs::path tmp = fs::temp_directory_path() / "liod_bag_not_sqlite.db3";
  fs::copy_file(pcap_of(files.back()), tmp, fs::copy_options::overwrite_existing);
  auto bag = liod::bag::open_bag(tmp);
  ASSERT_FALSE(bag);
  EXPECT_NE(bag.error().find("not a rosbag2 sqlite3 file"), std::string::npos) << bag.error();
  fs::remove(tmp);
}

}  // namespace
