// liod-sim --bag: the recording as a ROS 2 bag (MCAP and rosbag2 sqlite3): one PointCloud2 per
// sweep of scans.csv with exactly its points, one Imu per line of imu.csv with exactly its values.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "liod/bag/bag.hpp"
#include "liod/bag/message_reader.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"

namespace fs = std::filesystem;
namespace {

using liod::bag::Encoding;
using liod::bag::MessageReader;

struct Cloud {
  liod::bag::RosHeader header;
  std::uint32_t height = 0, width = 0, point_step = 0, row_step = 0;
  std::vector<std::tuple<std::string, std::uint32_t, std::uint8_t, std::uint32_t>> fields;
  bool big_endian = true, dense = true;
  std::span<const std::uint8_t> data;
};

bool decode_cloud(std::span<const std::uint8_t> msg, Cloud& c) {
  auto r = MessageReader::open(Encoding::kCdr, msg);
  if (!r) return false;
  std::uint32_t n = 0;
  r->header(c.header);
  r->u32(c.height);
  r->u32(c.width);
  r->length(n, 4);
  for (std::uint32_t i = 0; i < n && r->ok(); ++i) {
    std::string name;
    std::uint32_t offset = 0, count = 0;
    std::uint8_t type = 0;
    r->string(name);
    r->u32(offset);
    r->u8(type);
    r->u32(count);
    c.fields.emplace_back(name, offset, type, count);
  }
  r->boolean(c.big_endian);
  r->u32(c.point_step);
  r->u32(c.row_step);
  r->byte_array(c.data);
  r->boolean(c.dense);
  return r->ok() && r->remaining() == 0;
}

template <typename T>
T at(std::span<const std::uint8_t> d, std::size_t off) {
  T v{};
  std::memcpy(&v, d.data() + off, sizeof(T));
  return v;
}

void check_bag(const fs::path& rec, const fs::path& bag_path, const std::string& format) {
  auto bag = liod::bag::open_bag(bag_path);
  ASSERT_TRUE(bag) << bag.error();
  EXPECT_EQ((*bag)->format(), format);
  auto index = liod::dataset::read_scan_index(rec);
  ASSERT_TRUE(index) << index.error();
  auto imu = liod::dataset::read_imu_csv(rec / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  const int pts = liod::bag::find_topic(**bag, "/ouster/points");
  const int imt = liod::bag::find_topic(**bag, "/ouster/imu");
  ASSERT_GE(pts, 0);
  ASSERT_GE(imt, 0);
  EXPECT_EQ((*bag)->topics()[pts].type, "sensor_msgs/msg/PointCloud2");
  EXPECT_EQ((*bag)->topics()[imt].type, "sensor_msgs/msg/Imu");
  EXPECT_EQ((*bag)->topics()[pts].count, index->size());
  EXPECT_EQ((*bag)->topics()[imt].count, imu->size());
  ASSERT_GE(index->size(), 20U);

  const std::vector<std::tuple<std::string, std::uint32_t, std::uint8_t, std::uint32_t>> fields = {
      {"x", 0, 7, 1},          {"y", 4, 7, 1},        {"z", 8, 7, 1},
      {"intensity", 16, 7, 1}, {"t", 20, 6, 1},       {"reflectivity", 24, 4, 1},
      {"ring", 26, 4, 1},      {"ambient", 28, 4, 1}, {"range", 32, 6, 1}};
  std::size_t clouds = 0, samples = 0;
  std::int64_t last = INT64_MIN;
  liod::bag::BagMessage m;
  while (true) {
    auto r = (*bag)->next(m);
    ASSERT_TRUE(r) << r.error();
    if (!*r) break;
    ASSERT_GE(m.log_time_ns, last);
    last = m.log_time_ns;
    if (static_cast<int>(m.topic) == pts) {
      ASSERT_LT(clouds, index->size());
      const auto& e = (*index)[clouds];
      Cloud c;
      ASSERT_TRUE(decode_cloud(m.data, c)) << "cloud " << clouds;
      EXPECT_EQ(m.log_time_ns, e.end_ns);
      EXPECT_EQ(c.header.stamp_ns, e.start_ns);
      EXPECT_EQ(c.header.frame_id, "os_lidar");
      EXPECT_EQ(c.height, 1U);
      EXPECT_EQ(c.width, e.points);
      EXPECT_EQ(c.fields, fields);
      EXPECT_FALSE(c.big_endian);
      EXPECT_FALSE(c.dense);
      ASSERT_EQ(c.point_step, 48U);
      ASSERT_EQ(c.data.size(), std::size_t{c.width} * 48);
      // Every cloud of the first three (the first must match exactly; more cost little).
      if (clouds < 3) {
        auto scan = liod::dataset::read_scan(rec, e);
        ASSERT_TRUE(scan) << scan.error();
        ASSERT_EQ(scan->points.size(), c.width);
        for (std::size_t i = 0; i < c.width; ++i) {
          const liod::LidarPoint& p = scan->points[i];
          const std::size_t o = i * 48;
          ASSERT_EQ(at<float>(c.data, o + 0), p.x) << i;
          ASSERT_EQ(at<float>(c.data, o + 4), p.y) << i;
          ASSERT_EQ(at<float>(c.data, o + 8), p.z) << i;
          ASSERT_EQ(at<float>(c.data, o + 16), p.intensity) << i;
          ASSERT_EQ(at<std::uint32_t>(c.data, o + 20), p.offset_ns) << i;
          ASSERT_EQ(at<std::uint16_t>(c.data, o + 26), p.ring) << i;
          const double range = std::sqrt(double{p.x} * p.x + double{p.y} * p.y + double{p.z} * p.z);
          ASSERT_NEAR(at<std::uint32_t>(c.data, o + 32), range * 1000.0, 0.5001) << i;
        }
      }
      ++clouds;
    } else {
      ASSERT_EQ(static_cast<int>(m.topic), imt);
      ASSERT_LT(samples, imu->size());
      const liod::ImuSample& s = (*imu)[samples];
      auto rd = MessageReader::open(Encoding::kCdr, m.data);
      ASSERT_TRUE(rd);
      liod::bag::RosHeader h;
      double q[4], oc[9], g[3], gc[9], a[3], ac[9];
      rd->header(h);
      for (double& v : q) rd->f64(v);
      for (double& v : oc) rd->f64(v);
      for (double& v : g) rd->f64(v);
      for (double& v : gc) rd->f64(v);
      for (double& v : a) rd->f64(v);
      for (double& v : ac) rd->f64(v);
      ASSERT_TRUE(rd->ok() && rd->remaining() == 0) << "imu " << samples;
      EXPECT_EQ(h.stamp_ns, s.stamp_ns);
      EXPECT_EQ(m.log_time_ns, s.stamp_ns);
      EXPECT_EQ(h.frame_id, "os_imu");
      EXPECT_EQ(oc[0], -1.0);
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(g[k], s.gyro_radps[k]);
        EXPECT_EQ(a[k], s.accel_mps2[k]);
      }
      EXPECT_GT(gc[0], 0.0);
      EXPECT_GT(ac[8], 0.0);
      ++samples;
    }
  }
  EXPECT_EQ(clouds, index->size());
  EXPECT_EQ(samples, imu->size());
}

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("liod_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

int sim(const fs::path& out, const std::string& bag_args, const fs::path& log) {
  const std::string cmd = std::string(LIOD_SIM_BIN) + " --out " + out.string() +
                          " --scene street --duration 2 --rest 0.5 --threads 2 --quiet " +
                          bag_args + " > " + log.string() + " 2>&1";
  return std::system(cmd.c_str());
}

TEST(LiodSimBag, McapHoldsTheRecordingsScansAndImu) {
  const fs::path d = temp_dir("sim_bag_mcap");
  ASSERT_EQ(sim(d / "rec", "--bag " + (d / "rec.mcap").string(), d / "log"), 0);
  check_bag(d / "rec", d / "rec.mcap", "mcap");
  fs::remove_all(d);
}

TEST(LiodSimBag, Rosbag2Sqlite3HoldsTheRecordingsScansAndImu) {
  const fs::path d = temp_dir("sim_bag_sqlite");
  ASSERT_EQ(sim(d / "rec", "--bag " + (d / "bag").string(), d / "log"), 0);
  ASSERT_TRUE(fs::exists(d / "bag" / "metadata.yaml"));
  ASSERT_TRUE(fs::exists(d / "bag" / "bag_0.db3"));
  check_bag(d / "rec", d / "bag", "rosbag2 sqlite3");
  fs::remove_all(d);
}

TEST(LiodSimBag, BadFlagsAreUsageErrors) {
  const fs::path d = temp_dir("sim_bag_flags");
  EXPECT_EQ(WEXITSTATUS(sim(d / "a", "--bag x.mcap --bag-compression gzip", d / "log")), 2);
  EXPECT_EQ(WEXITSTATUS(sim(d / "b", "--bag " + (d / "dir").string() + " --bag-compression lz4",
                            d / "log")),
            2);
  EXPECT_EQ(WEXITSTATUS(sim(d / "c", "--bag-compression lz4", d / "log")), 2);
  fs::remove_all(d);
}

}  // namespace
