// liod-replay on a ROS 1 bag: a liod-sim street recording written as PointCloud2 (ouster_ros's
// layout: t uint32 ns since the header stamp) + sensor_msgs/Imu replays to the trajectory the
// recording directory gives; topic choice errors list the bag's topics.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "integration/process_helpers.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "unit/bag/bag_test_writer.hpp"

namespace fs = std::filesystem;

namespace {

using liod::bag::Encoding;
using liod::test_support::sh;
using liod::test_support::slurp;

class BagReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_bag_replay_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    const int rc = sh(std::string(LIOD_SIM_BIN) + " --out " + (dir_ / "rec").string() +
                          " --scene street --motion drive --duration 4 --lidar VLP-16 --seed 4"
                          " --quiet",
                      dir_.string() + ".simlog");
    ASSERT_EQ(rc, 0) << slurp(dir_.string() + ".simlog");
    write_bag(dir_ / "rec", dir_ / "street.bag", true);
    write_bag(dir_ / "rec", dir_ / "two_imus.bag", false);
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_);
    fs::remove(dir_.string() + ".simlog");
  }
  /// The recording as a bag; each sweep logged with the first IMU sample after its end (the
  /// order the recording directory's reader gives); `one_imu` false adds a second Imu topic.
  static void write_bag(const fs::path& rec, const fs::path& out, bool one_imu) {
    auto index = liod::dataset::read_scan_index(rec);
    ASSERT_TRUE(index) << index.error();
    auto imu = liod::dataset::read_imu_csv(rec / "imu.csv");
    ASSERT_TRUE(imu) << imu.error();
    liod::test_support::Ros1BagWriter w;
    const auto cloud = w.add_connection("/points", "sensor_msgs/PointCloud2");
    const auto imu_c = w.add_connection("/imu", "sensor_msgs/Imu");
    const auto imu2 = one_imu ? 0 : w.add_connection("/imu2", "sensor_msgs/Imu");
    std::size_t next_imu = 0;
    for (const auto& e : *index) {
      auto scan = liod::dataset::read_scan(rec, e);
      ASSERT_TRUE(scan) << scan.error();
      while (next_imu < imu->size() && (*imu)[next_imu].stamp_ns <= e.end_ns) ++next_imu;
      const std::int64_t log = next_imu < imu->size() ? (*imu)[next_imu].stamp_ns : e.end_ns;
      std::vector<std::vector<double>> v;
      for (const auto& p : scan->points) {
        v.push_back({p.x, p.y, p.z, p.intensity, static_cast<double>(p.offset_ns), double(p.ring)});
      }
      w.add(cloud, log,
            liod::test_support::make_cloud(
                Encoding::kRos1, scan->start_ns,
                {{"x", 7}, {"y", 7}, {"z", 7}, {"intensity", 7}, {"t", 6}, {"ring", 4}}, v));
    }
    for (const auto& s : *imu) {
      const double g[3] = {s.gyro_radps.x(), s.gyro_radps.y(), s.gyro_radps.z()};
      const double a[3] = {s.accel_mps2.x(), s.accel_mps2.y(), s.accel_mps2.z()};
      w.add(imu_c, s.stamp_ns, liod::test_support::make_imu(Encoding::kRos1, s.stamp_ns, g, a));
      if (!one_imu)
        w.add(imu2, s.stamp_ns, liod::test_support::make_imu(Encoding::kRos1, s.stamp_ns, g, a));
    }
    // Messages in time order, 200 to a chunk, lz4 as `rosbag record --lz4` writes them.
    ASSERT_TRUE(w.write(out.string(), "lz4", 200));
  }
  static std::string replay(const fs::path& input, const std::string& args) {
    return std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
           "/config/sim-os1-64.yaml --quiet --input " + input.string() + " " + args;
  }
  static fs::path dir_;
};
fs::path BagReplay::dir_;

