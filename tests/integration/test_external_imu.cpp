// External IMUs end to end. liod-replay on a simulated VLP-16 recording (no built-in IMU) with the
// IMU taken from a candump log (J1939 ARI/ACCS) or from an Xbus byte log + receive times, each
// written here from the recording's imu.csv with liod's own encoders: both reach the accuracy of
// the imu.csv path. The daemon with imu.source xsens_serial over a pseudo-terminal whose peer
// plays an MTi: it configures the device, places the samples on the host clock and stops on
// SIGTERM. Clear errors for a CAN source without AF_CAN / an unknown interface and for a bad
// serial device path.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <pty.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <list>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_encoder.hpp"
#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "liod/drivers/xsens/xbus_log.hpp"
#include "liod/eval/metrics.hpp"
#ifdef LIOD_HAVE_APP
#include "imu_source.hpp"
#include "liod/config/config.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#endif

#ifdef LIOD_HAVE_APP
// Heap calls of the thread that sets t_counting (operator new, every non-aligned form), for the
// allocation check of the IMU source's steady state.
namespace {
thread_local bool t_counting = false;
thread_local std::size_t t_news = 0;
void* counted_new(std::size_t size) {
  if (t_counting) ++t_news;
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
}  // namespace
void* operator new(std::size_t size) {
  return counted_new(size);
}
void* operator new[](std::size_t size) {
  return counted_new(size);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}
#endif

namespace fs = std::filesystem;

namespace {

using liod::test_support::free_udp_port;
using liod::test_support::NotifySocket;
using liod::test_support::sh;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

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

// liod-sim's own wire output: a VLP-16 pcap (no IMU in it) with the simulator's candump and Xbus
// logs of the IMU; liod-replay decodes the pcap with the Velodyne driver and takes the IMU from
// either log.
class ExternalImuPcapReplay : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_extimu_pcap_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    const int rc = sh(std::string(LIOD_SIM_BIN) + " --out " + (dir_ / "rec").string() +
                          " --scene street --motion drive --duration 6 --lidar VLP-16 --seed 5"
                          " --wire velodyne --imu-log candump,xbus --quiet",
                      dir_.string() + ".simlog");
    ASSERT_EQ(rc, 0) << slurp(dir_.string() + ".simlog");
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_);
    fs::remove(dir_.string() + ".simlog");
  }
  static double ate(const std::string& name, const std::string& input, const std::string& args) {
    const fs::path est = dir_ / (name + ".tum");
    const fs::path log = dir_ / (name + ".log");
    const int rc = sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                          "/config/sim-os1-64.yaml --input " + input + " --trajectory " +
                          est.string() + " " + args,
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
  static fs::path dir_;
};
fs::path ExternalImuPcapReplay::dir_;

TEST_F(ExternalImuPcapReplay, VelodynePcapWithTheSimulatorsCandumpAndXbusLogs) {
  const fs::path rec = dir_ / "rec";
  const double base = ate("dir", rec.string(), "");
  const std::string pcap = (rec / "velodyne.pcap").string() + " --set lidar.model=VLP-16";
  const double can =
      ate("pcap_can", pcap, "--set imu.source=can --imu-input " + (rec / "imu.candump").string());
  const double xbus = ate("pcap_xbus", pcap,
                          "--set imu.source=xsens_usb --imu-input " + (rec / "imu.xbus").string());
  std::printf("ATE RMSE: directory + imu.csv %.4f m, pcap + candump %.4f m, pcap + Xbus %.4f m\n",
              base, can, xbus);
  EXPECT_LT(base, 0.10);
  EXPECT_LT(can, 0.10);
  EXPECT_LT(xbus, 0.10);
  EXPECT_LT(std::abs(can - base), 0.03);
  EXPECT_LT(std::abs(xbus - base), 0.03);
  // Without --imu-input a VLP-16 pcap has no IMU, and the error says what to give.
  const fs::path log = dir_ / "no_imu.log";
  EXPECT_NE(0, sh(std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
                      "/config/sim-os1-64.yaml --input " + pcap + " --trajectory " +
                      (dir_ / "z.tum").string(),
                  log));
  EXPECT_NE(slurp(log).find("--imu-input"), std::string::npos) << slurp(log);
}

