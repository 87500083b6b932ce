// The wire path end to end: liod-sim writes an Ouster recording as the sensor sends it (pcap +
// metadata JSON); liod-replay decodes it with liod's own Ouster driver, stamps everything with the
// sensor clock, takes the extrinsic from the metadata, and reaches the accuracy of the
// simulator's direct (PCD) path on the same drive.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>

#include "integration/process_helpers.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/eval/metrics.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::sh;
using liod::test_support::slurp;

class PcapReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_pcap_replay_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    // A mounting that is not the identity, so a wrong extrinsic would show.
    const int rc = sh(std::string(LIOD_SIM_BIN) + " --out " + (dir_ / "rec").string() +
                          " --scene street --duration 8 --seed 5 --wire ouster"
                          " --extrinsic 0.05,-0.03,0.12,0,0,90 --quiet",
                      dir_ / "sim.log");
    ASSERT_EQ(rc, 0) << slurp(dir_ / "sim.log");
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static std::string replay_pcap(const std::string& extra) {
    return std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
           "/config/ouster.yaml --set lidar.metadata=" +
           (dir_ / "rec/ouster_metadata.json").string() + " --input " +
           (dir_ / "rec/ouster.pcap").string() + " " + extra;
  }
  static fs::path dir_;
};
fs::path PcapReplay::dir_;

TEST_F(PcapReplay, MatchesTheDirectPathAndTheGroundTruth) {
  const fs::path est_pcap = dir_ / "pcap.tum";
  const fs::path stats = dir_ / "pcap.json";
  ASSERT_EQ(0, sh(replay_pcap("--trajectory " + est_pcap.string() + " --stats " + stats.string()),
                  dir_ / "replay_pcap.log"))
      << slurp(dir_ / "replay_pcap.log");
  // The direct path: the same drive from the PCD sweeps and imu.csv, with the extrinsic given
  // by hand (T_imu_lidar of --extrinsic above).
  const fs::path est_dir = dir_ / "dir.tum";
  ASSERT_EQ(0, sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                      "/config/sim-os1-64.yaml --set mapping.extrinsic_T=[0.05,-0.03,0.12]"
                      " --set mapping.extrinsic_R=[0,-1,0,1,0,0,0,0,1] --input " +
                      (dir_ / "rec").string() + " --quiet --trajectory " + est_dir.string(),
                  dir_ / "replay_dir.log"))
      << slurp(dir_ / "replay_dir.log");

  const auto gt = liod::dataset::read_tum(dir_ / "rec" / "groundtruth.tum");
  const auto a = liod::dataset::read_tum(est_pcap);
  const auto b = liod::dataset::read_tum(est_dir);
  ASSERT_TRUE(gt && a && b);
  ASSERT_GE(a->size(), 70U);
  // Sensor-clock stamps: every pose lies on the simulator's clock, scan for scan.
  ASSERT_EQ(a->size(), b->size());
  for (std::size_t i = 0; i < a->size(); ++i) {
    ASSERT_EQ((*a)[i].stamp_ns, (*b)[i].stamp_ns) << i;
  }
  const auto ra = liod::eval::evaluate(*gt, *a);
  const auto rb = liod::eval::evaluate(*gt, *b);
  ASSERT_TRUE(ra && rb);
  EXPECT_EQ(ra->matched, a->size());
  EXPECT_LT(ra->ate_m.rmse, 0.05);
  // Same accuracy class as the direct path: within 1 cm of it (they differ only by the float
  // rounding of IMU values in the Ouster packets).
  EXPECT_NEAR(ra->ate_m.rmse, rb->ate_m.rmse, 0.01);

  const nlohmann::json s = nlohmann::json::parse(slurp(stats));
  EXPECT_EQ(s["input_reader"]["kind"], "pcap");
  EXPECT_GT(s["input_reader"]["pcap"]["datagrams_reassembled"].get<std::size_t>(), 0U);
  EXPECT_EQ(s["input_reader"]["pcap"]["malformed"].get<std::size_t>(), 0U);
  EXPECT_GT(s["sync"]["imu_received"].get<std::size_t>(), 1000U);
}

TEST(PcapReplayErrors, WrongMetadataOrModelIsAClearError) {
  // The sensor is set up before the file is read, so any .pcap path shows the config errors.
  const fs::path dir = fs::temp_directory_path() / ("liod_pcap_err_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path pcap = dir / "empty.pcap";
  std::ofstream(pcap).put('\0');
  const fs::path out = dir / "bad.tum";
  const fs::path log = dir / "bad.log";
  const std::string base = std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                           "/config/ouster.yaml --input " + pcap.string() + " --trajectory " +
                           out.string();
  EXPECT_EQ(1, WEXITSTATUS(sh(base + " --set lidar.metadata=/nonexistent.json", log)));
  EXPECT_NE(slurp(log).find("/nonexistent.json"), std::string::npos) << slurp(log);
  EXPECT_EQ(1, WEXITSTATUS(sh(base + " --set lidar.model=OS9-99", log)));
  EXPECT_NE(slurp(log).find("OS9-99"), std::string::npos) << slurp(log);
  EXPECT_EQ(1, WEXITSTATUS(sh(base + " --set lidar.model=VLP-16", log)));
  EXPECT_NE(slurp(log).find("no built-in IMU"), std::string::npos) << slurp(log);
  fs::remove_all(dir);
}

}  // namespace
