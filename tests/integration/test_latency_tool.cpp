// tools/latency, the daemon's latency measurement the README reports (issue 16): its load option
// is checked before anything runs, and a short drive under LIOD_LATENCY_LOAD=cpu1 prints the
// latency and its breakdown and leaves no stress-ng behind. No timing is asserted: the figures
// depend on the machine.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <string>

#include "integration/process_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::free_udp_port;
using liod::test_support::sh;
using liod::test_support::slurp;

fs::path scratch(const char* name) {
  const fs::path dir = fs::temp_directory_path() / (name + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(LatencyTool, RefusesAnUnknownLoadBeforeRunningAnything) {
  const fs::path dir = scratch("liod_latency_bad_");
  const fs::path log = dir / "latency.log";
  const int status = sh("LIOD_LATENCY_LOAD=cpux " + std::string(LIOD_SOURCE_DIR) +
                            "/tools/latency " + (dir / "out").string(),
                        log);
  const std::string text = slurp(log);
  ASSERT_TRUE(WIFEXITED(status)) << text;
  EXPECT_EQ(WEXITSTATUS(status), 2) << text;
  EXPECT_NE(text.find("LIOD_LATENCY_LOAD 'cpux'"), std::string::npos) << text;
  EXPECT_NE(text.find("none or cpuN"), std::string::npos) << text;
  EXPECT_FALSE(fs::exists(dir / "out")) << "nothing simulated for a refused option";
  fs::remove_all(dir);
}

TEST(LatencyTool, ShortDriveUnderLoadPrintsTheBreakdownAndStopsTheLoad) {
  const fs::path dir = scratch("liod_latency_load_");
  if (sh("stress-ng --version", dir / "probe.log") != 0) {
    GTEST_SKIP() << "no stress-ng (tools/install-deps installs it): " << slurp(dir / "probe.log");
  }
  const fs::path log = dir / "latency.log";
  const int domain = 40 + ::getpid() % 150;
  const std::string env =
      "LIOD_BUILD_DIR=" + liod::test_support::build_dir_of(LIOD_SIM_BIN).string() +
      " LIOD_LATENCY_SECONDS=3 LIOD_LATENCY_LOAD=cpu1 LIOD_LATENCY_LIDAR_PORT=" +
      std::to_string(free_udp_port()) +
      " LIOD_LATENCY_IMU_PORT=" + std::to_string(free_udp_port()) +
      " LIOD_LATENCY_DOMAIN=" + std::to_string(domain) + " ";
  const int status = sh(env + LIOD_SOURCE_DIR + "/tools/latency " + (dir / "out").string(), log);
  const std::string text = slurp(log);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << text;
  EXPECT_NE(text.find("load: cpu1"), std::string::npos) << text;
  EXPECT_NE(text.find("latency (received -> published): scan p50"), std::string::npos) << text;
  const auto at = text.find("latency breakdown (p50/p99/max ms): scan received->queued ");
  ASSERT_NE(at, std::string::npos) << text;
  for (const char* stage : {"queued->taken", "taken->update start", "update->pose", "pose->written",
                            "IMU received->queued", "supervision pass"}) {
    EXPECT_NE(text.find(stage, at), std::string::npos) << stage << "\n" << text;
  }
  // The load ran, and is gone once the script returned.
  const auto pid_at = text.find("(pid ");
  ASSERT_NE(pid_at, std::string::npos) << text;
  const pid_t load = static_cast<pid_t>(std::stol(text.substr(pid_at + 5)));
  ASSERT_GT(load, 1);
  errno = 0;
  EXPECT_EQ(::kill(load, 0), -1) << "stress-ng (pid " << load << ") still runs";
  EXPECT_EQ(errno, ESRCH);
  fs::remove_all(dir);
}

}  // namespace
