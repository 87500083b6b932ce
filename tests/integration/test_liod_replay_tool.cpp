// liod-replay as a user runs it: on a liod-sim recording it writes a TUM trajectory close to the
// ground truth, the stats JSON, the same output on every run, and clear errors for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/eval/metrics.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::sh;
using liod::test_support::slurp;

class LiodReplayTool : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_replay_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    // 2 s at rest, then 6 s of driving on a street, VLP-16: cheap to simulate.
    const int rc = sh(std::string(LIOD_SIM_BIN) + " --out " + (dir_ / "rec").string() +
                          " --scene street --motion drive --duration 6 --lidar VLP-16 --seed 4"
                          " --quiet",
                      dir_.string() + ".simlog");
    ASSERT_EQ(rc, 0) << slurp(dir_.string() + ".simlog");
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_);
    fs::remove(dir_.string() + ".simlog");
  }
  static std::string replay(const std::string& args) {
    return std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
           "/config/sim-os1-64.yaml --input " + (dir_ / "rec").string() + " " + args;
  }
  static fs::path dir_;
};
fs::path LiodReplayTool::dir_;

TEST_F(LiodReplayTool, TracksTheGroundTruthAndWritesStats) {
  const fs::path est = dir_ / "est.tum";
  const fs::path stats = dir_ / "stats.json";
  ASSERT_EQ(
      0, sh(replay("--trajectory " + est.string() + " --stats " + stats.string()), dir_ / "log1"))
      << slurp(dir_ / "log1");
  const auto gt = liod::dataset::read_tum(dir_ / "rec" / "groundtruth.tum");
  const auto e = liod::dataset::read_tum(est);
  ASSERT_TRUE(gt && e);
  // 8 s at 10 Hz, less the ~1 s initialisation window.
  EXPECT_GE(e->size(), 60U);
  const auto r = liod::eval::evaluate(*gt, *e);
  ASSERT_TRUE(r.has_value()) << r.error();
  // The 20 s OS1-64 street run reaches 5 mm; a VLP-16 sees far less, so allow 10 cm.
  EXPECT_LT(r->ate_m.rmse, 0.10);
  EXPECT_EQ(r->matched, e->size());

  const nlohmann::json s = nlohmann::json::parse(slurp(stats));
  for (const char* key : {"scan_time_ms", "stages", "scans_processed", "map_points_final",
                          "peak_rss_mb", "status", "skipped"}) {
    EXPECT_TRUE(s.contains(key)) << key;
  }
  for (const char* q : {"mean", "p50", "p95", "p99", "max"}) {
    EXPECT_GT(s["scan_time_ms"][q].get<double>(), 0.0) << q;
  }
  EXPECT_GT(s["map_points_final"].get<double>(), 1000.0);
  EXPECT_GE(s["scans_processed"].get<std::size_t>(), 60U);
}

TEST_F(LiodReplayTool, SameInputSameOutput) {
  const fs::path a = dir_ / "a.tum";
  const fs::path b = dir_ / "b.tum";
  ASSERT_EQ(0, sh(replay("--quiet --trajectory " + a.string()), dir_ / "loga"));
  ASSERT_EQ(0, sh(replay("--quiet --trajectory " + b.string()), dir_ / "logb"));
  const std::string ta = slurp(a);
  EXPECT_GT(ta.size(), 1000U);
  EXPECT_EQ(ta, slurp(b));
}