TEST_F(BagReplay, TrajectoryEqualsTheRecordingDirectorys) {
  const fs::path a = dir_ / "dir.tum";
  const fs::path b = dir_ / "bag.tum";
  ASSERT_EQ(0, sh(replay(dir_ / "rec", "--trajectory " + a.string()), dir_ / "log_dir"))
      << slurp(dir_ / "log_dir");
  ASSERT_EQ(0, sh(replay(dir_ / "street.bag", "--trajectory " + b.string() + " --stats " +
                                                  (dir_ / "stats.json").string()),
                  dir_ / "log_bag"))
      << slurp(dir_ / "log_bag");
  auto ta = liod::dataset::read_tum(a);
  auto tb = liod::dataset::read_tum(b);
  ASSERT_TRUE(ta && tb);
  ASSERT_GT(ta->size(), 30U);
  ASSERT_EQ(ta->size(), tb->size());
  // Not bit for bit: a PointCloud2 has no sweep end, so the bag's sweep ends at its latest point,
  // the recording's at its last firing (LidarScan::end_ns), a few microseconds later when the
  // last firings return nothing; the poses are those stamps' (measured: <= 7 us, 0.31 mm).
  double worst = 0;
  std::int64_t worst_dt = 0;
  for (std::size_t i = 0; i < ta->size(); ++i) {
    const std::int64_t dt = (*ta)[i].stamp_ns - (*tb)[i].stamp_ns;
    EXPECT_GE(dt, 0) << i;
    worst_dt = std::max(worst_dt, dt);
    worst = std::max(worst, ((*ta)[i].p - (*tb)[i].p).norm());
  }
  EXPECT_LE(worst_dt, 100'000) << "largest stamp difference [ns]";
  EXPECT_LT(worst, 2e-3) << "largest position difference [m]";
  std::printf("bag vs directory: %zu poses, stamps <= %lld ns earlier, positions <= %.6f m apart\n",
              ta->size(), static_cast<long long>(worst_dt), worst);
  const std::string stats = slurp(dir_ / "stats.json");
  EXPECT_NE(stats.find("\"undecodable_messages\": 0"), std::string::npos) << stats;
}

TEST_F(BagReplay, TopicChoiceErrorsListTheTopics) {
  const fs::path out = dir_ / "x.tum";
  const int rc =
      sh(replay(dir_ / "two_imus.bag", "--trajectory " + out.string()), dir_ / "log_two");
  EXPECT_NE(rc, 0);
  const std::string log = slurp(dir_ / "log_two");
  EXPECT_NE(log.find("several IMU topics in the bag: give --imu-topic TOPIC"), std::string::npos)
      << log;
  EXPECT_NE(log.find("/imu2  sensor_msgs/Imu"), std::string::npos) << log;
  EXPECT_NE(log.find("/points  sensor_msgs/PointCloud2"), std::string::npos) << log;
  const int rc2 = sh(replay(dir_ / "two_imus.bag",
                            "--imu-topic /imu --lidar-topic /nope --trajectory " + out.string()),
                     dir_ / "log_nope");
  EXPECT_NE(rc2, 0);
  EXPECT_NE(slurp(dir_ / "log_nope").find("--lidar-topic /nope: no such topic"), std::string::npos)
      << slurp(dir_ / "log_nope");
  const int rc3 =
      sh(replay(dir_ / "two_imus.bag", "--imu-topic /points --trajectory " + out.string()),
         dir_ / "log_type");
  EXPECT_NE(rc3, 0);
  EXPECT_NE(slurp(dir_ / "log_type").find("is no IMU type"), std::string::npos)
      << slurp(dir_ / "log_type");
}

// The real Ouster packet bag through liod-replay: topics chosen, metadata from the bag, every
// packet decoded by the Ouster driver (its counters in the stats). One sweep: no pose (exit 1).
TEST_F(BagReplay, RealOusterPacketBag) {
  const fs::path bag = fs::path(LIOD_REAL_DATA_DIR) / "ouster-sdk/tests/bags/512x10_raw.bag";
  if (!fs::exists(bag)) {
    GTEST_SKIP() << "no real data at " << bag;
  }
  const fs::path stats = dir_ / "ouster_stats.json";
  const std::string cmd = std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                          "/config/liod.yaml --input " + bag.string() + " --trajectory " +
                          (dir_ / "ouster.tum").string() + " --stats " + stats.string();
  (void)sh(cmd, dir_ / "log_ouster");
  const std::string log = slurp(dir_ / "log_ouster");
  EXPECT_NE(log.find("LiDAR topic /os_node0/lidar_packets"), std::string::npos) << log;
  EXPECT_NE(log.find("IMU topic /os_node0/imu_packets"), std::string::npos) << log;
  EXPECT_NE(log.find("lidar.metadata from the bag's metadata topic"), std::string::npos) << log;
  const auto j = nlohmann::json::parse(slurp(stats));
  const auto& in = j.at("input_reader");
  EXPECT_EQ(in.at("bag").at("messages"), 42);  // 32 lidar + 10 IMU packets; metadata not asked
  EXPECT_EQ(in.at("bag").at("undecodable_messages"), 0);
  EXPECT_EQ(in.at("decoder").at("lidar_packets"), 32);
  EXPECT_EQ(in.at("decoder").at("imu_samples"), 10);
  EXPECT_EQ(in.at("decoder").at("complete_sweeps"), 1);
  EXPECT_EQ(in.at("decoder").at("malformed"), 0);
}

}  // namespace
