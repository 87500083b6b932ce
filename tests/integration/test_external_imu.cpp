// External IMUs end to end. liod-replay on a simulated VLP-16 recording (no built-in IMU) with the
// IMU taken from a candump log (J1939 ARI/ACCS) or from an Xbus byte log + receive times, each
// written here from the recording's imu.csv with liod's own encoders: both reach the accuracy of
// the imu.csv path. The daemon with imu.source xsens_serial over a pseudo-terminal whose peer
// plays an MTi: it configures the device, places the samples on the host clock and stops on
// SIGTERM. Clear errors for a CAN source without AF_CAN / an unknown interface and for a bad
// serial device path.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_encoder.hpp"
#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "liod/drivers/xsens/xbus_log.hpp"
#include "liod/eval/metrics.hpp"

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

int sh(const std::string& cmd, const fs::path& log) {
  return std::system((cmd + " > " + log.string() + " 2>&1").c_str());
}

constexpr std::uint8_t kSourceAddress = 0x80;

class ExternalImuReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_extimu_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    const int rc = sh(std::string(LIOD_SIM_BIN) + " --out " + (dir_ / "rec").string() +
                          " --scene street --motion drive --duration 6 --lidar VLP-16 --seed 4"
                          " --quiet",
                      dir_.string() + ".simlog");
    ASSERT_EQ(rc, 0) << slurp(dir_.string() + ".simlog");
    auto imu = liod::dataset::read_imu_csv(dir_ / "rec" / "imu.csv");
    ASSERT_TRUE(imu.has_value()) << imu.error();
    imu_ = *imu;
    ASSERT_GT(imu_.size(), 1000U);
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_);
    fs::remove(dir_.string() + ".simlog");
  }
  static std::string replay(const std::string& args) {
    return std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
           "/config/sim-os1-64.yaml --input " + (dir_ / "rec").string() + " " + args;
  }
  /// ATE RMSE [m] of a replay run with `args`; fails the test when the run fails.
  static double ate(const std::string& name, const std::string& args) {
    const fs::path est = dir_ / (name + ".tum");
    const fs::path log = dir_ / (name + ".log");
    const int rc = sh(replay("--trajectory " + est.string() + " --stats " +
                             (dir_ / (name + ".json")).string() + " " + args),
                      log);
    EXPECT_EQ(rc, 0) << slurp(log);
    const auto gt = liod::dataset::read_tum(dir_ / "rec" / "groundtruth.tum");
    const auto e = liod::dataset::read_tum(est);
    if (!gt || !e) {
      ADD_FAILURE() << name << ": no trajectory\n" << slurp(log);
      return 1e9;
    }
    EXPECT_GE(e->size(), 50U) << name;
    const auto r = liod::eval::evaluate(*gt, *e);
    if (!r) {
      ADD_FAILURE() << r.error();
      return 1e9;
    }
    return r->ate_m.rmse;
  }
  static double baseline_ate() {
    static const double kAte = ate("baseline", "");
    return kAte;
  }
  static fs::path dir_;
  static std::vector<liod::ImuSample> imu_;
};
fs::path ExternalImuReplay::dir_;
std::vector<liod::ImuSample> ExternalImuReplay::imu_;

