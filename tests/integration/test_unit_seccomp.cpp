// The daemon under liod.service's system-call filter. This machine has no systemd as PID 1, so
// seccomp_exec (beside this file) loads the filter the unit file declares (SystemCallFilter=,
// SystemCallErrorNumber=, SystemCallArchitectures=) as systemd would and executes the daemon: it
// must run a simulated Ouster recording to its normal exit, publishing odometry, with every
// runtime option that makes extra system calls (SCHED_FIFO, mlockall, CPU pinning). The filter
// kills on any call outside the list here (stricter than the unit's EPERM, which the daemon
// could survive unnoticed).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using liod::test_support::free_udp_port;
using liod::test_support::NotifySocket;
using liod::test_support::sh;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

class UnitSeccomp : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("liod_seccomp_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const int rc = sh(std::string(LIOD_SECCOMP_EXEC) + " --probe", dir_ / "probe.log");
    if (rc != 0) {
      GTEST_SKIP() << "SKIPPED: seccomp filters cannot be loaded here: "
                   << slurp(dir_ / "probe.log");
    }
  }
  void TearDown() override { fs::remove_all(dir_); }
  /// seccomp_exec's output for `--try NAME` under the unit's filter (its own action or --kill).
  int try_call(const std::string& name, bool kill) {
    return sh(std::string(LIOD_SECCOMP_EXEC) + " " LIOD_UNIT_FILE + (kill ? " --kill" : "") +
                  " --try " + name,
              dir_ / "try.log");
  }
  fs::path dir_;
};

TEST_F(UnitSeccomp, TheFilterRefusesWhatTheUnitLeavesOutAndAllowsItsExtras) {
  // swapoff is in @privileged (removed): EPERM, the unit's SystemCallErrorNumber; killed with
  // --kill.
  ASSERT_EQ(try_call("swapoff", false), 0) << slurp(dir_ / "try.log");
  EXPECT_NE(slurp(dir_ / "try.log").find("swapoff: returned -1 errno 1\n"), std::string::npos)
      << slurp(dir_ / "try.log");
  const int killed = try_call("swapoff", true);
  EXPECT_TRUE(WIFSIGNALED(killed) || (WIFEXITED(killed) && WEXITSTATUS(killed) == 128 + SIGSYS))
      << killed << slurp(dir_ / "try.log");
  // setpriority is in @resources (removed); sched_setaffinity is added back by the unit.
  ASSERT_EQ(try_call("setpriority", false), 0);
  EXPECT_NE(slurp(dir_ / "try.log").find("errno 1\n"), std::string::npos)
      << slurp(dir_ / "try.log");
  ASSERT_EQ(try_call("sched_setaffinity", true), 0) << slurp(dir_ / "try.log");
  EXPECT_EQ(slurp(dir_ / "try.log").find("errno 1\n"), std::string::npos)
      << slurp(dir_ / "try.log");
}

TEST_F(UnitSeccomp, TheDaemonRunsARecordingToItsNormalExitUnderTheFilter) {
  const fs::path rec = dir_ / "rec";
  ASSERT_EQ(sh(std::string(LIOD_SIM_BIN) + " --out " + rec.string() +
                   " --scene street --duration 6 --rest 2 --seed 5 --wire ouster --quiet",
               dir_ / "sim.log"),
            0)
      << slurp(dir_ / "sim.log");
  const std::uint16_t lidar_port = free_udp_port();
  const std::uint16_t imu_port = free_udp_port();
  const int domain = 40 + ::getpid() % 150;
  NotifySocket notify(dir_ / "notify.sock");
  ASSERT_TRUE(notify.ok());
  std::vector<std::string> args = {LIOD_SECCOMP_EXEC,
                                   LIOD_UNIT_FILE,
                                   "--kill",
                                   "--",
                                   LIOD_BIN,
                                   "--config",
                                   LIOD_SOURCE_DIR "/config/ouster.yaml"};
  for (const std::string& a :
       {"lidar.metadata=" + (rec / "ouster_metadata.json").string(),
        "lidar.port=" + std::to_string(lidar_port), "lidar.imu_port=" + std::to_string(imu_port),
        "publish.domain_id=" + std::to_string(domain), std::string("publish.cloud=true"),
        std::string("runtime.realtime_priority=5"), std::string("runtime.mlockall=true"),
        std::string("runtime.estimator_cpu=0")}) {
    args.emplace_back("--set");
    args.push_back(a);
  }
  const pid_t daemon = spawn(
      args, dir_ / "liod.log",
      {"NOTIFY_SOCKET=" + (dir_ / "notify.sock").string(), "WATCHDOG_USEC=2000000",
       "CYCLONEDDS_URI=file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml"});
  ASSERT_GT(daemon, 0);
  const bool waiting = notify.wait_for("STATUS=waiting", 20s);
  if (!waiting) ::kill(daemon, SIGKILL);
  ASSERT_TRUE(waiting) << slurp(dir_ / "liod.log");
  // The recording at its pace to the daemon's ports (liod-udp-replay, as a user replays one).
  ASSERT_EQ(sh(std::string(LIOD_UDP_REPLAY_BIN) + " --input " + (rec / "ouster.pcap").string() +
                   " --port 7502:" + std::to_string(lidar_port) +
                   " --port 7503:" + std::to_string(imu_port),
               dir_ / "replay.log"),
            0)
      << slurp(dir_ / "replay.log");
  EXPECT_TRUE(notify.wait_for("READY=1", 5s)) << notify.all() << slurp(dir_ / "liod.log");
  EXPECT_TRUE(notify.wait_for("STATUS=tracking", 5s)) << notify.all();
  ::kill(daemon, SIGTERM);
  const int status = wait_child(daemon, 30s);
  if (status == -1) ::kill(daemon, SIGKILL);
  const std::string log = slurp(dir_ / "liod.log");
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
      << "status " << status << (WIFSIGNALED(status) ? " (signal)" : "") << "\n"
      << log;
  const auto at = log.find(" odometry published");
  ASSERT_NE(at, std::string::npos) << log;
  const auto from = log.rfind(", ", at);
  ASSERT_NE(from, std::string::npos) << log;
  EXPECT_GT(std::stoul(log.substr(from + 2, at - from - 2)), 30U) << log;
  // As root, nothing the options ask for may fail (a refused call would be EPERM from seccomp
  // only if the filter returned errors; here it kills, so this checks the kernel said yes).
  if (::geteuid() == 0) {
    EXPECT_EQ(log.find("SCHED_FIFO refused"), std::string::npos) << log;
    EXPECT_EQ(log.find("mlockall failed"), std::string::npos) << log;
  }
}

}  // namespace
