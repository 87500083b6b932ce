// The daemon's own faults at start and from signals (issue 12), as a user meets them: the real
// liod started from config/mid360.yaml (a model that needs no sensor file; ports and DDS domain
// overridden) while another socket holds its UDP port, with configuration files that are not
// files (a directory, /dev/zero, a FIFO), too large, or inconsistent, run both as `--config` and
// as `--check-config`, and sent SIGUSR1 and SIGPIPE while it runs.
//
// Synchronisation is on conditions only, each with a deadline: the sd_notify messages, a line
// appearing in the daemon's log, the child's exit.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using liod::test_support::free_udp_port;
using liod::test_support::NotifySocket;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

constexpr const char* kMid360 = LIOD_SOURCE_DIR "/config/mid360.yaml";
constexpr const char* kCyclone =
    "CYCLONEDDS_URI=file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml";

/// A UDP socket holding 0.0.0.0:`port` as a second daemon or a port hijacker would, while the
/// object lives.
class PortHolder {
 public:
  explicit PortHolder(std::uint16_t port)
      : fd_(liod::test_support::bind_udp_sharing("0.0.0.0", port, error_)) {}
  PortHolder(const PortHolder&) = delete;
  PortHolder& operator=(const PortHolder&) = delete;
  ~PortHolder() { ::close(fd_); }
  [[nodiscard]] bool bound() const { return error_ == 0; }

 private:
  int error_ = 0;
  int fd_;
};

class DaemonNet : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("liod_net_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    lidar_port_ = free_udp_port();
    imu_port_ = free_udp_port();
    domain_ = 30 + ::getpid() % 180;
  }
  void TearDown() override {
    for (const pid_t pid : children_) {
      if (::waitpid(pid, nullptr, WNOHANG) == 0) {
        ::kill(pid, SIGKILL);
        (void)wait_child(pid, 10s);
      }
    }
    if (!HasFailure()) fs::remove_all(dir_);
  }

  /// liod with `args` (after the binary), its log in `log_name`, a notify socket.
  pid_t run(const std::vector<std::string>& args, const std::string& log_name = "liod.log") {
    std::vector<std::string> argv = {LIOD_BIN};
    argv.insert(argv.end(), args.begin(), args.end());
    const pid_t pid = spawn(argv, dir_ / log_name,
                            {"NOTIFY_SOCKET=" + (dir_ / "notify.sock").string(), kCyclone});
    if (pid > 0) children_.push_back(pid);
    return pid;
  }
  /// The daemon from config/mid360.yaml on this test's ports and domain, plus `extra` arguments.
  pid_t start(const std::vector<std::string>& extra = {}) {
    std::vector<std::string> args = {"--config", kMid360,
                                     "--set",    "lidar.port=" + std::to_string(lidar_port_),
                                     "--set",    "lidar.imu_port=" + std::to_string(imu_port_),
                                     "--set",    "publish.domain_id=" + std::to_string(domain_)};
    args.insert(args.end(), extra.begin(), extra.end());
    return run(args);
  }
  /// The exit code of a child within `limit` (-1: killed by a signal, or did not exit in time).
  static int exit_code(pid_t pid, std::chrono::seconds limit = 20s) {
    const int status = wait_child(pid, limit);
    if (status == -1) {
      ::kill(pid, SIGKILL);
      (void)wait_child(pid, 10s);
      return -1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  /// Waits until the log contains `needle` (or `limit` passes).
  bool wait_for_log(const std::string& needle, std::chrono::seconds limit,
                    const std::string& log_name = "liod.log") const {
    const auto deadline = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < deadline) {
      if (slurp(dir_ / log_name).find(needle) != std::string::npos) return true;
      ::poll(nullptr, 0, 20);  // a file has no event for "a line was written": re-read, bounded
    }
    return false;
  }
  std::string log(const std::string& name = "liod.log") const { return slurp(dir_ / name); }

  fs::path dir_;
  std::uint16_t lidar_port_ = 0;
  std::uint16_t imu_port_ = 0;
  int domain_ = 0;
  std::vector<pid_t> children_;
};

TEST_F(DaemonNet, HeldPortIsAClearErrorNamingTheKeyAndTheHolder) {
  for (const bool lidar : {true, false}) {
    const std::uint16_t port = lidar ? lidar_port_ : imu_port_;
    const PortHolder holder(port);
    ASSERT_TRUE(holder.bound());
    const pid_t daemon = start();
    ASSERT_GT(daemon, 0);
    EXPECT_EQ(exit_code(daemon), 1) << log();
    const std::string p = std::to_string(port);
    const std::string text = log();
    EXPECT_NE(text.find("UDP port " + p + " (" + (lidar ? "lidar.port" : "lidar.imu_port")),
              std::string::npos)
        << text;
    EXPECT_NE(text.find("another process holds UDP port " + p), std::string::npos) << text;
    EXPECT_NE(text.find("ss -ulpn sport = :" + p), std::string::npos) << text;
    EXPECT_NE(text.find("lidar.share_port false"), std::string::npos) << text;
  }
}