TEST_F(LiodReplayTool, ImuRotationRemapsARotatedDevice) {
  // The same drive with the IMU device mounted upside down (rotated 180 deg about x): its samples
  // are R_device_imu * (the IMU frame's). With imu.rotation = R_imu_device the replay recovers
  // the original accuracy; without it the LiDAR extrinsic no longer fits and tracking degrades.
  const fs::path rot = dir_ / "rec_rot";
  fs::remove_all(rot);
  fs::copy(dir_ / "rec", rot, fs::copy_options::recursive);
  auto imu = liod::dataset::read_imu_csv(rot / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  const Eigen::Matrix3d R_imu_device = Eigen::Vector3d(1.0, -1.0, -1.0).asDiagonal();
  for (auto& s : *imu) {
    s.accel_mps2 = R_imu_device.transpose() * s.accel_mps2;
    s.gyro_radps = R_imu_device.transpose() * s.gyro_radps;
  }
  ASSERT_TRUE(liod::dataset::write_imu_csv(rot / "imu.csv", *imu));
  auto run = [&](const std::string& extra, const fs::path& out) {
    return sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                  "/config/sim-os1-64.yaml --input " + rot.string() + " --quiet --trajectory " +
                  out.string() + " " + extra,
              dir_ / "logrot");
  };
  ASSERT_EQ(0, sh(replay("--quiet --trajectory " + (dir_ / "orig.tum").string()), dir_ / "logo"));
  ASSERT_EQ(0, run("--set imu.rotation=[1,0,0,0,-1,0,0,0,-1]", dir_ / "remapped.tum"))
      << slurp(dir_ / "logrot");
  const int rc_plain = run("", dir_ / "plain.tum");
  const auto gt = liod::dataset::read_tum(dir_ / "rec" / "groundtruth.tum");
  const auto orig = liod::dataset::read_tum(dir_ / "orig.tum");
  const auto remapped = liod::dataset::read_tum(dir_ / "remapped.tum");
  ASSERT_TRUE(gt && orig && remapped);
  const auto r_orig = liod::eval::evaluate(*gt, *orig);
  const auto r_remapped = liod::eval::evaluate(*gt, *remapped);
  ASSERT_TRUE(r_orig && r_remapped);
  EXPECT_NEAR(r_remapped->ate_m.rmse, r_orig->ate_m.rmse, 0.01);
  EXPECT_EQ(remapped->size(), orig->size());
  // Without the remapping the position still tracks (ATE aligns positions only), but the
  // reported body orientation is the device's: upside down against the ground truth's. With it,
  // the body's z axis agrees with the ground truth's.
  auto body_z_agreement = [&](const std::vector<liod::StampedPose>& est) {
    const liod::StampedPose& e = est[est.size() / 2];
    const liod::StampedPose* best = &gt->front();
    for (const auto& g : *gt) {
      if (std::llabs(g.stamp_ns - e.stamp_ns) < std::llabs(best->stamp_ns - e.stamp_ns)) best = &g;
    }
    return (e.q * Eigen::Vector3d::UnitZ()).dot(best->q * Eigen::Vector3d::UnitZ());
  };
  EXPECT_GT(body_z_agreement(*remapped), 0.99);
  ASSERT_EQ(rc_plain, 0) << slurp(dir_ / "logrot");
  const auto plain = liod::dataset::read_tum(dir_ / "plain.tum");
  ASSERT_TRUE(plain && !plain->empty());
  EXPECT_LT(body_z_agreement(*plain), -0.99);
}

