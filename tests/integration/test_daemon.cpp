// The daemon end to end on loopback, as a user runs it: liod starts from config/ouster.yaml
// (overrides only for the metadata path, the UDP ports and the DDS domain), a simulated Ouster
// recording is sent to its UDP ports at the recorded pace by liod's replayer, liod-echo records
// the published nav_msgs/Odometry, and the trajectory is compared with the ground truth and with
// liod-replay's on the same recording. The
// systemd protocol is checked through a real NOTIFY_SOCKET: READY=1 only after data arrived,
// WATCHDOG=1, STATUS= lines, STOPPING=1 on SIGTERM, exit status 0.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/dataset/map_file.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_replayer.hpp"
#include "liod/eval/metrics.hpp"
#include "sensor_msgs.h"
#include "unit/publish/cyclone_reader.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using liod::test_support::free_udp_port;
using liod::test_support::NotifySocket;
using liod::test_support::sh;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

TEST(Daemon, OusterOnLoopbackPublishesTheTrajectory) {
  const fs::path dir = fs::temp_directory_path() / ("liod_daemon_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path rec = dir / "rec";
  ASSERT_EQ(
      std::system((std::string(LIOD_SIM_BIN) + " --out " + rec.string() +
                   " --scene street --duration 10 --rest 2 --seed 3 --wire ouster --quiet > " +
                   (dir / "sim.log").string() + " 2>&1")
                      .c_str()),
      0)
      << slurp(dir / "sim.log");

  const std::uint16_t lidar_port = free_udp_port();
  const std::uint16_t imu_port = free_udp_port();
  const int domain = 40 + ::getpid() % 150;
  NotifySocket notify(dir / "notify.sock");
  ASSERT_TRUE(notify.ok());
  const std::string cyclone =
      "CYCLONEDDS_URI=file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml";
  std::vector<std::string> args = {LIOD_BIN, "--config", LIOD_SOURCE_DIR "/config/ouster.yaml"};
  for (std::string& a : liod::test_support::sanitizer_overrides()) args.push_back(std::move(a));
  for (const std::string& a :
       {"lidar.metadata=" + (rec / "ouster_metadata.json").string(),
        "lidar.port=" + std::to_string(lidar_port), "lidar.imu_port=" + std::to_string(imu_port),
        "publish.domain_id=" + std::to_string(domain), std::string("publish.cloud=true"),
        "mapping.save_map=" + (dir / "map.pcd").string(), std::string("mapping.save_interval=3")}) {
    args.emplace_back("--set");
    args.push_back(a);
  }
  const pid_t daemon =
      spawn(args, dir / "liod.log",
            {"NOTIFY_SOCKET=" + (dir / "notify.sock").string(), "WATCHDOG_USEC=2000000", cyclone});
  ASSERT_GT(daemon, 0);
  // Sockets are bound once it says it waits for data; READY=1 must not come before the data.
  ASSERT_TRUE(notify.wait_for("STATUS=waiting", 20s)) << slurp(dir / "liod.log");
  for (const auto& m : notify.messages()) EXPECT_EQ(m.find("READY=1"), std::string::npos) << m;

  const fs::path tum = dir / "echo.tum";
  // No --count: liod-echo records until it is interrupted, so it sees the daemon's last pose.
  const pid_t echo = spawn({LIOD_ECHO_BIN, "--domain", std::to_string(domain), "--timeout", "120",
                            "--quiet", "--tum", tum.string()},
                           dir / "echo.log", {cyclone});
  ASSERT_GT(echo, 0);

  // The registered scans (publish.cloud), best effort, read in this process.
  struct Cloud {
    liod::StampNs stamp_ns = 0;
    std::string frame;
    std::uint32_t width = 0;
    std::uint32_t point_step = 0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3f> sample;  // every 50th point
  };
  liod::publish::testing::use_loopback_config();
  liod::publish::testing::CycloneReader<sensor_msgs_msg_dds__PointCloud2_> cloud_reader(
      static_cast<std::uint32_t>(domain), &sensor_msgs_msg_dds__PointCloud2__desc,
      "rt/liod/cloud_registered", /*reliable=*/false, 4);
  ASSERT_TRUE(cloud_reader.ok());
  std::vector<Cloud> clouds;
  std::atomic<bool> stop_clouds{false};
  std::thread cloud_thread([&] {
    while (!stop_clouds.load()) {
      auto c = cloud_reader.take(
          [](const sensor_msgs_msg_dds__PointCloud2_& m) {
            Cloud out;
            out.stamp_ns = static_cast<liod::StampNs>(m.header.stamp.sec) * 1'000'000'000 +
                           m.header.stamp.nanosec;
            out.frame = m.header.frame_id;
            out.width = m.width;
            out.point_step = m.point_step;
            for (std::uint32_t i = 0; i < m.width && m.point_step == 16; ++i) {
              float xyz[3];
              std::memcpy(xyz, m.data._buffer + std::size_t{i} * 16, sizeof xyz);
              out.centroid += Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
              if (i % 50 == 0) out.sample.emplace_back(xyz[0], xyz[1], xyz[2]);
            }
            if (m.width > 0) out.centroid /= m.width;
            return out;
          },
          std::chrono::milliseconds(200));
      if (c) clouds.push_back(std::move(*c));
    }
  });

  // First IMU capture time of the recording, to relate the replayer's pace to the host clock.
  liod::StampNs first_imu_capture_ns = 0;
  {
    liod::drivers::io::PcapFilter f;
    f.destination_ports = {7503};
    auto r = liod::drivers::io::PcapReader::open((rec / "ouster.pcap").string(), f);
    ASSERT_TRUE(r) << r.error();
    liod::drivers::io::UdpDatagram d;
    ASSERT_EQ(r->next(d), liod::drivers::io::ReadStatus::kDatagram);
    first_imu_capture_ns = d.capture_ns;
  }
  std::atomic<liod::StampNs> imu_start_realtime_ns{0};
  auto replay = [&](std::uint16_t recorded, std::uint16_t to, bool imu) {
    liod::drivers::io::PcapFilter f;
    f.destination_ports = {recorded};
    auto r = liod::drivers::io::PcapReader::open((rec / "ouster.pcap").string(), f);
    if (!r) return;
    liod::drivers::io::ReplayOptions o;
    o.port = to;
    if (imu) {
      imu_start_realtime_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                  std::chrono::system_clock::now().time_since_epoch())
                                  .count();
    }
    (void)liod::drivers::io::replay_udp(*r, o);
  };
  std::thread lidar_thread(replay, 7502, lidar_port, false);
  std::thread imu_thread(replay, 7503, imu_port, true);
  const bool ready = notify.wait_for("READY=1", 30s);
  lidar_thread.join();
  imu_thread.join();
  EXPECT_TRUE(ready) << notify.all() << slurp(dir / "liod.log");

  EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 1s));
  EXPECT_TRUE(notify.wait_for("STATUS=tracking", 3s)) << notify.all();
  // SIGUSR2: a map save while running (SIGUSR2 comes before SIGTERM: lower-numbered pending
  // signals are taken first); its outcome is logged at the latest at the stop.
  ::kill(daemon, SIGUSR2);
  // SIGTERM right after the recording's last packet: the scans still in flight must be
  // estimated and published before the daemon exits, within 1 s.
  const auto term_at = std::chrono::steady_clock::now();
  ::kill(daemon, SIGTERM);
  const int daemon_status = wait_child(daemon, 30s);
  const double stop_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - term_at).count();
  EXPECT_TRUE(WIFEXITED(daemon_status) && WEXITSTATUS(daemon_status) == 0)
      << daemon_status << slurp(dir / "liod.log");
  EXPECT_LT(stop_s, 1.0 * liod::test_support::kTimeScale) << "SIGTERM to exit";
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 2s));
  if (daemon_status == -1) ::kill(daemon, SIGKILL);
  stop_clouds = true;
  cloud_thread.join();
  ::kill(echo, SIGINT);
  const int echo_status = wait_child(echo, 30s);
  EXPECT_TRUE(WIFEXITED(echo_status) && WEXITSTATUS(echo_status) == 0) << slurp(dir / "echo.log");

  // The daemon's final summary: how many poses it published, and its latency statistics.
  const std::string log = slurp(dir / "liod.log");
  std::size_t published = 0;
  {
    const auto at = log.find(" odometry published");
    ASSERT_NE(at, std::string::npos) << log;
    const auto from = log.rfind(", ", at);
    ASSERT_NE(from, std::string::npos);
    published = std::stoul(log.substr(from + 2, at - from - 2));
  }
  double scan_p50 = 0, scan_p99 = 0, scan_max = 0, imu_p50 = 0, imu_p99 = 0, imu_max = 0;
  unsigned long scan_n = 0, imu_n = 0;
  {
    const auto at = log.find("latency (received -> published): ");
    ASSERT_NE(at, std::string::npos) << log;
    ASSERT_EQ(
        std::sscanf(log.c_str() + at,
                    "latency (received -> published): scan p50 %lf ms, p99 %lf ms, max %lf "
                    "ms over %lu scans; IMU-rate pose p50 %lf ms, p99 %lf ms, max %lf ms "
                    "over %lu samples",
                    &scan_p50, &scan_p99, &scan_max, &scan_n, &imu_p50, &imu_p99, &imu_max, &imu_n),
        8)
        << log.substr(at);
  }
  EXPECT_EQ(scan_n, published);
  EXPECT_GT(imu_n, 10 * scan_n);  // 100 Hz IMU against a 10 Hz LiDAR, minus initialisation
  // Saves while running: every 3 s (mapping.save_interval) during the 12 s recording, and one on
  // SIGUSR2; each logged with its points, copied between scans, written by the saver thread.
  {
    std::size_t running_saves = 0;
    for (auto at = log.find("points (copy "); at != std::string::npos;
         at = log.find("points (copy ", at + 1)) {
      ++running_saves;
    }
    EXPECT_GE(running_saves, 3U) << log;
    EXPECT_EQ(log.find("map not saved"), std::string::npos) << log;
    EXPECT_NE(log.find("SIGUSR2: saving the map to"), std::string::npos) << log;
  }
  // mapping.save_on_exit: the map, saved at the clean stop, as many points as the log says.
  {
    const auto at = log.rfind("map saved to " + (dir / "map.pcd").string() + ": ");  // the last
    ASSERT_NE(at, std::string::npos) << log;
    const auto index = liod::dataset::read_map_index(dir / "map.pcd");
    ASSERT_TRUE(index) << index.error();
    const std::string count = log.substr(log.find(": ", at) + 2);
    EXPECT_EQ(index->points, std::stoull(count));
    EXPECT_GT(index->points, 1000U);
  }
  EXPECT_TRUE(scan_p50 > 0 && scan_p50 <= scan_p99 && scan_p99 <= scan_max) << log.substr(0);
  EXPECT_TRUE(imu_p50 > 0 && imu_p50 <= imu_p99 && imu_p99 <= imu_max);
  std::printf(
      "daemon latency: scan p50 %.3f ms p99 %.3f ms max %.3f ms (%lu); IMU-rate p50 %.3f "
      "ms p99 %.3f ms max %.3f ms (%lu); SIGTERM to exit %.3f s\n",
      scan_p50, scan_p99, scan_max, scan_n, imu_p50, imu_p99, imu_max, imu_n, stop_s);

  // publish.stamp_source is host: stamps are the sensor clock mapped to the host clock. The
  // replayer sent the first IMU packet at imu_start, so host = sensor + (imu_start - first
  // capture) + the recording's 0.2 ms capture latency, up to the loopback delay.
  auto est = liod::dataset::read_tum(tum);
  auto gt = liod::dataset::read_tum(rec / "groundtruth.tum");
  ASSERT_TRUE(est && gt);
  // Every pose the daemon published arrived, the last one included (reliable QoS, flushed at stop);
  // the 10 s drive gives about 100 scans, of which initialisation takes a few.
  ASSERT_EQ(est->size(), published) << log;
  EXPECT_GT(published, 60U);
  // Registered scans: in the odom frame, stamped like the odometry of the same scan, around
  // the pose of that scan (not around the origin, as points left in the sensor frame would be).
  ASSERT_GT(clouds.size(), published / 2) << "best effort on loopback loses few";
  EXPECT_LE(clouds.size(), published);
  std::size_t stamped_like_a_pose = 0;
  double farthest_centroid_m = 0.0;
  for (const Cloud& c : clouds) {
    EXPECT_EQ(c.frame, "odom");
    EXPECT_EQ(c.point_step, 16U);
    EXPECT_GT(c.width, 500U);
    for (const auto& p : *est) {
      if (std::llabs(p.stamp_ns - c.stamp_ns) > 1000) continue;  // TUM keeps microseconds
      ++stamped_like_a_pose;
      EXPECT_LT((c.centroid - p.p).norm(), 40.0);
      for (const Eigen::Vector3f& q : c.sample) {
        EXPECT_LT((q.cast<double>() - p.p).norm(), 130.0);  // OS1 range 120 m
      }
      farthest_centroid_m = std::max(farthest_centroid_m, c.centroid.norm());
    }
  }
  EXPECT_EQ(stamped_like_a_pose, clouds.size());
  EXPECT_GT(farthest_centroid_m, 20.0) << "the drive leaves the origin; the clouds follow it";
  std::printf("registered clouds: %zu of %zu scans\n", clouds.size(), published);

  const liod::StampNs shift = imu_start_realtime_ns.load() - first_imu_capture_ns + 200'000;
  for (auto& p : *est) p.stamp_ns -= shift;
  const auto r = liod::eval::evaluate(*gt, *est);
  ASSERT_TRUE(r) << r.error();
  // The last pose can lie a few ms past the ground truth's end (host-stamp shift).
  EXPECT_GE(r->matched + 1, est->size());
  EXPECT_LT(r->ate_m.rmse, 0.10) << "ATE " << r->ate_m.rmse;

  // liod-replay on the same recording with the same config: the offline run of the same core.
  const fs::path replay_tum = dir / "replay.tum";
  ASSERT_EQ(sh(std::string(LIOD_REPLAY_BIN) +
                   " --config " LIOD_SOURCE_DIR "/config/ouster.yaml --set lidar.metadata=" +
                   (rec / "ouster_metadata.json").string() + " --input " +
                   (rec / "ouster.pcap").string() + " --trajectory " + replay_tum.string(),
               dir / "replay.log"),
            0)
      << slurp(dir / "replay.log");
  auto replayed = liod::dataset::read_tum(replay_tum);
  ASSERT_TRUE(replayed);
  const auto rr = liod::eval::evaluate(*gt, *replayed);
  ASSERT_TRUE(rr) << rr.error();
  // Live timing (which IMU samples a scan sees first, host-stamp mapping) may differ a little;
  // the accuracy must not.
  EXPECT_LT(std::abs(r->ate_m.rmse - rr->ate_m.rmse), 0.01)
      << "daemon " << r->ate_m.rmse << " m, liod-replay " << rr->ate_m.rmse << " m";
  std::printf(
      "daemon on loopback: %zu poses, ATE RMSE %.4f m, max %.4f m; liod-replay on the "
      "same recording: %zu poses, ATE RMSE %.4f m\n",
      est->size(), r->ate_m.rmse, r->ate_m.max, replayed->size(), rr->ate_m.rmse);
  fs::remove_all(dir);
}

}  // namespace