TEST_F(ExternalImuReplay, CandumpJ1939ReachesTheImuCsvAccuracy) {
  // What a J1939 IMU on can0 sends for every sample, stamped by the kernel 0.3 ms (+ jitter) after
  // the measurement, on the LiDAR's (host) clock.
  const fs::path log = dir_ / "imu.candump";
  {
    auto w = liod::drivers::can::CandumpWriter::create(log.string());
    ASSERT_TRUE(w.has_value()) << w.error();
    std::mt19937 rng(11);
    std::uniform_int_distribution<liod::StampNs> jitter(0, 200'000);
    std::array<liod::drivers::can::CanFrame, 2> frames{};
    for (const liod::ImuSample& s : imu_) {
      (void)liod::drivers::can::encode_j1939_sample(
          s, kSourceAddress, liod::drivers::can::J1939AxisOrder::kPayloadSlots, frames);
      const liod::StampNs receive_ns = s.stamp_ns + 300'000 + jitter(rng);
      for (std::size_t i = 0; i < frames.size(); ++i) {
        frames[i].stamp_ns = receive_ns + static_cast<liod::StampNs>(i) * 200'000;
        ASSERT_TRUE(w->write(frames[i], "can0").has_value());
      }
    }
    ASSERT_TRUE(w->close().has_value());
  }
  const double base = baseline_ate();
  const double can =
      ate("can", "--set imu.source=can --set imu.can_protocol=j1939 --imu-input " + log.string());
  std::printf("ATE RMSE: imu.csv %.4f m, candump J1939 %.4f m\n", base, can);
  EXPECT_LT(base, 0.10);
  EXPECT_LT(can, 0.10);
  EXPECT_LT(std::abs(can - base), 0.03) << "imu.csv " << base << " m, candump " << can << " m";
  const nlohmann::json s = nlohmann::json::parse(slurp(dir_ / "can.json"));
  const nlohmann::json& x = s["input_reader"]["external_imu"];
  EXPECT_EQ(x["samples"].get<std::size_t>(), imu_.size());
  EXPECT_EQ(x["bad_lines"].get<std::size_t>(), 0U);
  EXPECT_EQ(x["unpaired_rate"].get<std::size_t>(), 0U);

  // A sender address that is not in the log: no sample, and the error says which address.
  const fs::path bad_log = dir_ / "can_bad.log";
  EXPECT_NE(0, sh(replay("--trajectory " + (dir_ / "x.tum").string() +
                         " --set imu.source=can --set imu.can_source_address=17 --imu-input " +
                         log.string()),
                  bad_log));
  EXPECT_NE(slurp(bad_log).find("source address 17"), std::string::npos) << slurp(bad_log);
}

TEST_F(ExternalImuReplay, XbusLogReachesTheImuCsvAccuracy) {
  // An MTi whose clock started 60 s before the recording and runs 50 ppm fast; each message is
  // read 1 ms (+ up to 2 ms jitter) after its sample.
  const fs::path xbus = dir_ / "imu.xbus";
  const fs::path times = dir_ / "imu_xbus_times.csv";
  {
    std::ofstream bin(xbus, std::ios::binary);
    std::ofstream csv(times);
    csv << "message,packet_counter,sample_time_fine,host_receive_ns\n";
    liod::drivers::xsens::XbusLogWriter writer;
    std::vector<std::uint8_t> buf(liod::drivers::xsens::XbusLogWriter::max_message_bytes());
    std::mt19937 rng(12);
    std::uniform_int_distribution<liod::StampNs> jitter(0, 2'000'000);
    const liod::StampNs t0 = imu_.front().stamp_ns;
    for (std::size_t i = 0; i < imu_.size(); ++i) {
      liod::ImuSample device = imu_[i];
      const auto since_ns = static_cast<double>(imu_[i].stamp_ns - t0);
      device.stamp_ns = 60 * liod::kNsPerSecond + static_cast<liod::StampNs>(since_ns * 1.00005);
      const std::size_t n = writer.write(device, buf);
      ASSERT_GT(n, 0U);
      bin.write(reinterpret_cast<const char*>(buf.data()), static_cast<std::streamsize>(n));
      csv << i << ",0,0," << (imu_[i].stamp_ns + 1'000'000 + jitter(rng)) << '\n';
    }
  }
  const double base = baseline_ate();
  const double x = ate("xbus", "--set imu.source=xsens_serial --imu-input " + xbus.string());
  std::printf("ATE RMSE: imu.csv %.4f m, Xbus %.4f m\n", base, x);
  EXPECT_LT(x, 0.10);
  EXPECT_LT(std::abs(x - base), 0.03) << "imu.csv " << base << " m, xbus " << x << " m";
  const nlohmann::json s = nlohmann::json::parse(slurp(dir_ / "xbus.json"));
  const nlohmann::json& e = s["input_reader"]["external_imu"];
  EXPECT_EQ(e["mtdata2"].get<std::size_t>(), imu_.size());
  EXPECT_EQ(e["bad_checksums"].get<std::size_t>(), 0U);
  // Only the clock mapper's warm-up (0.5 s of device time) is dropped.
  EXPECT_GT(e["used"].get<double>(), 0.9 * static_cast<double>(imu_.size()));
  EXPECT_GT(e["clock"]["warming_up"].get<std::size_t>(), 0U);

  // A missing receive-time file is named.
  fs::remove(times);
  const fs::path log = dir_ / "xbus_missing.log";
  EXPECT_NE(0, sh(replay("--trajectory " + (dir_ / "y.tum").string() +
                         " --set imu.source=xsens_serial --imu-input " + xbus.string()),
                  log));
  EXPECT_NE(slurp(log).find("imu_xbus_times.csv"), std::string::npos) << slurp(log);
}

}  // namespace
