// Installation as a package does it: the unit file passes `systemd-analyze verify` (and a broken
// one does not), `cmake --install` places the binaries, /etc/liod/liod.yaml, cyclonedds.xml and
// the unit, and the installed daemon validates the installed example configuration. The Debian
// packages themselves are built and installed in a chroot by tools/package-test.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>

#include "integration/process_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::sh;
using liod::test_support::slurp;

class Install : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("liod_install_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

TEST_F(Install, UnitFileVerifiesAndABrokenOneDoesNot) {
  // The generated unit names the install paths; point ExecStart at the built daemon so that
  // verify can check the executable too.
  std::string unit = slurp(LIOD_UNIT_FILE);
  ASSERT_FALSE(unit.empty());
  for (const char* key :
       {"Type=notify", "WatchdogSec=", "Restart=on-failure", "DynamicUser=yes",
        "ProtectSystem=strict", "ConfigurationDirectory=liod", "StateDirectory=liod",
        "PrivateDevices=yes", "SystemCallFilter=@system-service",
        "Environment=CYCLONEDDS_URI=file://" LIOD_INSTALL_CONFDIR "/cyclonedds.xml"}) {
    EXPECT_NE(unit.find(key), std::string::npos) << key;
  }
  const std::string installed = std::string(LIOD_INSTALL_BINDIR) + "/liod";
  for (auto p = unit.find(installed); p != std::string::npos; p = unit.find(installed)) {
    unit.replace(p, installed.size(), LIOD_BIN);
  }
  const fs::path good = dir_ / "liod.service";
  std::ofstream(good) << unit;
  // --man=no: Documentation=man:liod(1) is installed by the package (tools/package), not here.
  EXPECT_EQ(sh("systemd-analyze verify --man=no " + good.string(), dir_ / "verify.log"), 0)
      << slurp(dir_ / "verify.log");
  std::string broken = unit;
  broken.replace(broken.find("Type=notify"), 11, "Type=notifyy");
  broken.replace(broken.find("Restart=on-failure"), 18, "Restart=sometimes");
  const fs::path bad = dir_ / "liod-broken.service";
  std::ofstream(bad) << broken;
  sh("systemd-analyze verify --man=no " + bad.string(), dir_ / "verify_bad.log");
  const std::string log = slurp(dir_ / "verify_bad.log");
  EXPECT_NE(log.find("notifyy"), std::string::npos) << log;
}

// `systemd-analyze security` (offline: no systemd as PID 1 here) rates the unit's exposure from
// its hardening settings: 10 is none, the target is 2.0 or below. A unit without the system-call
// filter and the device policy rates worse, so the figure follows the settings.
double exposure(const std::string& log) {
  const std::string marker = "Overall exposure level for ";
  const auto at = log.find(marker);
  if (at == std::string::npos) return -1.0;
  const auto colon = log.find(": ", at);
  return colon == std::string::npos ? -1.0 : std::strtod(log.c_str() + colon + 2, nullptr);
}

TEST_F(Install, UnitExposureIsAtMostTwo) {
  const fs::path unit = dir_ / "liod.service";
  std::ofstream(unit) << slurp(LIOD_UNIT_FILE);
  const int rc = sh("systemd-analyze security --offline=yes --no-pager " + unit.string(),
                    dir_ / "security.log");
  const std::string log = slurp(dir_ / "security.log");
  if (log.find("Overall exposure level") == std::string::npos &&
      log.find("--offline") != std::string::npos) {
    GTEST_SKIP() << "SKIPPED: this systemd-analyze has no --offline security check: " << log;
  }
  const double level = exposure(log);
  ASSERT_GE(level, 0.0) << "rc " << rc << "\n" << log;
  EXPECT_LE(level, 2.0) << log;
  // The same unit with five of its settings commented out.
  std::istringstream lines(slurp(LIOD_UNIT_FILE));
  std::string weaker;
  for (std::string line; std::getline(lines, line);) {
    for (const char* key : {"SystemCallFilter=", "PrivateDevices=yes", "ProtectKernelLogs=yes",
                            "ProtectClock=yes", "ProtectProc=invisible"}) {
      if (line.starts_with(key)) line = "# " + line;
    }
    weaker += line + "\n";
  }
  const fs::path weak = dir_ / "liod-weak.service";
  std::ofstream(weak) << weaker;
  sh("systemd-analyze security --offline=yes --no-pager " + weak.string(), dir_ / "weak.log");
  const double weak_level = exposure(slurp(dir_ / "weak.log"));
  EXPECT_GT(weak_level, level + 0.5) << slurp(dir_ / "weak.log");
}

TEST_F(Install, CmakeInstallPlacesEverything) {
  ASSERT_EQ(sh("DESTDIR=" + dir_.string() + " cmake --install " + LIOD_BUILD_DIR, dir_ / "i.log"),
            0)
      << slurp(dir_ / "i.log");
  const fs::path root = dir_.string() + LIOD_INSTALL_PREFIX;
  for (const char* f :
       {"bin/liod", "bin/liod-replay", "bin/liod-sim", "bin/liod-echo", "bin/liod-decode",
        "bin/liod-config", "lib/systemd/system/liod.service", "share/liod/config/ouster.yaml"}) {
    EXPECT_TRUE(fs::exists(root / f)) << f;
  }
  const fs::path conf = dir_.string() + LIOD_INSTALL_CONFDIR + "/liod.yaml";
  ASSERT_TRUE(fs::exists(conf)) << conf;
  EXPECT_TRUE(fs::exists(dir_.string() + LIOD_INSTALL_CONFDIR + "/cyclonedds.xml"));
  // The installed daemon runs and rejects a config whose sensor file is missing, naming it.
  EXPECT_EQ(sh((root / "bin/liod").string() + " --version", dir_ / "v.log"), 0);
  EXPECT_NE(slurp(dir_ / "v.log").find("liod 0."), std::string::npos);
  const int rc = sh((root / "bin/liod").string() + " --check-config " +
                        (root / "share/liod/config/ouster.yaml").string() +
                        " --set lidar.metadata=/nonexistent/meta.json",
                    dir_ / "c.log");
  EXPECT_EQ(WEXITSTATUS(rc), 2) << slurp(dir_ / "c.log");
  EXPECT_NE(slurp(dir_ / "c.log").find("/nonexistent/meta.json"), std::string::npos)
      << slurp(dir_ / "c.log");
}

}  // namespace