// ---- The daemon with an external IMU (built when the daemon is).
#ifdef LIOD_BIN

namespace {

/// An MTi on the master side of a pty: acknowledges the start-up commands and then streams
/// MTData2 at 200 Hz in real time (SampleTimeFine advancing with the host clock), as a device
/// does, until stopped.
class PtyMti {
 public:
  PtyMti() {
    int slave = -1;
    char name[128] = {};
    if (::openpty(&master_, &slave, name, nullptr, nullptr) != 0) return;
    slave_path_ = name;
    termios tio{};
    ::tcgetattr(slave, &tio);
    ::cfmakeraw(&tio);
    ::tcsetattr(slave, TCSANOW, &tio);
    slave_keepalive_ = slave;
    ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
    thread_ = std::thread([this] { run(); });
  }
  ~PtyMti() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (master_ >= 0) ::close(master_);
    if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
  }
  [[nodiscard]] bool ok() const { return master_ >= 0; }
  [[nodiscard]] const std::string& slave_path() const { return slave_path_; }
  /// Message ids of the commands received, in order.
  std::vector<std::uint8_t> commands() const {
    const std::lock_guard lock(mu_);
    return commands_;
  }
  std::atomic<int> sent{0};

 private:
  using MessageId = liod::drivers::xsens::MessageId;
  static constexpr int kPeriodTicks = 50;  // 200 Hz

  void write_all(const std::vector<std::uint8_t>& bytes) {
    std::size_t off = 0;
    while (off < bytes.size() && !stop_) {
      const ssize_t n = ::write(master_, bytes.data() + off, bytes.size() - off);
      if (n > 0) {
        off += static_cast<std::size_t>(n);
        continue;
      }
      pollfd p{master_, POLLOUT, 0};
      ::poll(&p, 1, 50);
    }
  }
  std::vector<std::uint8_t> reply(MessageId id, liod::drivers::Bytes payload = {}) {
    std::vector<std::uint8_t> out(payload.size() + liod::drivers::xsens::kExtendedOverheadBytes);
    out.resize(liod::drivers::xsens::build_message(id, payload, out));
    return out;
  }

  void run() {
    liod::drivers::xsens::XbusParser parser;
    std::vector<std::uint8_t> in(256);
    std::vector<std::uint8_t> msg(256);
    bool streaming = false;
    auto next_due = std::chrono::steady_clock::now();
    int i = 0;
    while (!stop_) {
      int wait_ms = 20;
      if (streaming) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
            next_due - std::chrono::steady_clock::now());
        wait_ms = static_cast<int>(std::max<std::int64_t>(0, left.count()));
      }
      pollfd p{master_, POLLIN, 0};
      if (::poll(&p, 1, wait_ms) > 0 && (p.revents & POLLIN) != 0) {
        const ssize_t n = ::read(master_, in.data(), in.size());
        if (n > 0) {
          parser.parse(liod::drivers::Bytes{in.data(), static_cast<std::size_t>(n)},
                       [&](const liod::drivers::xsens::Frame& f) {
                         {
                           const std::lock_guard lock(mu_);
                           commands_.push_back(f.message_id);
                         }
                         switch (static_cast<MessageId>(f.message_id)) {
                           case MessageId::kGoToConfig:
                             streaming = false;
                             write_all(reply(MessageId::kGoToConfigAck));
                             break;
                           case MessageId::kSetOutputConfiguration:
                             write_all(reply(MessageId::kOutputConfiguration, f.payload));
                             break;
                           case MessageId::kGoToMeasurement:
                             write_all(reply(MessageId::kGoToMeasurementAck));
                             streaming = true;
                             next_due = std::chrono::steady_clock::now();
                             break;
                           default:
                             break;
                         }
                       });
        }
      }
      // Every message that is due (the device clock advances with real time).
      while (streaming && std::chrono::steady_clock::now() >= next_due && !stop_) {
        liod::drivers::xsens::MtData2 d;
        d.packet_counter = static_cast<std::uint16_t>(i);
        d.sample_time_fine = 5000 + static_cast<std::uint32_t>(kPeriodTicks * i);
        d.acceleration_mps2.present = true;
        d.acceleration_mps2.value = Eigen::Vector3d(0.0, 0.0, 9.81);
        d.rate_of_turn_radps.present = true;
        d.rate_of_turn_radps.value = Eigen::Vector3d(0.0, 0.0, 0.01);
        const std::size_t n = liod::drivers::xsens::encode_mtdata2_message(d, msg);
        write_all(
            std::vector<std::uint8_t>(msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(n)));
        ++i;
        ++sent;
        next_due += std::chrono::microseconds(kPeriodTicks * 100);
      }
    }
  }

  int master_ = -1;
  int slave_keepalive_ = -1;
  std::string slave_path_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::vector<std::uint8_t> commands_;
  std::thread thread_;
};

