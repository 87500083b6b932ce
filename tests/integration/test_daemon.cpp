// The daemon end to end on loopback, as a user runs it: liod starts from config/ouster.yaml
// (overrides only for the metadata path, the UDP ports and the DDS domain), a simulated Ouster
// recording is sent to its UDP ports at the recorded pace by liod's replayer, liod-echo records
// the published nav_msgs/Odometry, and the trajectory is compared with the ground truth. The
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

#include "liod/dataset/trajectory_io.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/udp_replayer.hpp"
#include "liod/eval/metrics.hpp"

extern char** environ;

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::uint16_t free_udp_port() {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a));
  socklen_t len = sizeof(a);
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

pid_t spawn(const std::vector<std::string>& args, const fs::path& log,
            const std::vector<std::string>& extra_env) {
  std::vector<std::string> env_store;
  for (char** e = environ; *e != nullptr; ++e) env_store.emplace_back(*e);
  for (const auto& e : extra_env) env_store.push_back(e);
  std::vector<char*> envp;
  for (auto& e : env_store) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> a = args;
  std::vector<char*> argv;
  for (auto& s : a) argv.push_back(s.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&fa, 1, 2);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), envp.data()) != 0) pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return pid;
}

/// Waits for a child with a deadline; returns its wait status, or -1 on time-out.
int wait_child(pid_t pid, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  int status = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) return status;
    // No event to wait on for a child's exit without a SIGCHLD handler: re-check every 20 ms
    // (this bounds the polling, it does not order anything).
    ::poll(nullptr, 0, 20);
  }
  return -1;
}

/// The systemd side of sd_notify: an AF_UNIX datagram socket, read continuously by its own
/// thread (as systemd does: a sender must never block on a full queue).
class NotifySocket {
 public:
  explicit NotifySocket(const fs::path& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un a{};
    a.sun_family = AF_UNIX;
    std::strncpy(a.sun_path, path.c_str(), sizeof(a.sun_path) - 1);
    fs::remove(path);
    ok_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)) == 0;
    reader_ = std::thread([this] {
      while (!stop_.load()) {
        pollfd p{fd_, POLLIN, 0};
        if (::poll(&p, 1, 50) <= 0) continue;
        char buf[4096];
        const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
        if (n <= 0) continue;
        const std::lock_guard lock(mu_);
        messages_.emplace_back(buf, static_cast<std::size_t>(n));
        cv_.notify_all();
      }
    });
  }
  ~NotifySocket() {
    stop_ = true;
    reader_.join();
    ::close(fd_);
    fs::remove(path_);
  }
  bool ok() const { return ok_; }
  /// Waits until a message containing `needle` has arrived (or the time runs out).
  bool wait_for(const std::string& needle, std::chrono::milliseconds limit) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, limit, [&] {
      for (const auto& m : messages_) {
        if (m.find(needle) != std::string::npos) return true;
      }
      return false;
    });
  }
  std::vector<std::string> messages() const {
    const std::lock_guard lock(mu_);
    return messages_;
  }
  std::string all() const {
    std::string s;
    for (const auto& m : messages()) s += m + " | ";
    return s;
  }

 private:
  fs::path path_;
  int fd_ = -1;
  bool ok_ = false;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::string> messages_;
  std::thread reader_;
};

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
  const pid_t daemon =
      spawn({LIOD_BIN, "--config", LIOD_SOURCE_DIR "/config/ouster.yaml", "--set",
             "lidar.metadata=" + (rec / "ouster_metadata.json").string(), "--set",
             "lidar.port=" + std::to_string(lidar_port), "--set",
             "lidar.imu_port=" + std::to_string(imu_port), "--set",
             "publish.domain_id=" + std::to_string(domain)},
            dir / "liod.log",
            {"NOTIFY_SOCKET=" + (dir / "notify.sock").string(), "WATCHDOG_USEC=2000000", cyclone});
  ASSERT_GT(daemon, 0);
  // Sockets are bound once it says it waits for data; READY=1 must not come before the data.
  ASSERT_TRUE(notify.wait_for("STATUS=waiting", 20s)) << slurp(dir / "liod.log");
  for (const auto& m : notify.messages()) EXPECT_EQ(m.find("READY=1"), std::string::npos) << m;

  const fs::path tum = dir / "echo.tum";
  const pid_t echo = spawn({LIOD_ECHO_BIN, "--domain", std::to_string(domain), "--count", "60",
                            "--timeout", "90", "--quiet", "--tum", tum.string()},
                           dir / "echo.log", {cyclone});
  ASSERT_GT(echo, 0);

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

  const int echo_status = wait_child(echo, 120s);
  EXPECT_TRUE(WIFEXITED(echo_status) && WEXITSTATUS(echo_status) == 0) << slurp(dir / "echo.log");
  EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 1s));
  EXPECT_TRUE(notify.wait_for("STATUS=tracking", 3s)) << notify.all();
  ::kill(daemon, SIGTERM);
  const int daemon_status = wait_child(daemon, 30s);
  EXPECT_TRUE(WIFEXITED(daemon_status) && WEXITSTATUS(daemon_status) == 0)
      << daemon_status << slurp(dir / "liod.log");
  EXPECT_TRUE(notify.wait_for("STOPPING=1", 2s));
  if (daemon_status == -1) ::kill(daemon, SIGKILL);

  // publish.stamp_source is host: stamps are the sensor clock mapped to the host clock. The
  // replayer sent the first IMU packet at imu_start, so host = sensor + (imu_start - first
  // capture) + the recording's 0.2 ms capture latency, up to the loopback delay.
  auto est = liod::dataset::read_tum(tum);
  auto gt = liod::dataset::read_tum(rec / "groundtruth.tum");
  ASSERT_TRUE(est && gt);
  ASSERT_EQ(est->size(), 60U);
  const liod::StampNs shift = imu_start_realtime_ns.load() - first_imu_capture_ns + 200'000;
  for (auto& p : *est) p.stamp_ns -= shift;
  const auto r = liod::eval::evaluate(*gt, *est);
  ASSERT_TRUE(r) << r.error();
  EXPECT_EQ(r->matched, est->size());
  EXPECT_LT(r->ate_m.rmse, 0.10) << "ATE " << r->ate_m.rmse;
  std::printf("daemon on loopback: %zu poses, ATE RMSE %.4f m, max %.4f m\n", est->size(),
              r->ate_m.rmse, r->ate_m.max);
  fs::remove_all(dir);
}

}  // namespace