TEST_F(DaemonNet, SharedPortOnRequestWithAWarning) {
  const PortHolder holder(lidar_port_);
  ASSERT_TRUE(holder.bound());
  NotifySocket notify(dir_ / "notify.sock");
  ASSERT_TRUE(notify.ok());
  const pid_t daemon = start({"--set", "lidar.share_port=true"});
  ASSERT_GT(daemon, 0);
  ASSERT_TRUE(notify.wait_for("STATUS=waiting", 20s)) << log();
  EXPECT_NE(log().find("warning: lidar.share_port is true: UDP port " +
                       std::to_string(lidar_port_) + " is bound shared"),
            std::string::npos)
      << log();
  ::kill(daemon, SIGTERM);
  EXPECT_EQ(exit_code(daemon), 0) << log();
}

TEST_F(DaemonNet, Sigusr1LogsTheSummaryAndSigpipeIsIgnored) {
  NotifySocket notify(dir_ / "notify.sock");
  ASSERT_TRUE(notify.ok());
  const pid_t daemon = start();
  ASSERT_GT(daemon, 0);
  ASSERT_TRUE(notify.wait_for("STATUS=waiting", 20s)) << log();
  ASSERT_EQ(::kill(daemon, SIGPIPE), 0);
  ASSERT_EQ(::kill(daemon, SIGUSR1), 0);
  EXPECT_TRUE(wait_for_log("SIGUSR1: 0 scans processed, 0 odometry published", 10s)) << log();
  EXPECT_EQ(::waitpid(daemon, nullptr, WNOHANG), 0) << "ended by a signal\n" << log();
  // Still serving: a second SIGUSR1 is answered too.
  ASSERT_EQ(::kill(daemon, SIGUSR1), 0);
  const auto count_reports = [&] {
    const std::string text = log();
    std::size_t n = 0;
    for (auto at = text.find("SIGUSR1: "); at != std::string::npos;
         at = text.find("SIGUSR1: ", at + 1)) {
      ++n;
    }
    return n;
  };
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (count_reports() < 2 && std::chrono::steady_clock::now() < deadline) {
    ::poll(nullptr, 0, 20);
  }
  EXPECT_EQ(count_reports(), 2U) << log();
  ::kill(daemon, SIGTERM);
  EXPECT_EQ(exit_code(daemon), 0) << log();
  const std::string text = log();
  EXPECT_NE(text.find("stopping on SIGTERM"), std::string::npos) << text;
  EXPECT_NE(text.find("stopped: 0 scans processed"), std::string::npos) << text;
}

TEST_F(DaemonNet, ConfigAndCheckConfigExitAlikeOnEveryConfigError) {
  const fs::path fifo = dir_ / "fifo.yaml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0) << std::strerror(errno);
  const fs::path large = dir_ / "large.yaml";
  {
    std::ofstream out(large);
    for (int i = 0; out.tellp() < 2'000'000; ++i) out << "unknown_key_" << i << ": 1\n";
  }
  const fs::path typo = dir_ / "typo.yaml";
  std::ofstream(typo) << "lidar:\n  model: Mid-360\n  prot: 1\n";
  const fs::path subdir = dir_ / "conf.d";
  fs::create_directories(subdir);
  const std::string same_port = std::to_string(lidar_port_);
  struct Case {
    std::string file;
    std::vector<std::string> sets;
    std::string says;
  };
  const std::vector<Case> cases = {
      {subdir.string(), {}, ": is a directory"},
      {"/dev/zero", {}, "/dev/zero: is a character device"},
      {fifo.string(), {}, ": is a FIFO (named pipe)"},
      {large.string(), {}, "larger than the 1048576 bytes (1 MiB)"},
      {typo.string(), {}, "lidar.prot = 1: unknown key, did you mean lidar.port?"},
      {LIOD_SOURCE_DIR "/config/ouster.yaml",
       {"lidar.metadata=" + (dir_ / "missing.json").string()},
       "lidar.metadata"},
      {kMid360,
       {"lidar.port=" + same_port, "lidar.imu_port=" + same_port},
       "lidar.port and lidar.imu_port are both UDP " + same_port},
      {kMid360, {"imu.source=can"}, "an external IMU is placed on the host clock"},
      {kMid360, {"mapping.mode=localization"}, "mapping.mode localization needs mapping.prior_map"},
      {kMid360,
       {"mapping.mode=mapping_on_prior", "mapping.prior_map=" + (dir_ / "none.pcd").string()},
       "mapping.prior_map: " + (dir_ / "none.pcd").string() + ": cannot open"},
  };
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    std::vector<int> codes;
    for (const char* mode : {"--check-config", "--config"}) {
      std::vector<std::string> args = {mode, c.file, "--set",
                                       "publish.domain_id=" + std::to_string(domain_)};
      for (const std::string& s : c.sets) {
        args.emplace_back("--set");
        args.push_back(s);
      }
      const std::string name = "case" + std::to_string(i) + mode + ".log";
      const pid_t pid = run(args, name);
      ASSERT_GT(pid, 0);
      codes.push_back(exit_code(pid));
      EXPECT_NE(log(name).find(c.says), std::string::npos)
          << mode << " " << c.file << ": " << log(name);
    }
    EXPECT_EQ(codes[0], 2) << c.file << ": "
                           << log("case" + std::to_string(i) + "--check-config.log");
    EXPECT_EQ(codes[1], codes[0]) << c.file << ": "
                                  << log("case" + std::to_string(i) + "--config.log");
  }
}

}  // namespace
