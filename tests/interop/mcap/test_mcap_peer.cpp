// BagWriter's MCAP (each compression, chunks overlapping in time) read by Foxglove's @mcap/core:
// its indexed reader (summary, chunk and message indexes, CRCs) and its stream reader (every
// record) find the same channels, schemas, statistics and messages, in log-time order.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "liod/bag/bag.hpp"
#include "liod/bag/bag_writer.hpp"

namespace {

namespace fs = std::filesystem;
using liod::bag::McapCompression;

std::string run(const std::string& cmd, int& status) {
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) {
    status = -1;
    return out;
  }
  char buf[65536];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof(buf), p)) > 0) out.append(buf, n);
  status = ::pclose(p);
  return out;
}

std::string hex(const std::vector<std::uint8_t>& d) {
  static const char* k = "0123456789abcdef";
  std::string s;
  for (const std::uint8_t b : d) {
    s.push_back(k[b >> 4U]);
    s.push_back(k[b & 15U]);
  }
  return s;
}

TEST(McapPeer, FoxgloveMcapCoreReadsLiodsMcap) {
  const fs::path peer = LIOD_MCAP_PEER_DIR;
  int status = 0;
  run("node --version > /dev/null 2>&1", status);
  if (status != 0) GTEST_SKIP() << "node is not installed: no independent MCAP reader";
  if (!fs::exists(peer / "node_modules" / "@mcap" / "core")) {
    GTEST_SKIP() << "@mcap/core is not installed in " << peer
                 << " (tools/install-deps runs npm install there)";
  }
  const fs::path dir = fs::temp_directory_path() / ("liod_mcap_peer_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  for (const auto comp : {McapCompression::kNone, McapCompression::kZstd, McapCompression::kLz4}) {
    SCOPED_TRACE(static_cast<int>(comp));
    const fs::path file = dir / "peer.mcap";
    liod::bag::BagWriterOptions o;
    o.compression = comp;
    o.chunk_size = 8 * 1024;
    auto w = liod::bag::BagWriter::create(file, o);
    ASSERT_TRUE(w) << w.error();
    const std::string schema = "std_msgs/Header header\nuint8[] data\n";
    ASSERT_TRUE((*w)->add_topic("/a", "pkg_a/msg/A", liod::bag::Encoding::kCdr, schema));
    ASSERT_TRUE((*w)->add_topic("/b", "pkg_b/msg/B", liod::bag::Encoding::kCdr, schema));
    // Out-of-order log times, distinct, so chunks overlap and the order is unambiguous.
    std::mt19937_64 rng(5);
    std::vector<std::tuple<std::int64_t, int, std::vector<std::uint8_t>>> sent;
    for (int i = 0; i < 600; ++i) {
      const std::int64_t t = 1'000'000'000 + i * 10 + static_cast<std::int64_t>(rng() % 7) * 1000;
      std::vector<std::uint8_t> d(1 + rng() % 300);
      for (auto& b : d) b = static_cast<std::uint8_t>(rng());
      sent.emplace_back(t + i % 10, static_cast<int>(rng() % 2), std::move(d));
    }
    for (const auto& [t, topic, d] : sent) ASSERT_TRUE((*w)->write(topic, t, d));
    ASSERT_TRUE((*w)->close());
    std::stable_sort(sent.begin(), sent.end(),
                     [](const auto& a, const auto& b) { return std::get<0>(a) < std::get<0>(b); });

    const std::string out = run(
        "cd '" + peer.string() + "' && node read_mcap.mjs '" + file.string() + "' 2>&1", status);
    ASSERT_EQ(status, 0) << out.substr(0, 2000);
    const nlohmann::json j = nlohmann::json::parse(out);
    EXPECT_EQ(j["profile"], "ros2");
    EXPECT_GT(j["chunks"].get<int>(), 10);
    EXPECT_EQ(j["statistics_messages"].get<std::size_t>(), sent.size());
    ASSERT_EQ(j["channels"].size(), 2U);
    EXPECT_EQ(j["channels"][0]["topic"], "/a");
    EXPECT_EQ(j["channels"][1]["schemaName"], "pkg_b/msg/B");
    EXPECT_EQ(j["channels"][0]["messageEncoding"], "cdr");
    EXPECT_EQ(j["channels"][0]["schemaEncoding"], "ros2msg");
    EXPECT_EQ(j["channels"][0]["schema"], schema);
    EXPECT_TRUE(j["stream"]["done"].get<bool>());
    EXPECT_EQ(j["stream"]["messages"].get<std::size_t>(), sent.size());
    EXPECT_EQ(j["stream"]["records"]["ChunkIndex"], j["chunks"]);
    const auto& msgs = j["messages"];
    ASSERT_EQ(msgs.size(), sent.size());
    std::size_t per_channel[2] = {0, 0};
    for (std::size_t i = 0; i < sent.size(); ++i) {
      const auto& [t, topic, d] = sent[i];
      ASSERT_EQ(msgs[i][0].get<int>(), topic + 1) << i;  // channel ids from 1
      ASSERT_EQ(msgs[i][1].get<std::string>(), std::to_string(t)) << i;
      ASSERT_EQ(msgs[i][2].get<std::string>(), hex(d)) << i;
      ++per_channel[topic];
    }
    EXPECT_EQ(j["counts"]["1"].get<std::size_t>(), per_channel[0]);
    EXPECT_EQ(j["counts"]["2"].get<std::size_t>(), per_channel[1]);
  }
  fs::remove_all(dir);
}

}  // namespace
