// liod-replay as a user runs it: on a liod-sim recording it writes a TUM trajectory close to the
// ground truth, the stats JSON, the same output on every run, and clear errors for bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/map_file.hpp"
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

TEST_F(LiodReplayTool, SavesTheFinalMapAsAMapFile) {
  // --save-map: liod's map file (map_file.hpp) with every point of the final map, in the frame of
  // the trajectory; an unwritable place is a clear error and exit 1.
  const fs::path map = dir_ / "map.pcd";
  const fs::path stats = dir_ / "map_stats.json";
  const fs::path est = dir_ / "map_est.tum";
  ASSERT_EQ(0, sh(replay("--quiet --trajectory " + est.string() + " --stats " + stats.string() +
                         " --save-map " + map.string()),
                  dir_ / "logmap"))
      << slurp(dir_ / "logmap");
  const auto index = liod::dataset::read_map_index(map);
  ASSERT_TRUE(index) << index.error();
  EXPECT_TRUE(index->liod_map);
  EXPECT_EQ(index->info.frame, "map");
  const nlohmann::json s = nlohmann::json::parse(slurp(stats));
  EXPECT_EQ(index->points, s["map_points_final"].get<std::uint64_t>());
  const auto points = liod::dataset::read_map(map);
  ASSERT_TRUE(points) << points.error();
  // The map surrounds the driven path: its centroid lies within the scene near the trajectory.
  const auto e = liod::dataset::read_tum(est);
  ASSERT_TRUE(e && !e->empty());
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : *points) c += p.cast<double>();
  c /= static_cast<double>(points->size());
  double nearest = 1e9;
  for (const auto& pose : *e) nearest = std::min(nearest, (pose.p - c).head<2>().norm());
  EXPECT_LT(nearest, 40.0);
  const std::string bad = "/proc/no-such-dir/map.pcd";
  EXPECT_NE(0, sh(replay("--quiet --trajectory " + est.string() + " --save-map " + bad),
                  dir_ / "logbad"));
  EXPECT_NE(slurp(dir_ / "logbad").find(bad), std::string::npos) << slurp(dir_ / "logbad");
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

TEST_F(LiodReplayTool, TrajectoryFrameBaseIsTheMountedBaseInOdom) {
  // The IMU 0.3 / -0.1 / 0.5 m off the base, rotated 90 deg about z (R_base_imu).
  const fs::path imu = dir_ / "traj_imu.tum";
  const fs::path base = dir_ / "traj_base.tum";
  const std::string mount =
      " --set frames.imu_in_base.translation=[0.3,-0.1,0.5]"
      " --set frames.imu_in_base.rotation=[0,-1,0,1,0,0,0,0,1]";
  ASSERT_EQ(0, sh(replay("--quiet --trajectory " + imu.string() + mount), dir_ / "logti"));
  ASSERT_EQ(0, sh(replay("--quiet --trajectory-frame base --trajectory " + base.string() + mount),
                  dir_ / "logtb"))
      << slurp(dir_ / "logtb");
  EXPECT_NE(0, sh(replay("--quiet --trajectory-frame lidar --trajectory " + base.string()),
                  dir_ / "logtx"));
  EXPECT_NE(slurp(dir_ / "logtx").find("allowed imu or base"), std::string::npos);
  const auto ti = liod::dataset::read_tum(imu);
  const auto tb = liod::dataset::read_tum(base);
  ASSERT_TRUE(ti && tb);
  ASSERT_EQ(ti->size(), tb->size());
  ASSERT_GT(ti->size(), 10U);
  Eigen::Isometry3d T_base_imu = Eigen::Isometry3d::Identity();
  T_base_imu.linear() =
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T_base_imu.translation() = Eigen::Vector3d(0.3, -0.1, 0.5);
  // The base starts at odom's origin with yaw 0 (REP-105) ...
  const Eigen::Matrix3d R0 = tb->front().q.toRotationMatrix();
  EXPECT_LT(tb->front().p.norm(), 0.05);
  EXPECT_LT(std::abs(std::atan2(R0(1, 0), R0(0, 0))), 0.02);
  // ... and odom is one fixed frame: T_odom_world = T_odom_base T_base_imu T_world_imu^-1, a
  // rotation about z, the same at every pose.
  const Eigen::Isometry3d T_odom_world0 =
      tb->front().isometry() * T_base_imu * ti->front().isometry().inverse();
  EXPECT_NEAR(T_odom_world0.linear()(2, 2), 1.0, 1e-9);
  for (std::size_t i = 0; i < ti->size(); ++i) {
    ASSERT_EQ((*ti)[i].stamp_ns, (*tb)[i].stamp_ns);
    const Eigen::Isometry3d T = (*tb)[i].isometry() * T_base_imu * (*ti)[i].isometry().inverse();
    EXPECT_LT((T.matrix() - T_odom_world0.matrix()).cwiseAbs().maxCoeff(), 1e-6) << i;
  }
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
  // The IMU outage goes LiDAR-only and back (runtime.imu_fallback, the default): no reset.
  EXPECT_EQ(a["resets"], 0) << a.dump();
  EXPECT_EQ(a["imu_fallbacks"], 1) << a.dump();
  EXPECT_EQ(a["imu_returns"], 1) << a.dump();
  EXPECT_EQ(a["mode"], "tight") << a.dump();
  EXPECT_NEAR(a["time_lidar_only_s"].get<double>(), 2.0, 0.25) << a.dump();
  EXPECT_EQ(a["imu_gaps"], 1) << a.dump();
  EXPECT_NEAR(a["last_imu_gap_s"].get<double>(), 2.0, 0.02) << a.dump();
  EXPECT_EQ(a["imu_implausible"], 1) << a.dump();
  EXPECT_EQ(a["clock_jumps"], 0) << a.dump();
  const nlohmann::json b = run(lidar_out, "lidar_out");
  EXPECT_EQ(b["resets"], 0) << b.dump();
  EXPECT_EQ(b["lidar_gaps"], 1) << b.dump();
  EXPECT_EQ(b["lidar_gaps_bridged"], 1) << b.dump();
  EXPECT_NEAR(b["last_lidar_gap_s"].get<double>(), 2.0, 0.15) << b.dump();
  EXPECT_EQ(b["imu_gaps"], 0) << b.dump();
}

