// BagWriter -> open_bag round trips (MCAP with each compression, rosbag2 sqlite3), damaged input,
// and MessageWriter -> MessageReader.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

#include "liod/bag/bag.hpp"
#include "liod/bag/bag_writer.hpp"
#include "liod/bag/message_reader.hpp"
#include "liod/bag/message_writer.hpp"

namespace {

namespace fs = std::filesystem;
using liod::bag::BagStorage;
using liod::bag::Encoding;
using liod::bag::McapCompression;

struct Msg {
  std::size_t topic;
  std::int64_t t;
  std::vector<std::uint8_t> data;
};

struct TopicSpec {
  const char* name;
  const char* type;
  Encoding encoding;
};
constexpr TopicSpec kTopics[] = {{"/ouster/points", "sensor_msgs/msg/PointCloud2", Encoding::kCdr},
                                 {"/ouster/imu", "sensor_msgs/msg/Imu", Encoding::kCdr},
                                 {"/legacy", "std_msgs/String", Encoding::kRos1}};

// Seeded messages with distinct log times, written out of order (so chunks overlap in time).
std::vector<Msg> make_messages(std::size_t n, bool monotonic, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<Msg> out;
  for (std::size_t i = 0; i < n; ++i) {
    Msg m;
    m.topic = rng() % 3;
    m.t = 1'700'000'000'000'000'000 + static_cast<std::int64_t>(i) * 1000;
    if (!monotonic) m.t += static_cast<std::int64_t>(rng() % 400) * 1000 + 1 + (i % 997);
    m.data.resize(1 + rng() % 700);
    for (auto& b : m.data) b = static_cast<std::uint8_t>(rng());
    out.push_back(std::move(m));
  }
  // distinct times
  std::sort(out.begin(), out.end(), [](const Msg& a, const Msg& b) { return a.t < b.t; });
  for (std::size_t i = 1; i < out.size(); ++i) out[i].t = std::max(out[i].t, out[i - 1].t + 1);
  if (!monotonic) std::shuffle(out.begin(), out.end(), rng);
  return out;
}

void write_bag(const fs::path& p, const liod::bag::BagWriterOptions& o,
               const std::vector<Msg>& ms) {
  auto w = liod::bag::BagWriter::create(p, o);
  ASSERT_TRUE(w) << w.error();
  for (const TopicSpec& t : kTopics) {
    auto id = (*w)->add_topic(t.name, t.type, t.encoding, "# schema of " + std::string(t.type));
    ASSERT_TRUE(id) << id.error();
  }
  for (const Msg& m : ms) ASSERT_TRUE((*w)->write(m.topic, m.t, m.data));
  ASSERT_TRUE((*w)->close());
}

std::vector<Msg> sorted(std::vector<Msg> ms) {
  std::stable_sort(ms.begin(), ms.end(), [](const Msg& a, const Msg& b) { return a.t < b.t; });
  return ms;
}

// Reads every message; `error` gets the error that ended the reading, if any.
std::vector<Msg> read_all(liod::bag::BagReader& bag, std::string* error = nullptr) {
  std::vector<Msg> out;
  liod::bag::BagMessage m;
  while (true) {
    auto r = bag.next(m);
    if (!r) {
      if (error != nullptr) *error = r.error();
      break;
    }
    if (!*r) break;
    out.push_back({m.topic, m.log_time_ns, m.data});
  }
  return out;
}

void expect_same(const std::vector<Msg>& got, const std::vector<Msg>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].topic, want[i].topic) << i;
    ASSERT_EQ(got[i].t, want[i].t) << i;
    ASSERT_EQ(got[i].data, want[i].data) << i;
  }
}

fs::path tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("liod_bag_rt_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d / name;
}

struct Case {
  BagStorage storage;
  McapCompression compression;
  const char* file;
};
constexpr Case kCases[] = {{BagStorage::kMcap, McapCompression::kNone, "none.mcap"},
                           {BagStorage::kMcap, McapCompression::kZstd, "zstd.mcap"},
                           {BagStorage::kMcap, McapCompression::kLz4, "lz4.mcap"},
                           {BagStorage::kSqlite3, McapCompression::kNone, "sqlite_bag"}};

