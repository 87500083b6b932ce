// tools/callgrind-scan, the instruction counts per scan that issue 16's changes are judged on: on
// a small recording it counts only inside Odometry::process, the same count on a second run
// (callgrind counts do not depend on the machine's load), and the update among the top functions.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "integration/process_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::sh;
using liod::test_support::slurp;

TEST(CallgrindScan, CountsTheEstimatorsInstructionsPerScanRepeatably) {
  // The host feature: valgrind that runs a program here (it is a tools/install-deps package).
  const fs::path dir = fs::temp_directory_path() / ("liod_callgrind_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  if (sh("valgrind --tool=callgrind --callgrind-out-file=" + (dir / "probe.out").string() +
             " /bin/true",
         dir / "probe.log") != 0) {
    GTEST_SKIP() << "valgrind cannot run a program on this host: " << slurp(dir / "probe.log");
  }
  const fs::path rec = dir / "rec";
  ASSERT_EQ(0, sh(std::string(LIOD_SIM_BIN) + " --out " + rec.string() +
                      " --scene street --motion drive --duration 2 --rest 1 --lidar VLP-16"
                      " --seed 4 --quiet",
                  dir / "sim.log"))
      << slurp(dir / "sim.log");
  const fs::path build = liod::test_support::build_dir_of(LIOD_SIM_BIN);
  nlohmann::json runs[2];
  for (int i = 0; i < 2; ++i) {
    const fs::path out = dir / ("run" + std::to_string(i));
    const fs::path log = dir / ("run" + std::to_string(i) + ".log");
    ASSERT_EQ(0, sh("LIOD_BUILD_DIR=" + build.string() + " python3 " + LIOD_SOURCE_DIR +
                        "/tools/callgrind-scan --input " + rec.string() + " --out " + out.string(),
                    log))
        << slurp(log);
    runs[i] = nlohmann::json::parse(slurp(log));
  }
  const auto& r = runs[0];
  const double per_scan = r["per_updated_scan"].get<double>();
  // A VLP-16 sweep of about 28k points: millions of instructions, not thousands nor billions.
  EXPECT_GT(per_scan, 1e6);
  EXPECT_LT(per_scan, 1e9);
  EXPECT_GT(r["scans_updated"].get<int>(), 10);
  EXPECT_NEAR(per_scan * r["scans_updated"].get<double>(), r["instructions"].get<double>(), 1.0);
  // Only Odometry::process is collected: it is the top function, with every instruction.
  bool update_listed = false;
  for (const auto& t : r["top_inclusive"]) {
    EXPECT_LE(t["ir"].get<double>(), r["instructions"].get<double>());
    update_listed = update_listed || t["function"] == "liod::Iekf::update";
  }
  EXPECT_TRUE(update_listed) << r.dump(2);
  // Repeatable: the same input and config give the same count (within 0.5 %).
  const double a = r["instructions"].get<double>();
  const double b = runs[1]["instructions"].get<double>();
  EXPECT_LT(std::abs(a - b), 0.005 * a) << a << " vs " << b;
  fs::remove_all(dir);
}

}  // namespace