/// --health: one line per processed scan, the same statuses as the stats JSON, a pose line for
/// every trajectory pose at its stamp, and the weak axis a unit vector.
TEST_F(LiodReplayTool, HealthCsvHasEveryScanAsTheStatsCountThem) {
  const fs::path est = dir_ / "health.tum";
  const fs::path stats = dir_ / "health.json";
  const fs::path health = dir_ / "health.csv";
  ASSERT_EQ(0, sh(replay("--trajectory " + est.string() + " --stats " + stats.string() +
                         " --health " + health.string() + " --quiet"),
                  dir_ / "loghealth"))
      << slurp(dir_ / "loghealth");
  std::ifstream in(health);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  const auto split = [](const std::string& l) {
    std::vector<std::string> cells;
    std::stringstream ss(l);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    return cells;
  };
  const std::vector<std::string> header = split(line);
  ASSERT_EQ(header.size(), 22U) << line;
  EXPECT_EQ(header[21], "zero_velocity");
  EXPECT_EQ(header[1], "status");
  EXPECT_EQ(header[3], "imu_mode");
  std::map<std::string, std::size_t> statuses;
  std::vector<double> pose_stamps;
  std::size_t rows = 0;
  std::size_t zero_velocity = 0;
  while (std::getline(in, line)) {
    const std::vector<std::string> c = split(line);
    ASSERT_EQ(c.size(), header.size()) << line;
    ++rows;
    ++statuses[c[1]];
    EXPECT_EQ(c[3], "tight") << line;  // this recording's IMU never stops
    zero_velocity += c[21] == "1";
    const double wx = std::stod(c[10]);
    const double wy = std::stod(c[11]);
    const double wz = std::stod(c[12]);
    EXPECT_NEAR(std::sqrt(wx * wx + wy * wy + wz * wz), 1.0, 1e-3) << line;
    if (c[1] == "tracking" || c[1] == "degenerate") {
      EXPECT_GT(std::stoi(c[7]), 100) << line;   // correspondences
      EXPECT_GT(std::stod(c[20]), 0.0) << line;  // scan time
      EXPECT_EQ(c[1] == "degenerate", std::stod(c[9]) < 10000.0) << line;
    }
    if (c[1] == "tracking" || c[1] == "degenerate" || c[1] == "map_initialized") {
      pose_stamps.push_back(std::stod(c[0]));
    }
  }
  const nlohmann::json s = nlohmann::json::parse(slurp(stats));
  std::size_t counted = 0;
  for (const auto& [name, count] : s["status"].items()) {
    EXPECT_EQ(statuses[name], count.get<std::size_t>()) << name;
    counted += count.get<std::size_t>();
  }
  EXPECT_EQ(rows, counted);
  EXPECT_GT(statuses["tracking"], 40U);
  // The recording starts with 2 s at rest, about 1 s of it after initialisation.
  EXPECT_EQ(zero_velocity, s["scans_zero_velocity"].get<std::size_t>());
  EXPECT_GE(zero_velocity, 5U);
  const auto e = liod::dataset::read_tum(est);
  ASSERT_TRUE(e.has_value());
  ASSERT_EQ(e->size(), pose_stamps.size());
  for (std::size_t i = 0; i < e->size(); ++i) {
    EXPECT_NEAR(liod::to_seconds((*e)[i].stamp_ns), pose_stamps[i], 1e-6) << i;
  }
  // An output that cannot be written is a clear error, before any work.
  const fs::path log = dir_ / "loghealthbad";
  EXPECT_EQ(1, WEXITSTATUS(sh(
                   replay("--trajectory " + est.string() + " --health /nonexistent/dir/health.csv"),
                   log)));
  EXPECT_NE(slurp(log).find("/nonexistent/dir/health.csv"), std::string::npos) << slurp(log);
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
