// The LiDAR-IMU time offset estimated online (mapping.time_offset_est_en) end to end: liod-sim
// writes a 20 s VLP-16 street walk (head bob and sway: the angular rate changes every step, what
// makes the offset observable) with a J1939 candump log, once clean and once with the IMU's host
// stamps 15 ms late (+1 ms jitter), 2 % LiDAR packet loss and a 0.5 s LiDAR outage; liod-replay
// runs config/vlp16-can.yaml on both. Asserted against the recording's truth (sim.json: the
// log's fixed latency plus the applied mean delay) and against the clean run of the same config.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/eval/metrics.hpp"

namespace {

namespace fs = std::filesystem;
using liod::test_support::sh;
using liod::test_support::slurp;

/// One row of liod-replay --calibration.
struct CalibrationRow {
  double stamp_s = 0.0;
  double offset_s = 0.0;
  double std_s = 0.0;
};

std::vector<CalibrationRow> read_calibration(const fs::path& p) {
  std::vector<CalibrationRow> rows;
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);  // header
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    CalibrationRow r;
    char comma = 0;
    ss >> r.stamp_s >> comma >> r.offset_s >> comma >> r.std_s;
    if (ss) rows.push_back(r);
  }
  return rows;
}

class TimeOffsetEstimation : public ::testing::Test {
 protected:
  static constexpr double kMotionStart_s = 1700000002.0;  // --start-time default + --rest 2 s
  static constexpr const char* kWalk =
      " --scene street --motion walk --lidar VLP-16 --duration 20 --seed 21 --imu-log candump"
      " --threads 2 --quiet";

  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_timeoff_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    for (const char* name : {"clean", "faulted"}) {
      const std::string faults = std::string(name) == "faulted"
                                     ? " --imu-delay 0.015 --imu-jitter 0.001 --packet-loss 0.02"
                                       " --lidar-outage 10,0.5"
                                     : "";
      const fs::path log = dir_ / (std::string(name) + ".simlog");
      ASSERT_EQ(
          sh(std::string(LIOD_SIM_BIN) + " --out " + (dir_ / name).string() + kWalk + faults, log),
          0)
          << slurp(log);
    }
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  /// The offset the estimator should find in recording `rec` [s]: LiDAR minus IMU clock, i.e.
  /// minus (the candump log's fixed latency + the applied mean host delay).
  static double true_offset_s(const std::string& rec) {
    std::ifstream f(dir_ / rec / "sim.json");
    const nlohmann::json j = nlohmann::json::parse(f);
    double delay_s = 0.0;
    if (j.contains("faults") && j["faults"].contains("imu_delay")) {
      delay_s = j["faults"]["imu_delay"]["applied_mean_s"].get<double>();
    }
    return -(j["imu_logs"]["candump"]["latency_ns"].get<double>() * 1e-9 + delay_s);
  }

  struct Run {
    double rpe_pct = 0.0;
    std::vector<CalibrationRow> calibration;
  };
  /// liod-replay of recording `rec` with the J1939 log; `args` extra options.
  static Run replay(const std::string& rec, const std::string& name, const std::string& args) {
    const fs::path est = dir_ / (name + ".tum");
    const fs::path cal = dir_ / (name + ".csv");
    const fs::path log = dir_ / (name + ".log");
    const fs::path in = dir_ / rec;
    const int rc = sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                          "/config/vlp16-can.yaml --input " + in.string() + " --imu-input " +
                          (in / "imu.candump").string() + " --trajectory " + est.string() +
                          " --calibration " + cal.string() + " --quiet " + args,
                      log);
    Run r;
    EXPECT_EQ(rc, 0) << slurp(log);
    const auto gt = liod::dataset::read_tum(in / "groundtruth.tum");
    const auto e = liod::dataset::read_tum(est);
    if (!gt || !e) {
      ADD_FAILURE() << name << ": no trajectory\n" << slurp(log);
      return r;
    }
    const auto m = liod::eval::evaluate(*gt, *e);
    if (!m) {
      ADD_FAILURE() << m.error();
      return r;
    }
    r.rpe_pct = m->rpe.trans_pct;
    r.calibration = read_calibration(cal);
    return r;
  }
  /// The estimate at `motion_s` seconds of motion (the last scan at or before).
  static CalibrationRow at(const std::vector<CalibrationRow>& rows, double motion_s) {
    CalibrationRow out;
    for (const CalibrationRow& r : rows) {
      if (r.stamp_s - kMotionStart_s <= motion_s) out = r;
    }
    return out;
  }

  static fs::path dir_;
};
fs::path TimeOffsetEstimation::dir_;

TEST_F(TimeOffsetEstimation, ConvergesWithin1MsAfter10SecondsAndKeepsTheCleanAccuracy) {
  const std::string on = "--set mapping.time_offset_est_en=true";
  const Run clean = replay("clean", "clean_est", on);
  const Run faulted = replay("faulted", "faulted_est", on);
  const Run fixed = replay("faulted", "faulted_fixed", "--set mapping.time_offset_est_en=false");
  const double truth = true_offset_s("faulted");
  ASSERT_NEAR(truth, -0.0155, 0.0005);  // 0.5 ms latency + 15 ms delay
  ASSERT_FALSE(faulted.calibration.empty());

  // From 0 (the configured value) to within 1 ms of the truth after 10 s of motion, and closer
  // at the end; the reported std covers the error.
  const CalibrationRow at10 = at(faulted.calibration, 10.0);
  const CalibrationRow last = faulted.calibration.back();
  EXPECT_NEAR(at10.offset_s, truth, 0.001) << "after 10 s of motion";
  EXPECT_NEAR(last.offset_s, truth, 0.0005) << "at the end";
  EXPECT_GT(last.std_s, 0.0);
  EXPECT_LT(std::abs(last.offset_s - truth), 3.0 * last.std_s);
  // The clean recording's offset (the log's 0.5 ms latency) is found too.
  EXPECT_NEAR(clean.calibration.back().offset_s, true_offset_s("clean"), 0.0005);

  // Relative error within 1.2x of the clean run with the same config; the delay unestimated
  // costs more than that.
  EXPECT_LE(faulted.rpe_pct, 1.2 * clean.rpe_pct)
      << "faulted " << faulted.rpe_pct << " %, clean " << clean.rpe_pct << " %";
  EXPECT_GT(fixed.rpe_pct, 1.15 * faulted.rpe_pct)
      << "without estimation " << fixed.rpe_pct << " %, with " << faulted.rpe_pct << " %";
}

}  // namespace