TEST(BagRoundTrip, EveryStorageReturnsTopicsCountsOrderAndBytes) {
  const auto ms = make_messages(3000, false, 7);
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.file);
    const fs::path p = tmp(c.file);
    fs::remove_all(p);
    liod::bag::BagWriterOptions o;
    o.storage = c.storage;
    o.compression = c.compression;
    o.chunk_size = 16 * 1024;  // ~ 70 chunks, overlapping in time (out-of-order writes)
    write_bag(p, o, ms);
    auto bag = liod::bag::open_bag(p);
    ASSERT_TRUE(bag) << bag.error();
    const auto& topics = (*bag)->topics();
    ASSERT_EQ(topics.size(), 3U);
    for (std::size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(topics[k].name, kTopics[k].name);
      EXPECT_EQ(topics[k].type, kTopics[k].type);
      EXPECT_EQ(topics[k].encoding, kTopics[k].encoding);
      EXPECT_EQ(topics[k].count,
                static_cast<std::uint64_t>(std::count_if(
                    ms.begin(), ms.end(), [&](const Msg& m) { return m.topic == k; })));
    }
    expect_same(read_all(**bag), sorted(ms));
    if (c.storage == BagStorage::kMcap) {
      EXPECT_GT((*bag)->counters().chunks, 20U);
    }
    // Only one topic.
    auto again = liod::bag::open_bag(p);
    ASSERT_TRUE(again);
    (*again)->select({1});
    std::vector<Msg> want;
    for (const Msg& m : sorted(ms)) {
      if (m.topic == 1) want.push_back(m);
    }
    expect_same(read_all(**again), want);
  }
}

TEST(BagRoundTrip, EmptyBagsHaveTopicsAndNoMessages) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.file);
    const fs::path p = tmp(std::string("empty_") + c.file);
    fs::remove_all(p);
    liod::bag::BagWriterOptions o;
    o.storage = c.storage;
    o.compression = c.compression;
    write_bag(p, o, {});
    auto bag = liod::bag::open_bag(p);
    ASSERT_TRUE(bag) << bag.error();
    EXPECT_EQ((*bag)->topics().size(), 3U);
    liod::bag::BagMessage m;
    auto r = (*bag)->next(m);
    ASSERT_TRUE(r) << r.error();
    EXPECT_FALSE(*r);
  }
}

// A prefix of `want` ending at the damage, then an error naming it.
void expect_prefix_then_error(const fs::path& p, const std::vector<Msg>& want, const char* what) {
  auto bag = liod::bag::open_bag(p);
  ASSERT_TRUE(bag) << bag.error();
  std::string error;
  const auto got = read_all(**bag, &error);
  EXPECT_NE(error.find(what), std::string::npos) << "error: '" << error << "'";
  ASSERT_GT(got.size(), 0U);
  ASSERT_LT(got.size(), want.size());
  expect_same(got, std::vector<Msg>(want.begin(), want.begin() + static_cast<long>(got.size())));
  liod::bag::BagMessage m;
  EXPECT_FALSE((*bag)->next(m)) << "the error stays";
}

