// The packet message layouts against real rosbag2 bags (nebula's test data, CDR): every payload
// decode_packets() finds equals, byte for byte and in order, the UDP payloads of the pcap that
// PROVENANCE.txt says was extracted from the same messages. The bags are read here with sqlite3
// directly (the messages table in timestamp order), independent of liod's bag readers.
#include <gtest/gtest.h>
#include <sqlite3.h>

#include <filesystem>
#include <string>
#include <vector>

#include "liod/bag/ros_messages.hpp"
#include "liod/drivers/io/pcap_reader.hpp"

namespace {

const std::filesystem::path kNebula = std::filesystem::path(LIOD_REAL_DATA_DIR) / "nebula/src";

std::vector<std::vector<std::uint8_t>> db3_messages(const std::filesystem::path& db3) {
  std::vector<std::vector<std::uint8_t>> out;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db3.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    return out;
  }
  sqlite3_stmt* st = nullptr;
  sqlite3_prepare_v2(db, "SELECT data FROM messages ORDER BY timestamp, id", -1, &st, nullptr);
  while (st != nullptr && sqlite3_step(st) == SQLITE_ROW) {
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(st, 0));
    out.emplace_back(p, p + sqlite3_column_bytes(st, 0));
  }
  sqlite3_finalize(st);
  sqlite3_close(db);
  return out;
}

void expect_payloads_match(const std::filesystem::path& db3, const std::filesystem::path& pcap,
                           liod::bag::MessageKind kind, std::size_t payload_size) {
  if (!std::filesystem::exists(db3) || !std::filesystem::exists(pcap)) {
    GTEST_SKIP() << "no real data at " << db3;
  }
  const auto msgs = db3_messages(db3);
  ASSERT_FALSE(msgs.empty());
  auto reader = liod::drivers::io::PcapReader::open(pcap.string());
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::io::UdpDatagram d;
  std::size_t n = 0;
  for (const auto& m : msgs) {
    auto p = liod::bag::decode_packets(kind, liod::bag::Encoding::kCdr, m);
    ASSERT_TRUE(p) << p.error();
    for (const liod::bag::PacketPayload& q : *p) {
      ASSERT_EQ(reader->next(d), liod::drivers::io::ReadStatus::kDatagram) << n;
      EXPECT_EQ(q.bytes.size(), payload_size);
      ASSERT_TRUE(std::equal(q.bytes.begin(), q.bytes.end(), d.payload.begin(), d.payload.end()))
          << "packet " << n;
      EXPECT_GT(q.stamp_ns, 1'600'000'000'000'000'000);
      ++n;
    }
  }
  EXPECT_NE(reader->next(d), liod::drivers::io::ReadStatus::kDatagram) << "pcap has more packets";
  std::printf("%s: %zu messages, %zu packets of %zu B match the pcap\n", db3.filename().c_str(),
              msgs.size(), n, payload_size);
}

TEST(PacketMessagesReal, VelodyneScanVlp16) {
  const auto dir = kNebula /
                   "nebula_velodyne/nebula_velodyne/test_resources/decoder_ground_truth/"
                   "vlp16/1673400471837873222";
  expect_payloads_match(dir / "1673400471837873222_0.db3",
                        dir / "1673400471837873222_extracted.pcap",
                        liod::bag::MessageKind::kVelodyneScan, 1206);
}

TEST(PacketMessagesReal, PandarScan40P) {
  const auto dir = kNebula /
                   "nebula_hesai/nebula_hesai/test_resources/decoder_ground_truth/40p/"
                   "1673400149412331409";
  expect_payloads_match(dir / "1673400149412331409_0.db3",
                        dir / "1673400149412331409_0_extracted.pcap",
                        liod::bag::MessageKind::kPandarScan, 1262);
}

}  // namespace