struct DaemonDir {
  DaemonDir() {
    path = fs::temp_directory_path() / ("liod_extimu_daemon_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~DaemonDir() { fs::remove_all(path); }
  fs::path path;
};

const std::string kCyclone =
    "CYCLONEDDS_URI=file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml";

std::vector<std::string> daemon_args(const std::string& config, std::vector<std::string> sets) {
  std::vector<std::string> a = {LIOD_BIN, "--config",
                                std::string(LIOD_SOURCE_DIR) + "/config/" + config};
  sets.push_back("lidar.port=" + std::to_string(free_udp_port()));
  sets.push_back("lidar.bind_address=127.0.0.1");
  sets.push_back("publish.domain_id=" + std::to_string(40 + (::getpid() + 77) % 150));
  for (const std::string& s : sets) {
    a.emplace_back("--set");
    a.push_back(s);
  }
  return a;
}

TEST(ExternalImuDaemon, XsensSerialIsConfiguredAndItsSamplesArePlacedOnTheHostClock) {
  const DaemonDir dir;
  PtyMti mti;
  ASSERT_TRUE(mti.ok());
  NotifySocket notify(dir.path / "notify.sock");
  ASSERT_TRUE(notify.ok());
  const fs::path log = dir.path / "liod.log";
  const pid_t pid =
      spawn(daemon_args("vlp16-xsens.yaml", {"imu.device=" + mti.slave_path(), "imu.rate_hz=200"}),
            log, {"NOTIFY_SOCKET=" + (dir.path / "notify.sock").string(), kCyclone});
  ASSERT_GT(pid, 0);
  // STATUS lines report the samples placed on the host clock; the mapper needs 0.5 s of device
  // time to warm up, so placed samples appear within a few seconds of streaming.
  const std::regex placed(R"(placed on the host clock ([1-9][0-9]*))");
  const auto m = notify.wait_for(placed, std::chrono::seconds(20));
  ::kill(pid, SIGTERM);
  const int status = wait_child(pid, std::chrono::seconds(10));
  if (status == -1) ::kill(pid, SIGKILL), (void)wait_child(pid, std::chrono::seconds(5));
  const std::string out = slurp(log);
  ASSERT_TRUE(m.has_value()) << notify.all() << "\n" << out;
  ASSERT_NE(status, -1) << "no exit within 10 s of SIGTERM\n" << out;
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << out;
  // The start-up the daemon ran on the device: GoToConfig, SetOutputConfiguration,
  // GoToMeasurement, in this order.
  const std::vector<std::uint8_t> cmds = mti.commands();
  using liod::drivers::xsens::MessageId;
  const std::vector<std::uint8_t> expected = {
      static_cast<std::uint8_t>(MessageId::kGoToConfig),
      static_cast<std::uint8_t>(MessageId::kSetOutputConfiguration),
      static_cast<std::uint8_t>(MessageId::kGoToMeasurement)};
  ASSERT_GE(cmds.size(), 3U);
  EXPECT_EQ(std::vector<std::uint8_t>(cmds.begin(), cmds.begin() + 3), expected);
  // The stop line counts the placed samples: at least what STATUS showed, never more than sent.
  std::smatch s;
  const std::regex stop_re(
      R"(IMU samples ([0-9]+) \(([0-9]+) placed on the host clock, ([0-9]+) not\))");
  ASSERT_TRUE(std::regex_search(out, s, stop_re)) << out;
  const auto forwarded = std::stoull(s[1].str());
  const auto placed_n = std::stoull(s[2].str());
  std::printf("daemon: MTi sent %d samples; %llu placed on the host clock, %s not placed\n",
              mti.sent.load(), placed_n, s[3].str().c_str());
  EXPECT_GE(placed_n, std::stoull((*m)[1].str()));
  EXPECT_LE(placed_n, static_cast<unsigned long long>(mti.sent.load()));
  EXPECT_EQ(forwarded, placed_n);          // only placed samples reach the estimator
  EXPECT_GT(std::stoull(s[3].str()), 0U);  // the warm-up's samples were dropped, not passed
  EXPECT_NE(out.find("IMU xsens_serial on serial " + mti.slave_path()), std::string::npos) << out;
}

#ifdef LIOD_HAVE_APP
/// Counts what the source delivers; no allocation.
struct CountingSink final : liod::app::ImuRecordSink {
  std::size_t records = 0;
  liod::StampNs last_ns = 0;
  bool increasing = true;
  void on_record(const liod::app::ImuRecord& r) override {
    increasing = increasing && r.mapped && r.sample.stamp_ns > last_ns;
    // A sample delivered after a watermark was received after it.
    watermark_ok = watermark_ok && r.received_ns > watermark;
    last_ns = r.sample.stamp_ns;
    ++records;
  }
  /// The watermark never goes back and never passes a sample still to come.
  void on_delivered(liod::StampNs received_ns) override {
    watermark_ok = watermark_ok && received_ns >= watermark;
    watermark = received_ns;
    ++watermarks;
  }
  liod::StampNs watermark = 0;
  std::size_t watermarks = 0;
  bool watermark_ok = true;
};

TEST(ExternalImuDaemon, XsensSourceSteadyStateAllocatesNothing) {
  PtyMti mti;
  ASSERT_TRUE(mti.ok());
  const std::vector<std::string> sets = {"imu.device=" + mti.slave_path(), "imu.rate_hz=200"};
  auto cfg = liod::config::load_config_file(LIOD_SOURCE_DIR "/config/vlp16-xsens.yaml", sets);
  ASSERT_TRUE(cfg.has_value()) << cfg.error().to_string();
  liod::drivers::sensor::SensorSpec spec;
  spec.model = "VLP-16";
  auto lidar = liod::drivers::sensor::make_lidar_stream(spec);
  ASSERT_TRUE(lidar.has_value()) << lidar.error();
  auto source = liod::app::make_imu_source(
      *cfg, spec, **lidar,
      [](std::uint16_t) -> std::expected<liod::drivers::io::UdpReceiver, std::string> {
        return std::unexpected("no UDP for an external IMU");
      });
  ASSERT_TRUE(source.has_value()) << source.error();
  CountingSink sink;
  // Warm up: configured, the clock mapper placing samples.
  for (int i = 0; i < 2000 && sink.records < 20; ++i) (*source)->poll(sink);
  ASSERT_GE(sink.records, 20U) << (*source)->last_error();
  // The counter sees this thread's allocations.
  t_news = 0;
  t_counting = true;
  delete new int(1);
  t_counting = false;
  ASSERT_EQ(t_news, 1U);
  const std::size_t before = sink.records;
  t_news = 0;
  t_counting = true;
  for (int i = 0; i < 2000 && sink.records < before + 100; ++i) (*source)->poll(sink);
  t_counting = false;
  EXPECT_GE(sink.records, before + 100);
  EXPECT_EQ(t_news, 0U) << "operator new calls while streaming";
  EXPECT_TRUE(sink.increasing);  // every record mapped, stamps increasing
  EXPECT_GT(sink.watermarks, 0U);
  EXPECT_TRUE(sink.watermark_ok);  // the watermark is a true bound of what is still to come
  EXPECT_EQ((*source)->counters().placed.load(), sink.records);
  // The host-clock stamps are CLOCK_REALTIME: within a second of now.
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  const liod::StampNs now_ns =
      static_cast<liod::StampNs>(ts.tv_sec) * liod::kNsPerSecond + ts.tv_nsec;
  EXPECT_LT(std::abs(now_ns - sink.last_ns), liod::kNsPerSecond);
  (*source)->close();
}
#endif

TEST(ExternalImuDaemon, BadSerialDeviceNamesTheKey) {
  const DaemonDir dir;
  const fs::path log = dir.path / "liod.log";
  const pid_t pid =
      spawn(daemon_args("vlp16-xsens.yaml", {"imu.device=" + (dir.path / "no-such-tty").string()}),
            log, {kCyclone});
  ASSERT_GT(pid, 0);
  const int status = wait_child(pid, std::chrono::seconds(20));
  ASSERT_NE(status, -1);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0);
  const std::string out = slurp(log);
  EXPECT_NE(out.find("imu.device"), std::string::npos) << out;
  EXPECT_NE(out.find("no-such-tty"), std::string::npos) << out;
}

TEST(ExternalImuDaemon, CanWithoutTheInterfaceNamesTheProblem) {
  const DaemonDir dir;
  const fs::path log = dir.path / "liod.log";
  // An interface name that exists nowhere: on a kernel without AF_CAN the driver says so, on one
  // with it the interface is unknown; either way the key and the interface are named.
  const pid_t pid =
      spawn(daemon_args("vlp16-can.yaml", {"imu.can_interface=liodnocan9"}), log, {kCyclone});
  ASSERT_GT(pid, 0);
  const int status = wait_child(pid, std::chrono::seconds(20));
  ASSERT_NE(status, -1);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0);
  const std::string out = slurp(log);
  EXPECT_NE(out.find("imu.can_interface 'liodnocan9'"), std::string::npos) << out;
  const int probe = ::socket(AF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
  if (probe < 0) {
    EXPECT_NE(out.find("AF_CAN"), std::string::npos) << out;
  } else {
    ::close(probe);
    EXPECT_NE(out.find("liodnocan9"), std::string::npos) << out;
  }
}

TEST(ExternalImuDaemon, ExternalImuWithALivoxIsRefused) {
  const DaemonDir dir;
  const fs::path log = dir.path / "liod.log";
  const pid_t pid =
      spawn(daemon_args("vlp16-xsens.yaml", {"lidar.model=Mid-360"}), log, {kCyclone});
  ASSERT_GT(pid, 0);
  const int status = wait_child(pid, std::chrono::seconds(20));
  ASSERT_NE(status, -1);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) != 0);
  const std::string out = slurp(log);
  EXPECT_NE(out.find("imu.source 'xsens_serial' with lidar.model Mid-360"), std::string::npos)
      << out;
  // --check-config finds the same without opening anything.
  const fs::path check_log = dir.path / "check.log";
  EXPECT_NE(0, sh(std::string(LIOD_BIN) + " --check-config " + LIOD_SOURCE_DIR +
                      "/config/vlp16-xsens.yaml --set lidar.model=Mid-360",
                  check_log));
  EXPECT_NE(slurp(check_log).find("imu.source 'xsens_serial' with lidar.model Mid-360"),
            std::string::npos)
      << slurp(check_log);
  for (const char* config : {"vlp16-xsens.yaml", "vlp16-can.yaml", "mid360.yaml"}) {
    EXPECT_EQ(0,
              sh(std::string(LIOD_BIN) + " --check-config " + LIOD_SOURCE_DIR + "/config/" + config,
                 check_log))
        << config << ": " << slurp(check_log);
  }
}

}  // namespace
#endif  // LIOD_BIN