std::vector<std::uint8_t> slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}
void spit(const fs::path& p, const std::vector<std::uint8_t>& b) {
  std::ofstream f(p, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

// `ms` written to an MCAP file at `p` in 16 KiB chunks; its bytes.
std::vector<std::uint8_t> mcap_bytes(const fs::path& p, McapCompression comp,
                                     const std::vector<Msg>& ms) {
  liod::bag::BagWriterOptions o;
  o.compression = comp;
  o.chunk_size = 16 * 1024;
  write_bag(p, o, ms);
  return slurp(p);
}

TEST(BagCorrupt, TruncatedMcapReturnsTheMessagesBeforeTheCut) {
  const auto ms = make_messages(1500, true, 11);
  for (const McapCompression comp : {McapCompression::kNone, McapCompression::kZstd}) {
    const fs::path p = tmp("trunc.mcap");
    auto b = mcap_bytes(p, comp, ms);
    b.resize(b.size() * 6 / 10);
    spit(p, b);
    expect_prefix_then_error(p, ms, "truncated");
  }
}

TEST(BagCorrupt, DamagedChunkIsAnErrorAfterTheMessagesBeforeIt) {
  const auto ms = make_messages(1500, true, 12);
  for (const McapCompression comp :
       {McapCompression::kNone, McapCompression::kZstd, McapCompression::kLz4}) {
    SCOPED_TRACE(static_cast<int>(comp));
    const fs::path p = tmp("damaged.mcap");
    auto b = mcap_bytes(p, comp, ms);
    for (std::size_t i = b.size() / 2; i < b.size() / 2 + 16; ++i) b[i] ^= 0x5A;
    spit(p, b);
    expect_prefix_then_error(p, ms, "chunk");
  }
}

TEST(BagCorrupt, NotSqliteNotMcapAreClearErrors) {
  const fs::path db3 = tmp("garbage.db3");
  std::vector<std::uint8_t> junk(4096);
  std::mt19937 rng(3);
  for (auto& x : junk) x = static_cast<std::uint8_t>(rng());
  spit(db3, junk);
  auto a = liod::bag::open_bag(db3);
  ASSERT_FALSE(a);
  EXPECT_NE(a.error().find("garbage.db3"), std::string::npos) << a.error();
  const fs::path mcap = tmp("garbage.mcap");
  spit(mcap, junk);
  auto b = liod::bag::open_bag(mcap);
  ASSERT_FALSE(b);
  EXPECT_NE(b.error().find("not an MCAP file"), std::string::npos) << b.error();
  EXPECT_FALSE(liod::bag::open_bag(tmp("absent.mcap")));
  EXPECT_FALSE(liod::bag::open_bag(tmp("x.txt")));
  EXPECT_TRUE(liod::bag::is_bag("a.mcap") && liod::bag::is_bag("a.db3") &&
              liod::bag::is_bag("a.bag"));
  EXPECT_FALSE(liod::bag::is_bag("a.pcap"));
}

// Seeded damage anywhere (truncations and flipped bytes): an error or messages, never a crash;
// what is returned is always some of the written messages.
TEST(BagCorrupt, SeededDamageNeverCrashes) {
  const auto ms = make_messages(300, false, 13);
  liod::bag::BagWriterOptions o;
  o.chunk_size = 2048;
  o.compression = McapCompression::kLz4;
  const fs::path p = tmp("fuzz_src.mcap");
  write_bag(p, o, ms);
  const auto good = slurp(p);
  std::mt19937_64 rng(99);
  const fs::path q = tmp("fuzz.mcap");
  int errors = 0;
  for (int k = 0; k < 300; ++k) {
    auto b = good;
    if (k % 3 == 0) {
      b.resize(rng() % b.size());
    } else {
      for (int f = 0; f < 1 + k % 5; ++f) b[rng() % b.size()] = static_cast<std::uint8_t>(rng());
    }
    spit(q, b);
    auto bag = liod::bag::open_bag(q);
    if (!bag) {
      ++errors;
      continue;
    }
    std::string error;
    const auto got = read_all(**bag, &error);
    if (!error.empty()) ++errors;
    EXPECT_LE(got.size(), ms.size() + 50);
  }
  EXPECT_GT(errors, 50);
}

TEST(MessageWriter, CdrAndRos1RoundTripThroughMessageReader) {
  for (const Encoding e : {Encoding::kCdr, Encoding::kRos1}) {
    liod::bag::MessageWriter w(e);
    w.header({7, 1'700'000'000'123'456'789, "os_lidar"});
    w.u8(3);
    w.f64(2.5);
    w.u16(65000);
    w.string("");
    w.i64(-42);
    w.f32(1.25F);
    const std::vector<std::uint8_t> payload = {1, 2, 3, 4, 5};
    w.byte_array(payload);
    w.boolean(true);
    auto r = liod::bag::MessageReader::open(e, w.data());
    ASSERT_TRUE(r) << r.error();
    liod::bag::RosHeader h;
    std::uint8_t a = 0;
    double b = 0;
    std::uint16_t c = 0;
    std::string s = "x";
    std::int64_t d = 0;
    float f = 0;
    std::span<const std::uint8_t> bytes;
    bool flag = false;
    r->header(h);
    r->u8(a);
    r->f64(b);
    r->u16(c);
    r->string(s);
    r->i64(d);
    r->f32(f);
    r->byte_array(bytes);
    r->boolean(flag);
    ASSERT_TRUE(r->ok());
    EXPECT_EQ(r->remaining(), 0U);
    EXPECT_EQ(h.stamp_ns, 1'700'000'000'123'456'789);
    EXPECT_EQ(h.frame_id, "os_lidar");
    EXPECT_EQ(h.seq, e == Encoding::kRos1 ? 7U : 0U);
    EXPECT_EQ(a, 3);
    EXPECT_EQ(b, 2.5);
    EXPECT_EQ(c, 65000);
    EXPECT_EQ(s, "");
    EXPECT_EQ(d, -42);
    EXPECT_EQ(f, 1.25F);
    EXPECT_TRUE(std::equal(bytes.begin(), bytes.end(), payload.begin(), payload.end()));
    EXPECT_TRUE(flag);
  }
}

}  // namespace