TEST_F(LiodReplayTool, FaultsReplayToTheDaemonsResetsAndCounters) {
  // The daemon's live policy (liod::LiveOdometry) runs in the replay too: a 2 s IMU outage
  // re-initialises once ("IMU gap of ..."), a 2 s LiDAR outage is bridged without a reset, and a
  // corrupt IMU reading is dropped and counted, as DaemonFaults expects of the daemon.
  const fs::path imu_out = dir_ / "rec_imu_out";
  const fs::path lidar_out = dir_ / "rec_lidar_out";
  for (const fs::path& d : {imu_out, lidar_out}) {
    fs::remove_all(d);
    fs::copy(dir_ / "rec", d, fs::copy_options::recursive);
  }
  auto imu = liod::dataset::read_imu_csv(imu_out / "imu.csv");
  ASSERT_TRUE(imu && !imu->empty());
  const liod::StampNs t0 = imu->front().stamp_ns;
  const liod::StampNs begin_ns = t0 + 4 * liod::kNsPerSecond;
  const liod::StampNs end_ns = t0 + 6 * liod::kNsPerSecond;
  std::vector<liod::ImuSample> kept;
  for (liod::ImuSample s : *imu) {
    if (s.stamp_ns >= begin_ns && s.stamp_ns < end_ns) continue;
    if (kept.size() == 300) s.accel_mps2.x() = 1e6;  // corrupt, in the rest before the outage
    kept.push_back(s);
  }
  ASSERT_TRUE(liod::dataset::write_imu_csv(imu_out / "imu.csv", kept));
  // The sweeps of the LiDAR outage leave the index (scans.csv: index,start_ns,end_ns,...).
  {
    std::ifstream in(lidar_out / "scans.csv");
    std::string line;
    std::string text;
    std::getline(in, line);
    text += line + "\n";
    while (std::getline(in, line)) {
      const std::size_t a = line.find(',');
      const liod::StampNs start_ns = std::stoll(line.substr(a + 1));
      if (start_ns >= begin_ns && start_ns < end_ns) continue;
      text += line + "\n";
    }
    std::ofstream(lidar_out / "scans.csv") << text;
  }
  auto run = [&](const fs::path& rec, const std::string& name) {
    const fs::path stats = dir_ / (name + ".json");
    const int rc = sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                          "/config/sim-os1-64.yaml --input " + rec.string() + " --trajectory " +
                          (dir_ / (name + ".tum")).string() + " --stats " + stats.string(),
                      dir_ / ("log_" + name));
    EXPECT_EQ(rc, 0) << slurp(dir_ / ("log_" + name));
    return nlohmann::json::parse(slurp(stats))["live"];
  };
  const nlohmann::json a = run(imu_out, "imu_out");
  EXPECT_EQ(a["resets"], 1) << a.dump();
  EXPECT_EQ(a["imu_gaps"], 1) << a.dump();
  EXPECT_NEAR(a["last_imu_gap_s"].get<double>(), 2.0, 0.02) << a.dump();
  EXPECT_EQ(a["last_reset"].get<std::string>().rfind("IMU gap of 2.0", 0), 0U) << a.dump();
  EXPECT_EQ(a["imu_implausible"], 1) << a.dump();
  EXPECT_EQ(a["clock_jumps"], 0) << a.dump();
  EXPECT_NE(slurp(dir_ / "log_imu_out").find("estimator re-initialised: IMU gap of"),
            std::string::npos)
      << slurp(dir_ / "log_imu_out");
  const nlohmann::json b = run(lidar_out, "lidar_out");
  EXPECT_EQ(b["resets"], 0) << b.dump();
  EXPECT_EQ(b["lidar_gaps"], 1) << b.dump();
  EXPECT_EQ(b["lidar_gaps_bridged"], 1) << b.dump();
  EXPECT_NEAR(b["last_lidar_gap_s"].get<double>(), 2.0, 0.15) << b.dump();
  EXPECT_EQ(b["imu_gaps"], 0) << b.dump();
}

TEST_F(LiodReplayTool, BadConfigAndInputGiveClearErrors) {
  const fs::path log = dir_ / "logbad";
  const fs::path out = dir_ / "bad.tum";
  EXPECT_EQ(2, WEXITSTATUS(sh(
                   replay("--trajectory " + out.string() + " --set mapping.acc_covv=0.1"), log)));
  EXPECT_NE(slurp(log).find("mapping.acc_covv"), std::string::npos) << slurp(log);
  EXPECT_EQ(
      2, WEXITSTATUS(
             sh(replay("--trajectory " + out.string() + " --set update.max_iteration=-3"), log)));
  EXPECT_NE(slurp(log).find("update.max_iteration"), std::string::npos) << slurp(log);
  EXPECT_EQ(
      1, WEXITSTATUS(sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                            "/config/liod.yaml --input /nonexistent --trajectory " + out.string(),
                        log)));
  EXPECT_NE(slurp(log).find("/nonexistent"), std::string::npos) << slurp(log);
}

}  // namespace
