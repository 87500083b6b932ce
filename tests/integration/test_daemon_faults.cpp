// Faults while the daemon runs (issue 6): the real liod, started from config/ouster.yaml, is fed
// a liod-sim Ouster recording at the recording's own pace by a sender of this file (PcapReader +
// a UDP socket) that can drop the LiDAR or the IMU datagrams of a window of capture time, add
// corrupted datagrams next to the good ones, or step the sensor's clock (the stamps in the
// packets) back. An in-process Cyclone reader records the odometry
// (rt/liod/odometry) and /diagnostics (rt/diagnostics) for the whole run; a second odometry
// reader can leave and a third join. Each scenario checks that the daemon stays alive and exits
// cleanly, that /diagnostics names the fault, that the odometry resumes and is accurate against
// the ground truth (after the known host-stamp shift, as test_daemon computes it), and that every
// pose the daemon published reached the reader that was there (nothing lost).
//
// Synchronisation is on conditions only: the sd_notify messages, the diagnostics contents and
// the sample counts, each with a time-out. The sender's pacing is the recording's own.
#include <arpa/inet.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/file.h>
#include <sys/socket.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <regex>
#include <string>
#include <thread>
#include <vector>

#include "diagnostic_msgs.h"
#include "integration/process_helpers.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/io/pcap_writer.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/eval/metrics.hpp"
#include "liod/publish/publisher_config.hpp"
#include "liod/types/stamp.hpp"
#include "nav_msgs.h"
#include "unit/publish/cyclone_reader.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using liod::StampNs;
using liod::test_support::free_udp_port;
using liod::test_support::NotifySocket;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

constexpr std::uint16_t kRecordedLidarPort = 7502;  // liod-sim's Ouster ports
constexpr std::uint16_t kRecordedImuPort = 7503;
constexpr StampNs kNsPerS = 1'000'000'000;
/// The recording: 2 s at rest (initialisation), then 7 s of driving (9.1 s of data).
constexpr const char* kSimArgs = " --scene street --duration 7 --rest 2 --seed 3 --wire ouster";
/// The fault window, in capture time since the recording's first datagram [ns].
constexpr StampNs kFaultBeginNs = 4 * kNsPerS;
constexpr StampNs kFaultEndNs = 6 * kNsPerS;
/// The recording's capture latency: capture time = sensor time + 0.2 ms (liod-sim).
constexpr StampNs kCaptureLatencyNs = 200'000;
constexpr StampNs kSweepPeriodNs = 100'000'000;  // 10 Hz

StampNs realtime_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

/// The liod-sim recording every scenario replays, generated once per build of liod-sim and
/// shared by the test processes (ctest runs each TEST in its own): an flock serialises the
/// generation, a marker file newer than the liod-sim binary says it is complete.
fs::path shared_recording() {
  const fs::path base = fs::path(LIOD_FAULTS_WORK_DIR);
  fs::create_directories(base);
  const fs::path rec = base / "rec";
  const int lock = ::open((base / "lock").c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock < 0) return {};
  ::flock(lock, LOCK_EX);  // blocks while another test process generates it
  const fs::path done = rec / "complete";
  std::error_code ec;
  const bool fresh =
      fs::exists(done) && fs::last_write_time(done, ec) >= fs::last_write_time(LIOD_SIM_BIN, ec);
  bool ok = fresh;
  if (!fresh) {
    fs::remove_all(rec);
    const std::string cmd = std::string(LIOD_SIM_BIN) + " --out " + rec.string() + kSimArgs +
                            " --quiet > " + (base / "sim.log").string() + " 2>&1";
    ok = std::system(cmd.c_str()) == 0;
    if (ok) std::ofstream(done) << kSimArgs << "\n";
  }
  ::flock(lock, LOCK_UN);
  ::close(lock);
  return ok ? rec : fs::path{};
}

// ---- The sender: the recording's datagrams at their recorded pace, through a plan.

/// One datagram to send, to a recorded port (7502 / 7503).
struct Outgoing {
  std::uint16_t recorded_port = 0;
  std::vector<std::uint8_t> bytes;
};

/// Decides what goes out for one recorded datagram (`since_first_ns`: its capture time since the
/// recording's first datagram): appends the datagram itself, nothing, or extras.
using Plan = std::function<void(const liod::drivers::io::UdpDatagram& d, StampNs since_first_ns,
                                std::vector<Outgoing>& out)>;

void send_as_recorded(const liod::drivers::io::UdpDatagram& d, std::vector<Outgoing>& out) {
  out.push_back({d.destination_port, {d.payload.begin(), d.payload.end()}});
}

class Sender {
 public:
  Sender(fs::path pcap, std::uint16_t lidar_port, std::uint16_t imu_port, Plan plan)
      : pcap_(std::move(pcap)),
        lidar_port_(lidar_port),
        imu_port_(imu_port),
        plan_(std::move(plan)) {}
  Sender(const Sender&) = delete;
  Sender& operator=(const Sender&) = delete;
  ~Sender() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

  void start() {
    thread_ = std::thread([this] { run(); });
  }
  /// Waits for the end of the recording; false (with error()) when the file could not be read.
  bool join() {
    if (thread_.joinable()) thread_.join();
    return error_.empty();
  }
  [[nodiscard]] const std::string& error() const { return error_; }
  /// host (CLOCK_REALTIME) = capture time + shift(), for the datagrams as paced.
  [[nodiscard]] StampNs capture_to_host_ns() const {
    return start_realtime_ns_ - first_capture_ns_;
  }
  [[nodiscard]] StampNs first_capture_ns() const { return first_capture_ns_; }
  [[nodiscard]] StampNs last_capture_ns() const { return last_capture_ns_; }
  [[nodiscard]] std::uint64_t sent() const { return sent_; }
  [[nodiscard]] std::uint64_t send_errors() const { return send_errors_; }
  /// Recording time (since the first datagram) the sender has reached [ns]; any thread.
  [[nodiscard]] StampNs progress_ns() const { return progress_ns_.load(); }
  /// Also writes every datagram sent, stamped with the host time it was sent at and addressed
  /// to its recorded port, into the pcap `path` (before start()); false when it cannot.
  bool tap_into(const fs::path& path) {
    auto w = liod::drivers::io::PcapWriter::create(path.string());
    if (!w) return false;
    tap_.emplace(std::move(*w));
    return true;
  }

 private:
  void run() {
    liod::drivers::io::PcapFilter filter;
    filter.destination_ports = {kRecordedLidarPort, kRecordedImuPort};
    auto reader = liod::drivers::io::PcapReader::open(pcap_.string(), filter);
    if (!reader) {
      error_ = reader.error();
      return;
    }
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_in to{};
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    liod::drivers::io::UdpDatagram d;
    std::vector<Outgoing> out;
    std::chrono::steady_clock::time_point wall_start;
    bool first = true;
    while (!stop_) {
      const liod::drivers::io::ReadStatus s = reader->next(d);
      if (s == liod::drivers::io::ReadStatus::kError) {
        error_ = reader->error();
        break;
      }
      if (s == liod::drivers::io::ReadStatus::kEnd) break;
      if (first) {
        first = false;
        first_capture_ns_ = d.capture_ns;
        wall_start = std::chrono::steady_clock::now();
        start_realtime_ns_ = realtime_ns();
      }
      const StampNs since_first = d.capture_ns - first_capture_ns_;
      // The recording's pace (as replay_udp): this orders nothing, it is the input's timing.
      std::this_thread::sleep_until(wall_start + std::chrono::nanoseconds(since_first));
      progress_ns_ = since_first;
      last_capture_ns_ = d.capture_ns;
      out.clear();
      plan_(d, since_first, out);
      for (const Outgoing& o : out) {
        to.sin_port = htons(o.recorded_port == kRecordedLidarPort ? lidar_port_ : imu_port_);
        const StampNs sent_at = realtime_ns();
        const ssize_t n = ::sendto(fd, o.bytes.data(), o.bytes.size(), 0,
                                   reinterpret_cast<const sockaddr*>(&to), sizeof(to));
        if (n < 0) {
          ++send_errors_;
          continue;
        }
        ++sent_;
        if (tap_) record(o, sent_at);
      }
    }
    ::close(fd);
    if (tap_ && !tap_->close()) error_ = "tap: cannot close the pcap";
  }

  void record(const Outgoing& o, StampNs sent_at) {
    liod::drivers::io::UdpDatagram d;
    d.capture_ns = sent_at;
    d.source = liod::drivers::io::IpAddress::v4(127, 0, 0, 1);
    d.destination = d.source;
    d.source_port = 40000;
    d.destination_port = o.recorded_port;
    d.payload = liod::drivers::Bytes(o.bytes.data(), o.bytes.size());
    if (auto w = tap_->write(d); !w) error_ = "tap: " + w.error();
  }

  fs::path pcap_;
  std::uint16_t lidar_port_;
  std::uint16_t imu_port_;
  Plan plan_;
  std::optional<liod::drivers::io::PcapWriter> tap_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::string error_;
  StampNs first_capture_ns_ = 0;
  StampNs last_capture_ns_ = 0;
  StampNs start_realtime_ns_ = 0;
  std::atomic<StampNs> progress_ns_{0};
  std::uint64_t sent_ = 0;
  std::uint64_t send_errors_ = 0;
};

// ---- In-process DDS readers: one thread each, samples kept with a condition variable.

/// A thread taking samples of one topic into a vector; wait_until() waits on its contents.
template <typename Dds, typename Item>
class TopicLog {
 public:
  using Convert = std::function<Item(const Dds&)>;
  TopicLog(int domain, const dds_topic_descriptor_t* desc, const std::string& topic,
           Convert convert)
      : reader_(static_cast<std::uint32_t>(domain), desc, topic, true, 10000),
        convert_(std::move(convert)) {
    thread_ = std::thread([this] {
      while (!stop_) {
        auto item = reader_.take([this](const Dds& m) { return convert_(m); }, 100ms);
        if (!item) continue;
        const std::lock_guard lock(mu_);
        items_.push_back(std::move(*item));
        cv_.notify_all();
      }
    });
  }
  TopicLog(const TopicLog&) = delete;
  TopicLog& operator=(const TopicLog&) = delete;
  ~TopicLog() {
    stop_ = true;
    thread_.join();
  }
  [[nodiscard]] bool ok() const { return reader_.ok(); }
  /// Waits until pred(items) holds or `limit` passes; returns pred's last value.
  bool wait_until(const std::function<bool(const std::vector<Item>&)>& pred,
                  std::chrono::milliseconds limit) {
    std::unique_lock lock(mu_);
    return cv_.wait_for(lock, limit, [&] { return pred(items_); });
  }
  [[nodiscard]] std::vector<Item> items() const {
    const std::lock_guard lock(mu_);
    return items_;
  }
  [[nodiscard]] std::size_t size() const {
    const std::lock_guard lock(mu_);
    return items_.size();
  }

 private:
  liod::publish::testing::CycloneReader<Dds> reader_;
  Convert convert_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<Item> items_;
  std::thread thread_;
};

struct Pose {
  StampNs host_ns = 0;  ///< header.stamp (publish.stamp_source host)
  liod::StampedPose pose;
  Eigen::Vector3d v_base_mps = Eigen::Vector3d::Zero();    ///< twist.linear (child frame)
  Eigen::Vector3d w_base_radps = Eigen::Vector3d::Zero();  ///< twist.angular (child frame)
  Eigen::Matrix<double, 6, 6> pose_cov = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 6> twist_cov = Eigen::Matrix<double, 6, 6>::Zero();
};

Pose to_pose(const nav_msgs_msg_dds__Odometry_& o) {
  Pose p;
  p.host_ns = static_cast<StampNs>(o.header.stamp.sec) * kNsPerS + o.header.stamp.nanosec;
  p.pose.stamp_ns = p.host_ns;
  const auto& pose = o.pose.pose;
  p.pose.p = {pose.position.x, pose.position.y, pose.position.z};
  p.pose.q = Eigen::Quaterniond(pose.orientation.w, pose.orientation.x, pose.orientation.y,
                                pose.orientation.z);
  const auto& tw = o.twist.twist;
  p.v_base_mps = {tw.linear.x, tw.linear.y, tw.linear.z};
  p.w_base_radps = {tw.angular.x, tw.angular.y, tw.angular.z};
  for (int i = 0; i < 36; ++i) {
    p.pose_cov(i / 6, i % 6) = o.pose.covariance[i];
    p.twist_cov(i / 6, i % 6) = o.twist.covariance[i];
  }
  return p;
}

/// One diagnostic_msgs/DiagnosticStatus.
struct Status {
  int level = 0;
  std::string message;
  std::map<std::string, std::string> values;
};

/// One /diagnostics message: the statuses by name.
struct Diagnostics {
  std::map<std::string, Status> by_name;
  /// The value of `key` in status `name`, or "" when absent.
  [[nodiscard]] std::string value(const std::string& name, const std::string& key) const {
    const auto s = by_name.find(name);
    if (s == by_name.end()) return {};
    const auto v = s->second.values.find(key);
    return v == s->second.values.end() ? std::string() : v->second;
  }
  [[nodiscard]] long long number(const std::string& name, const std::string& key) const {
    const std::string v = value(name, key);
    return v.empty() ? -1 : std::atoll(v.c_str());
  }
  [[nodiscard]] double real(const std::string& name, const std::string& key) const {
    const std::string v = value(name, key);
    return v.empty() ? std::nan("") : std::atof(v.c_str());
  }
  [[nodiscard]] std::string message(const std::string& name) const {
    const auto s = by_name.find(name);
    return s == by_name.end() ? std::string() : s->second.message;
  }
  [[nodiscard]] std::string text() const {
    std::string t;
    for (const auto& [name, s] : by_name) {
      t += name + " [" + std::to_string(s.level) + " " + s.message + "]";
      for (const auto& [k, v] : s.values) t += " " + k + "=" + v;
      t += "\n";
    }
    return t;
  }
};

Diagnostics to_diagnostics(const diagnostic_msgs_msg_dds__DiagnosticArray_& a) {
  Diagnostics d;
  for (std::uint32_t i = 0; i < a.status._length; ++i) {
    const auto& s = a.status._buffer[i];
    Status st;
    st.level = s.level;
    st.message = s.message;
    for (std::uint32_t k = 0; k < s.values._length; ++k) {
      st.values[s.values._buffer[k].key] = s.values._buffer[k].value;
    }
    d.by_name[s.name] = std::move(st);
  }
  return d;
}

using OdometryLog = TopicLog<nav_msgs_msg_dds__Odometry_, Pose>;
using DiagnosticsLog = TopicLog<diagnostic_msgs_msg_dds__DiagnosticArray_, Diagnostics>;

constexpr const char* kInputs = "liod: inputs";
constexpr const char* kEstimator = "liod: estimator";

std::unique_ptr<OdometryLog> odometry_log(int domain) {
  return std::make_unique<OdometryLog>(domain, &nav_msgs_msg_dds__Odometry__desc,
                                       "rt/liod/odometry", to_pose);
}

// ---- One daemon run.

class DaemonFaults : public ::testing::Test {
 protected:
  void SetUp() override {
    rec_ = shared_recording();
    ASSERT_FALSE(rec_.empty()) << slurp(fs::path(LIOD_FAULTS_WORK_DIR) / "sim.log");
    const std::string name = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("liod_faults_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    lidar_port_ = free_udp_port();
    imu_port_ = free_udp_port();
    domain_ = 20 + ::getpid() % 200;
    liod::publish::testing::use_loopback_config();
    odometry_ = odometry_log(domain_);
    diagnostics_ = std::make_unique<DiagnosticsLog>(
        domain_, &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics", to_diagnostics);
    ASSERT_TRUE(odometry_->ok() && diagnostics_->ok());
    auto gt = liod::dataset::read_tum(rec_ / "groundtruth.tum");
    ASSERT_TRUE(gt) << gt.error();
    gt_ = std::move(*gt);
  }

  void TearDown() override {
    if (daemon_ > 0 && !exited_) {
      ::kill(daemon_, SIGKILL);
      (void)wait_child(daemon_, 10s);
    }
    if (!HasFailure()) fs::remove_all(dir_);
  }

  /// Starts liod from config/ouster.yaml (ports, domain and the fault-detection times
  /// overridden) and waits until its sockets are bound and the readers are matched.
  /// `extra`: further --set overrides ("key=value").
  void start_daemon(const std::vector<std::string>& extra = {}) {
    notify_ = std::make_unique<NotifySocket>(dir_ / "notify.sock");
    ASSERT_TRUE(notify_->ok());
    std::vector<std::string> args = {LIOD_BIN, "--config", LIOD_SOURCE_DIR "/config/ouster.yaml"};
    for (std::string& a : liod::test_support::sanitizer_overrides()) args.push_back(std::move(a));
    for (const std::string& a :
         {"lidar.metadata=" + (rec_ / "ouster_metadata.json").string(),
          "lidar.port=" + std::to_string(lidar_port_),
          "lidar.imu_port=" + std::to_string(imu_port_),
          "publish.domain_id=" + std::to_string(domain_), std::string("runtime.input_timeout=0.5"),
          std::string("publish.diagnostics_period=0.2"),
          std::string("runtime.watchdog_stall=0.5")}) {
      args.emplace_back("--set");
      args.push_back(a);
    }
    for (const std::string& e : extra) {
      args.emplace_back("--set");
      args.push_back(e);
    }
    daemon_ = spawn(
        args, dir_ / "liod.log",
        {"NOTIFY_SOCKET=" + (dir_ / "notify.sock").string(), "WATCHDOG_USEC=500000",
         "CYCLONEDDS_URI=file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml"});
    ASSERT_GT(daemon_, 0);
    ASSERT_TRUE(notify_->wait_for("STATUS=waiting", 20s)) << log();
    // The daemon's diagnostics reach us, and it sees our odometry reader.
    ASSERT_TRUE(diagnostics_->wait_until(
        [](const std::vector<Diagnostics>& v) {
          return !v.empty() && v.back().number(kInputs, "odometry_subscribers") >= 1;
        },
        20s))
        << log() << last_diagnostics();
  }

  /// Replays the recording through `plan` and waits for its end; then waits until the daemon
  /// has seen no input for runtime.input_timeout and every pose it published arrived.
  void replay(Plan plan, const std::function<void(Sender&)>& while_running = {},
              const fs::path& tap = {}) {
    sender_ =
        std::make_unique<Sender>(rec_ / "ouster.pcap", lidar_port_, imu_port_, std::move(plan));
    if (!tap.empty()) {
      ASSERT_TRUE(sender_->tap_into(tap)) << tap;
    }
    sender_->start();
    if (while_running) while_running(*sender_);
    ASSERT_TRUE(sender_->join()) << sender_->error();
    EXPECT_EQ(sender_->send_errors(), 0U);
    ASSERT_TRUE(alive()) << log();
    // The end of the data: both inputs stalled, and the reader has every published pose.
    const bool drained = diagnostics_->wait_until(
        [this](const std::vector<Diagnostics>& v) {
          if (v.empty()) return false;
          const Diagnostics& d = v.back();
          return d.value(kInputs, "lidar_stalled") == "true" &&
                 d.value(kInputs, "imu_stalled") == "true" &&
                 d.number(kEstimator, "odometry_published") ==
                     static_cast<long long>(odometry_->size());
        },
        std::chrono::duration_cast<std::chrono::milliseconds>(10s *
                                                              liod::test_support::kTimeScale));
    EXPECT_TRUE(drained) << "received " << odometry_->size() << "\n" << last_diagnostics();
  }

  /// SIGTERM, exit status 0, and the stop line's odometry count.
  long long stop_daemon() {
    EXPECT_TRUE(alive()) << log();
    ::kill(daemon_, SIGTERM);
    const int status = wait_child(daemon_, 30s);
    exited_ = status != -1;
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status << log();
    std::smatch m;
    const std::string text = log();
    static const std::regex kStopped(R"(stopped: \d+ scans processed, (\d+) odometry published)");
    if (!std::regex_search(text, m, kStopped)) {
      ADD_FAILURE() << "no stop line: " << text;
      return -1;
    }
    return std::atoll(m[1].str().c_str());
  }

  /// WATCHDOG=1 messages so far.
  std::size_t watchdog_pings() const {
    std::size_t n = 0;
    for (const std::string& m : notify_->messages()) n += m.find("WATCHDOG=1") != std::string::npos;
    return n;
  }

  bool alive() {
    if (exited_) return false;
    int status = 0;
    if (::waitpid(daemon_, &status, WNOHANG) == daemon_) {
      exited_ = true;
      return false;
    }
    return true;
  }

  std::string log() const { return slurp(dir_ / "liod.log"); }
  std::string last_diagnostics() const {
    const auto v = diagnostics_->items();
    return v.empty() ? std::string("no diagnostics") : v.back().text();
  }

  /// The poses on the recording's capture clock: host stamp - (host - capture) shift - the
  /// capture latency, so that they compare with groundtruth.tum (sensor time).
  std::vector<liod::StampedPose> on_sensor_clock(const std::vector<Pose>& poses) const {
    std::vector<liod::StampedPose> out;
    const StampNs shift = sender_->capture_to_host_ns() + kCaptureLatencyNs;
    for (const Pose& p : poses) {
      liod::StampedPose s = p.pose;
      s.stamp_ns = p.host_ns - shift;
      out.push_back(s);
    }
    return out;
  }
  /// Recording time (since the first datagram) of a sensor stamp [ns].
  StampNs since_first(StampNs sensor_ns) const {
    return sensor_ns + kCaptureLatencyNs - sender_->first_capture_ns();
  }

  /// The diagnostics message at which pred first held, or nullopt.
  std::optional<Diagnostics> first_where(
      const std::function<bool(const Diagnostics&)>& pred) const {
    for (const Diagnostics& d : diagnostics_->items()) {
      if (pred(d)) return d;
    }
    return std::nullopt;
  }

  fs::path rec_;
  fs::path dir_;
  std::uint16_t lidar_port_ = 0;
  std::uint16_t imu_port_ = 0;
  int domain_ = 0;
  std::vector<liod::StampedPose> gt_;
  std::unique_ptr<OdometryLog> odometry_;
  std::unique_ptr<DiagnosticsLog> diagnostics_;
  std::unique_ptr<NotifySocket> notify_;
  std::unique_ptr<Sender> sender_;
  pid_t daemon_ = -1;
  bool exited_ = false;
};

/// Largest step between consecutive pose stamps in [from, to) of recording time [ns].
StampNs largest_step(const std::vector<liod::StampedPose>& poses, StampNs from, StampNs to,
                     const std::function<StampNs(StampNs)>& since_first) {
  StampNs largest = 0;
  for (std::size_t i = 1; i < poses.size(); ++i) {
    const StampNs a = since_first(poses[i - 1].stamp_ns);
    const StampNs b = since_first(poses[i].stamp_ns);
    if (a >= from && b < to) largest = std::max(largest, b - a);
  }
  return largest;
}

/// Accuracy of the poses against the ground truth with one SE(3) alignment; max_after_m is the
/// largest error of the poses after `after_ns` of recording time.
struct Accuracy {
  std::size_t matched = 0;
  double rmse_m = 0.0;
  double max_m = 0.0;
  double max_after_m = 0.0;
};

std::optional<Accuracy> accuracy(const std::vector<liod::StampedPose>& gt,
                                 const std::vector<liod::StampedPose>& est, StampNs after_ns,
                                 const std::function<StampNs(StampNs)>& since_first) {
  const auto r = liod::eval::evaluate(gt, est);
  if (!r) return std::nullopt;
  Accuracy a;
  a.matched = r->matched;
  a.rmse_m = r->ate_m.rmse;
  a.max_m = r->ate_m.max;
  for (std::size_t i = 0; i < r->est_aligned.size(); ++i) {
    if (since_first(r->est_aligned[i].stamp_ns) > after_ns) {
      a.max_after_m = std::max(a.max_after_m, r->ate_errors_m[i]);
    }
  }
  return a;
}

// ---- (a) The LiDAR stops for 2 s and resumes; the IMU continues.
TEST_F(DaemonFaults, LidarOutageIsReportedAndBridged) {
  start_daemon();
  if (HasFatalFailure()) return;
  std::uint64_t dropped = 0;
  replay([&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
    if (d.destination_port == kRecordedLidarPort && t >= kFaultBeginNs && t < kFaultEndNs) {
      ++dropped;
      return;
    }
    send_as_recorded(d, out);
  });
  if (HasFatalFailure()) return;
  EXPECT_GT(dropped, 1000U);

  // While it lasted: the LiDAR input reported stalled, the IMU not.
  const auto stalled = first_where([](const Diagnostics& d) {
    return d.value(kInputs, "lidar_stalled") == "true" &&
           d.value(kInputs, "imu_stalled") == "false";
  });
  EXPECT_TRUE(stalled) << last_diagnostics();
  if (stalled) {
    EXPECT_NE(stalled->message(kInputs).find("LiDAR"), std::string::npos) << stalled->text();
    EXPECT_EQ(stalled->by_name.at(kInputs).level, 2) << stalled->text();  // ERROR
  }
  // After it: one LiDAR gap of ~2 s, bridged by the IMU; the estimator kept its state.
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  EXPECT_EQ(last.number(kInputs, "lidar_gaps"), 1) << last.text();
  EXPECT_NEAR(last.real(kInputs, "last_lidar_gap_s"), 2.0, 0.25) << last.text();
  EXPECT_EQ(last.number(kEstimator, "lidar_gaps_bridged"), 1) << last.text();
  EXPECT_EQ(last.number(kEstimator, "resets"), 0) << last.text();
  EXPECT_NE(log().find("warning: no LiDAR packets on UDP"), std::string::npos) << log();
  EXPECT_NE(log().find("LiDAR packets arrive again"), std::string::npos) << log();
  // No data now: the estimator waits, and is not taken for hung. The watchdog (every 0.25 s)
  // is still fed well past runtime.watchdog_stall (0.5 s) after the last scan: a restart by
  // systemd would not bring a sensor back and would lose the state.
  const std::size_t pings = watchdog_pings();
  const std::size_t diagnostics_now = diagnostics_->size();
  EXPECT_TRUE(diagnostics_->wait_until(
      [&](const std::vector<Diagnostics>& d) {
        return d.size() >= diagnostics_now + 7 && watchdog_pings() >= pings + 4;  // >= 1.2 s
      },
      5s))
      << notify_->all();

  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  const auto est = on_sensor_clock(received);
  const auto since = [this](StampNs s) { return since_first(s); };
  // Before the fault, every sweep's pose (10 Hz, none missing); after it, the odometry resumes
  // within two sweeps of the LiDAR's return and continues at 10 Hz.
  const auto first_after = std::find_if(est.begin(), est.end(), [&](const liod::StampedPose& p) {
    return since(p.stamp_ns) >= kFaultEndNs;
  });
  ASSERT_NE(first_after, est.end()) << "no pose after the LiDAR outage";
  const std::size_t after = static_cast<std::size_t>(est.end() - first_after);
  const StampNs end_ns = sender_->last_capture_ns() - sender_->first_capture_ns();
  EXPECT_LT(since(first_after->stamp_ns) - kFaultEndNs, 3 * kSweepPeriodNs);
  EXPECT_GE(after, static_cast<std::size_t>((end_ns - kFaultEndNs) / kSweepPeriodNs) - 3);
  EXPECT_LE(largest_step(est, 0, kFaultBeginNs, since), 3 * kSweepPeriodNs / 2);
  EXPECT_LE(largest_step(est, kFaultEndNs, end_ns + kNsPerS, since), 3 * kSweepPeriodNs / 2);
  // One trajectory, no jump: accurate with one alignment, after the outage too.
  const auto a = accuracy(gt_, est, kFaultEndNs, since);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->matched, est.size());
  EXPECT_LT(a->rmse_m, 0.15);
  EXPECT_LT(a->max_after_m, 0.30);
  std::printf(
      "LiDAR outage: %llu lidar datagrams dropped (2 s); %zu poses (%zu after), published %lld; "
      "gap %.3f s, ATE RMSE %.3f m, max after %.3f m\n",
      static_cast<unsigned long long>(dropped), est.size(), after, published,
      last.real(kInputs, "last_lidar_gap_s"), a->rmse_m, a->max_after_m);
}

// ---- (b) The IMU stops for 2 s and resumes; the LiDAR continues: LiDAR-only odometry through
// the outage (runtime.imu_fallback, the default) and back to tight coupling, without a reset.
TEST_F(DaemonFaults, ImuOutageGoesLidarOnlyAndBackWithoutAReset) {
  start_daemon();
  if (HasFatalFailure()) return;
  std::uint64_t dropped = 0;
  replay([&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
    if (d.destination_port == kRecordedImuPort && t >= kFaultBeginNs && t < kFaultEndNs) {
      ++dropped;
      return;
    }
    send_as_recorded(d, out);
  });
  if (HasFatalFailure()) return;
  EXPECT_GT(dropped, 150U);

  const auto stalled = first_where([](const Diagnostics& d) {
    return d.value(kInputs, "imu_stalled") == "true" &&
           d.value(kInputs, "lidar_stalled") == "false";
  });
  EXPECT_TRUE(stalled) << last_diagnostics();
  if (stalled) {
    EXPECT_NE(stalled->message(kInputs).find("IMU"), std::string::npos) << stalled->text();
    EXPECT_EQ(stalled->by_name.at(kInputs).level, 2) << stalled->text();  // ERROR
  }
  // While the IMU is out the estimator says so: mode lidar_only, a WARN.
  const auto lidar_only =
      first_where([](const Diagnostics& d) { return d.value(kEstimator, "mode") == "lidar_only"; });
  EXPECT_TRUE(lidar_only) << last_diagnostics();
  if (lidar_only) {
    EXPECT_EQ(lidar_only->by_name.at(kEstimator).level, 1) << lidar_only->text();  // WARN
  }
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  EXPECT_EQ(last.number(kInputs, "imu_gaps"), 1) << last.text();
  EXPECT_NEAR(last.real(kInputs, "last_imu_gap_s"), 2.0, 0.25) << last.text();
  EXPECT_EQ(last.number(kEstimator, "resets"), 0) << last.text();
  EXPECT_EQ(last.number(kEstimator, "imu_fallbacks"), 1) << last.text();
  EXPECT_EQ(last.number(kEstimator, "imu_returns"), 1) << last.text();
  EXPECT_EQ(last.value(kEstimator, "mode"), "tight") << last.text();
  EXPECT_NEAR(last.real(kEstimator, "time_lidar_only_s"), 2.0, 0.3) << last.text();
  EXPECT_NE(log().find("IMU data arrives again"), std::string::npos) << log();

  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  const auto est = on_sensor_clock(received);
  const auto since = [this](StampNs s) { return since_first(s); };
  // One odometry frame throughout: every pose at 10 Hz (none missing across the outage) and
  // accurate on one alignment of the whole run.
  const StampNs end_ns = sender_->last_capture_ns() - sender_->first_capture_ns();
  ASSERT_GE(est.size(), 40U);
  EXPECT_LE(largest_step(est, 0, end_ns + kNsPerS, since), 3 * kSweepPeriodNs / 2);
  const auto a = accuracy(gt_, est, 0, since);
  ASSERT_TRUE(a);
  EXPECT_LT(a->rmse_m, 0.10);
  std::printf(
      "IMU outage: %llu IMU datagrams dropped (2 s); %zu poses, one frame, ATE RMSE %.3f m (max "
      "%.3f m), published %lld; gap %.3f s, LiDAR-only %.2f s, resets %lld\n",
      static_cast<unsigned long long>(dropped), est.size(), a->rmse_m, a->max_after_m, published,
      last.real(kInputs, "last_imu_gap_s"), last.real(kEstimator, "time_lidar_only_s"),
      last.number(kEstimator, "resets"));
}

// ---- (c) A subscriber disappears and a new one joins; the first reader stays throughout.
TEST_F(DaemonFaults, SubscriberLeavesAndAnotherJoins) {
  auto leaving = odometry_log(domain_);
  ASSERT_TRUE(leaving->ok());
  start_daemon();
  if (HasFatalFailure()) return;
  auto subscribers_are = [this](long long n) {
    return diagnostics_->wait_until(
        [n](const std::vector<Diagnostics>& v) {
          return !v.empty() && v.back().number(kInputs, "odometry_subscribers") == n;
        },
        10s);
  };
  ASSERT_TRUE(subscribers_are(2)) << last_diagnostics();
  std::vector<Pose> left_with;
  std::unique_ptr<OdometryLog> joining;
  std::size_t published_alone = 0;
  replay([](const liod::drivers::io::UdpDatagram& d, StampNs,
            std::vector<Outgoing>& out) { send_as_recorded(d, out); },
         [&](Sender&) {
           // The leaving reader takes 15 poses, then its participant goes away.
           ASSERT_TRUE(
               leaving->wait_until([](const std::vector<Pose>& v) { return v.size() >= 15; }, 30s))
               << log();
           left_with = leaving->items();
           leaving.reset();
           // The daemon notices, and publishes on to the staying reader ...
           ASSERT_TRUE(subscribers_are(1)) << last_diagnostics();
           const std::size_t at_leave = odometry_->size();
           ASSERT_TRUE(odometry_->wait_until(
               [&](const std::vector<Pose>& v) { return v.size() >= at_leave + 5; }, 10s));
           // ... until a new one joins, which it notices too.
           joining = odometry_log(domain_);
           ASSERT_TRUE(joining->ok());
           ASSERT_TRUE(subscribers_are(2)) << last_diagnostics();
           published_alone = odometry_->size() - at_leave;
         });
  if (HasFatalFailure()) return;
  ASSERT_TRUE(joining);
  // The joining reader has what the staying one has, up to the last pose.
  const Pose last = odometry_->items().back();
  EXPECT_TRUE(joining->wait_until(
      [&](const std::vector<Pose>& v) { return !v.empty() && v.back().host_ns == last.host_ns; },
      5s));
  const std::vector<Pose> joined_with = joining->items();
  const long long published = stop_daemon();
  const std::vector<Pose> all = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(all.size()));
  ASSERT_FALSE(left_with.empty());
  ASSERT_FALSE(joined_with.empty());
  // Each reader received every pose published while it was there: the staying reader's poses
  // from its first sample on, in order, without a hole.
  auto contained = [&](const std::vector<Pose>& part) {
    const auto begin = std::find_if(
        all.begin(), all.end(), [&](const Pose& p) { return p.host_ns == part.front().host_ns; });
    if (begin == all.end() || static_cast<std::size_t>(all.end() - begin) < part.size()) {
      return false;
    }
    for (std::size_t i = 0; i < part.size(); ++i) {
      if (begin[static_cast<std::ptrdiff_t>(i)].host_ns != part[i].host_ns) return false;
    }
    return true;
  };
  EXPECT_TRUE(contained(left_with));
  EXPECT_TRUE(contained(joined_with));
  EXPECT_EQ(joined_with.back().host_ns, all.back().host_ns);
  EXPECT_GT(joined_with.front().host_ns, left_with.back().host_ns);
  EXPECT_GE(published_alone, 5U);
  const auto est = on_sensor_clock(all);
  const auto since = [this](StampNs s) { return since_first(s); };
  EXPECT_LE(largest_step(est, 0, 20 * kNsPerS, since), 3 * kSweepPeriodNs / 2);
  const auto a = accuracy(gt_, est, 0, since);
  ASSERT_TRUE(a);
  EXPECT_LT(a->rmse_m, 0.10);
  std::printf(
      "subscriber: the staying reader got %zu poses (published %lld), the leaving one %zu, %zu "
      "published with one subscriber, the joining one got %zu to the end; ATE RMSE %.3f m\n",
      all.size(), published, left_with.size(), published_alone, joined_with.size(), a->rmse_m);
}

// ---- (d) Corrupted datagrams next to the good ones on both ports.

/// A corrupted copy of `good`, of kind k: truncated, oversized, garbage of the right size,
/// garbage of another size, or the datagram with a few bits flipped.
std::vector<std::uint8_t> corrupt(const std::vector<std::uint8_t>& good, int kind,
                                  std::mt19937& rng) {
  auto byte = [&] { return static_cast<std::uint8_t>(rng() & 0xFFU); };
  auto in = [&](std::size_t lo, std::size_t hi) {
    return std::uniform_int_distribution<std::size_t>(lo, hi)(rng);
  };
  std::vector<std::uint8_t> out = good;
  switch (kind) {
    case 0:  // truncated (never empty)
      out.resize(in(1, good.size() - 1));
      break;
    case 1:  // oversized: trailing bytes
      for (std::size_t i = in(1, 64); i > 0; --i) out.push_back(byte());
      break;
    case 2:  // garbage, the right size
      for (auto& b : out) b = byte();
      break;
    case 3:  // garbage, another size
      out.resize(in(1, 2 * good.size()));
      for (auto& b : out) b = byte();
      break;
    default:  // 1 to 8 flipped bits
      for (std::size_t i = in(1, 8); i > 0; --i) {
        const std::size_t bit = in(0, 8 * good.size() - 1);
        out[bit / 8] = static_cast<std::uint8_t>(out[bit / 8] ^ (1U << (bit % 8)));
      }
      break;
  }
  return out;
}

TEST_F(DaemonFaults, CorruptedDatagramsAreCountedAndIgnored) {
  start_daemon();
  if (HasFatalFailure()) return;
  constexpr StampNs kFrom = 3 * kNsPerS;
  constexpr StampNs kTo = 7 * kNsPerS;
  constexpr std::size_t kLegacyImuBytes = 48;
  std::mt19937 rng(6);
  std::uint64_t lidar_seen = 0;
  std::uint64_t imu_seen = 0;
  std::uint64_t lidar_bad = 0;
  std::uint64_t imu_wrong_size = 0;
  std::uint64_t imu_right_size = 0;
  std::array<std::uint64_t, 5> kinds{};
  replay([&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
    send_as_recorded(d, out);
    if (t < kFrom || t >= kTo) return;
    const bool lidar = d.destination_port == kRecordedLidarPort;
    // Every 5th lidar and every 3rd IMU datagram is followed by a corrupted one.
    if (lidar ? ++lidar_seen % 5 != 0 : ++imu_seen % 3 != 0) return;
    const int kind = static_cast<int>(rng() % kinds.size());
    ++kinds[static_cast<std::size_t>(kind)];
    out.push_back({d.destination_port, corrupt(out.back().bytes, kind, rng)});
    if (lidar) {
      ++lidar_bad;
    } else if (out.back().bytes.size() == kLegacyImuBytes) {
      ++imu_right_size;
    } else {
      ++imu_wrong_size;
    }
  });
  if (HasFatalFailure()) return;
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  // Every corrupted lidar datagram fails the packet CRC; every wrong-size IMU datagram fails the
  // decoder; the right-size IMU ones that decode are rejected as implausible or out of place
  // (duplicate / suspect stamps), unless a flip left the stamp consistent.
  EXPECT_EQ(last.number(kInputs, "lidar_kernel_drops"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "lidar_malformed"), static_cast<long long>(lidar_bad))
      << last.text();
  EXPECT_EQ(last.number(kInputs, "imu_malformed"), static_cast<long long>(imu_wrong_size))
      << last.text();
  EXPECT_GE(last.number(kInputs, "imu_rejected"), static_cast<long long>(imu_right_size * 3 / 4))
      << last.text();
  EXPECT_EQ(last.number(kEstimator, "resets"), 0) << last.text();

  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  const auto est = on_sensor_clock(received);
  const auto since = [this](StampNs s) { return since_first(s); };
  // The odometry went on through the corruption at 10 Hz and stayed accurate.
  EXPECT_LE(largest_step(est, 0, 20 * kNsPerS, since), 3 * kSweepPeriodNs / 2);
  const StampNs end_ns = sender_->last_capture_ns() - sender_->first_capture_ns();
  EXPECT_GE(est.size(), static_cast<std::size_t>((end_ns - 3 * kNsPerS) / kSweepPeriodNs));
  const auto a = accuracy(gt_, est, kFrom, since);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->matched, est.size());
  EXPECT_LT(a->rmse_m, 0.15);
  EXPECT_LT(a->max_after_m, 0.30);
  std::printf(
      "corruption: %llu corrupted lidar datagrams (malformed %lld), %llu IMU of a wrong size "
      "(malformed %lld), %llu IMU of the right size (rejected %lld); kinds truncated %llu, "
      "oversized %llu, garbage %llu, garbage of another size %llu, bit flips %llu; %zu poses "
      "(published %lld), ATE RMSE %.3f m, max %.3f m\n",
      static_cast<unsigned long long>(lidar_bad), last.number(kInputs, "lidar_malformed"),
      static_cast<unsigned long long>(imu_wrong_size), last.number(kInputs, "imu_malformed"),
      static_cast<unsigned long long>(imu_right_size), last.number(kInputs, "imu_rejected"),
      static_cast<unsigned long long>(kinds[0]), static_cast<unsigned long long>(kinds[1]),
      static_cast<unsigned long long>(kinds[2]), static_cast<unsigned long long>(kinds[3]),
      static_cast<unsigned long long>(kinds[4]), est.size(), published, a->rmse_m, a->max_m);
}

// ---- (e) The sensor's clock steps back (a reboot, a PTP step) while it streams.

/// The recording's datagrams with the sensor's clock stepped by `step_ns` (lidar column stamps,
/// re-encoded with their CRC; the legacy IMU packet's three stamps).
class ClockStepper {
 public:
  static std::optional<ClockStepper> create(const fs::path& metadata) {
    auto meta = liod::drivers::ouster::load_metadata(metadata.string());
    if (!meta) return std::nullopt;
    auto codec = liod::drivers::ouster::LidarPacketCodec::create(*meta);
    if (!codec) return std::nullopt;
    return ClockStepper(std::move(*codec));
  }
  /// False when the lidar packet does not decode (the recording is not what this test expects).
  bool step(std::uint16_t port, std::vector<std::uint8_t>& bytes, StampNs step_ns) {
    if (port == kRecordedImuPort) {
      for (const std::size_t offset : {0U, 8U, 16U}) {  // system, accelerometer, gyroscope time
        std::uint64_t t = 0;
        std::memcpy(&t, bytes.data() + offset, sizeof(t));
        t = static_cast<std::uint64_t>(static_cast<StampNs>(t) + step_ns);
        std::memcpy(bytes.data() + offset, &t, sizeof(t));
      }
      return bytes.size() == 48;
    }
    if (codec_.decode(liod::drivers::Bytes(bytes.data(), bytes.size()), packet_) !=
        liod::drivers::ouster::PacketStatus::kOk) {
      return false;
    }
    for (auto& c : packet_.columns) {
      c.timestamp_ns = static_cast<std::uint64_t>(static_cast<StampNs>(c.timestamp_ns) + step_ns);
    }
    return codec_.encode(packet_, bytes);
  }

 private:
  explicit ClockStepper(liod::drivers::ouster::LidarPacketCodec codec)
      : codec_(std::move(codec)), packet_(codec_.make_packet()) {}
  liod::drivers::ouster::LidarPacketCodec codec_;
  liod::drivers::ouster::LidarPacket packet_;
};

TEST_F(DaemonFaults, SensorClockStepBackReinitialises) {
  auto stepper = ClockStepper::create(rec_ / "ouster_metadata.json");
  ASSERT_TRUE(stepper);
  start_daemon();
  if (HasFatalFailure()) return;
  constexpr StampNs kStepAtNs = 4'500'000'000;  // recording time of the step
  constexpr StampNs kStepNs = -30 * kNsPerS;
  std::uint64_t stepped = 0;
  std::uint64_t undecodable = 0;
  replay([&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
    send_as_recorded(d, out);
    if (t < kStepAtNs) return;
    if (stepper->step(d.destination_port, out.back().bytes, kStepNs)) {
      ++stepped;
    } else {
      ++undecodable;
    }
  });
  if (HasFatalFailure()) return;
  EXPECT_EQ(undecodable, 0U);
  EXPECT_GT(stepped, 2000U);
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  // One event, one re-initialisation, named.
  EXPECT_EQ(last.number(kInputs, "clock_jumps"), 1) << last.text();
  EXPECT_EQ(last.number(kEstimator, "resets"), 1) << last.text();
  std::smatch m;
  const std::string reason = last.value(kEstimator, "last_reset");
  ASSERT_TRUE(std::regex_search(reason, m, std::regex(R"(clock jumped back by (\d+\.\d+) s)")))
      << last.text();
  EXPECT_NEAR(std::atof(m[1].str().c_str()), 30.0, 0.15) << reason;  // to within one sweep
  EXPECT_NE(log().find("warning: estimator re-initialised: "), std::string::npos) << log();

  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  // Host stamps never go back: the sensor clock's new epoch is placed on the host clock again.
  for (std::size_t i = 1; i < received.size(); ++i) {
    EXPECT_GT(received[i].host_ns, received[i - 1].host_ns) << i;
  }
  const auto est = on_sensor_clock(received);
  const auto since = [this](StampNs s) { return since_first(s); };
  std::vector<liod::StampedPose> before;
  std::vector<liod::StampedPose> after;
  for (const auto& p : est) (since(p.stamp_ns) < kStepAtNs ? before : after).push_back(p);
  ASSERT_GE(before.size(), 15U);
  EXPECT_LE(largest_step(before, 0, kStepAtNs, since), 3 * kSweepPeriodNs / 2);
  const auto a = accuracy(gt_, before, 0, since);
  ASSERT_TRUE(a);
  EXPECT_LT(a->rmse_m, 0.10);
  // After the step: re-initialised (init.window), then tracking again in a new odometry frame.
  const StampNs end_ns = sender_->last_capture_ns() - sender_->first_capture_ns();
  ASSERT_GE(after.size(), 15U) << "too few poses after the clock step";
  EXPECT_LE(largest_step(after, 0, end_ns + kNsPerS, since), 3 * kSweepPeriodNs / 2);
  const auto b = accuracy(gt_, after, 0, since);
  ASSERT_TRUE(b);
  EXPECT_LT(b->rmse_m, 0.30);
  std::printf(
      "clock step: sensor clock -30 s at %.1f s (%llu datagrams re-stamped); %zu poses before "
      "(ATE RMSE %.3f m), %zu after from %.2f s (ATE RMSE %.3f m), published %lld; clock jumps "
      "%lld, resets %lld (%s)\n",
      static_cast<double>(kStepAtNs) * 1e-9, static_cast<unsigned long long>(stepped),
      before.size(), a->rmse_m, after.size(),
      static_cast<double>(since(after.front().stamp_ns)) * 1e-9, b->rmse_m, published,
      last.number(kInputs, "clock_jumps"), last.number(kEstimator, "resets"),
      last.value(kEstimator, "last_reset").c_str());
}

// ---- (e2) The daemon and liod-replay on the same datagrams: one live core (issue 13). The sender
// drops the IMU for 2 s and then steps the sensor clock back 30 s, and writes what it sent (with
// the send times) into a pcap; liod-replay runs that pcap with the daemon's configuration. Both
// feed liod::LiveOdometry the same sequence (arrival order, the same IMU guard), so the
// trajectories are byte-identical and the resets, gaps, jumps and drops are equal.
TEST_F(DaemonFaults, DaemonAndReplayAgreeOnARecordingWithFaults) {
  auto stepper = ClockStepper::create(rec_ / "ouster_metadata.json");
  ASSERT_TRUE(stepper);
  const std::vector<std::string> same = {"publish.stamp_source=sensor",
                                         "mapping.deterministic_rebuild=true"};
  start_daemon(same);
  if (HasFatalFailure()) return;
  constexpr StampNs kOutageBeginNs = 3 * kNsPerS;
  constexpr StampNs kOutageEndNs = 5 * kNsPerS;
  constexpr StampNs kStepAtNs = 7'300'000'000;
  constexpr StampNs kCorruptFromNs = 1'500'000'000;
  std::uint64_t stepped = 0;
  std::uint64_t corrupted = 0;
  std::uint64_t seen = 0;
  std::mt19937 rng(8);
  const fs::path sent = dir_ / "sent.pcap";
  replay(
      [&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
        if (d.destination_port == kRecordedImuPort && t >= kOutageBeginNs && t < kOutageEndNs) {
          return;
        }
        send_as_recorded(d, out);
        // Before the outage, every 4th datagram is followed by a corrupted copy.
        if (t >= kCorruptFromNs && t < kOutageBeginNs && ++seen % 4 == 0) {
          out.push_back(
              {d.destination_port, corrupt(out.back().bytes, static_cast<int>(rng() % 5), rng)});
          ++corrupted;
          return;
        }
        if (t >= kStepAtNs && stepper->step(d.destination_port, out.back().bytes, -30 * kNsPerS)) {
          ++stepped;
        }
      },
      {}, sent);
  if (HasFatalFailure()) return;
  EXPECT_GT(stepped, 1000U);
  EXPECT_GT(corrupted, 250U);
  const auto diags = diagnostics_->items();
  ASSERT_FALSE(diags.empty());
  const Diagnostics& last = diags.back();
  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  {
    auto w = liod::dataset::TumWriter::open(dir_ / "daemon.tum");
    ASSERT_TRUE(w) << w.error();
    for (const Pose& p : received) w->write(p.pose);  // stamps: the sensor's clock
    ASSERT_TRUE(w->close());
  }

  // liod-replay with the daemon's configuration on what the daemon received.
  std::string cmd =
      std::string(LIOD_REPLAY_BIN) + " --config " + LIOD_SOURCE_DIR +
      "/config/ouster.yaml --set lidar.metadata=" + (rec_ / "ouster_metadata.json").string();
  for (const std::string& a : same) cmd += " --set " + a;
  cmd += " --input " + sent.string() + " --trajectory " + (dir_ / "replay.tum").string() +
         " --stats " + (dir_ / "replay.json").string() + " > " + (dir_ / "replay.log").string() +
         " 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(dir_ / "replay.log");
  const nlohmann::json stats = nlohmann::json::parse(slurp(dir_ / "replay.json"));
  const nlohmann::json& live = stats["live"];

  // Both faults happened, in both: the clock jump re-initialised, the IMU outage went LiDAR-only
  // and back (runtime.imu_fallback).
  EXPECT_EQ(last.number(kEstimator, "resets"), 1) << last.text();
  EXPECT_EQ(last.number(kEstimator, "imu_fallbacks"), 1) << last.text();
  EXPECT_EQ(live["imu_fallbacks"].get<long long>(), 1) << live.dump();
  EXPECT_EQ(last.number(kInputs, "imu_gaps"), 1) << last.text();
  EXPECT_EQ(last.number(kInputs, "clock_jumps"), 1) << last.text();
  for (const char* key :
       {"imu_gaps", "lidar_gaps", "clock_jumps", "imu_implausible", "scans_given_up_imu_late",
        "scans_given_up_no_imu", "scans_given_up_out_of_order", "scans_given_up_queue"}) {
    EXPECT_EQ(last.number(kInputs, key), live[key].get<long long>()) << key << "\n" << last.text();
  }
  for (const char* key : {"resets", "lidar_gaps_bridged"}) {
    EXPECT_EQ(last.number(kEstimator, key), live[key].get<long long>()) << key << "\n"
                                                                        << last.text();
  }
  EXPECT_EQ(last.value(kEstimator, "last_reset"), live["last_reset"].get<std::string>());
  EXPECT_EQ(last.number(kInputs, "imu_rejected"),
            stats["input_reader"]["imu_guard"]["rejected"].get<long long>())
      << last.text();
  // The corrupted datagrams: the same ones fail the decoders (one stream per port in the
  // daemon, one stream for both in the replay).
  EXPECT_GT(last.number(kInputs, "lidar_malformed"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "lidar_malformed") + last.number(kInputs, "imu_malformed"),
            stats["input_reader"]["decoder"]["malformed"].get<long long>())
      << last.text();
  // Nothing was dropped between the daemon's threads, so the sequences were the same.
  EXPECT_EQ(last.number(kInputs, "scans_dropped"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "imu_dropped"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "inputs_out_of_arrival_order"), 0) << last.text();

  // The same poses, to the last printed digit.
  const std::string daemon_tum = slurp(dir_ / "daemon.tum");
  const std::string replay_tum = slurp(dir_ / "replay.tum");
  EXPECT_GT(received.size(), 30U);
  EXPECT_EQ(stats["poses_written"].get<std::size_t>(), received.size());
  EXPECT_TRUE(daemon_tum == replay_tum)
      << "daemon.tum and replay.tum differ (kept in " << dir_ << ")";
  std::printf(
      "daemon vs replay: %zu poses, byte-identical %s; %llu corrupted datagrams; resets %lld "
      "(%s), imu gaps %lld, clock jumps %lld, imu rejected %lld\n",
      received.size(), daemon_tum == replay_tum ? "yes" : "no",
      static_cast<unsigned long long>(corrupted), last.number(kEstimator, "resets"),
      last.value(kEstimator, "last_reset").c_str(), last.number(kInputs, "imu_gaps"),
      last.number(kInputs, "clock_jumps"), last.number(kInputs, "imu_rejected"));
}

// ---- (f) The IMU stream arrives behind the LiDAR stream (a CAN or USB IMU behind a busy bus,
// a LiDAR IMU on another socket). Each IMU datagram is sent `lag` after its recorded time.

/// A plan that delays the IMU datagrams by lag_ns and sends the LiDAR ones as recorded.
Plan lagging_imu(StampNs lag_ns) {
  struct Held {
    StampNs due_ns;
    Outgoing datagram;
  };
  auto held = std::make_shared<std::vector<Held>>();
  return [held, lag_ns](const liod::drivers::io::UdpDatagram& d, StampNs t,
                        std::vector<Outgoing>& out) {
    std::size_t sent = 0;
    while (sent < held->size() && (*held)[sent].due_ns <= t) {
      out.push_back(std::move((*held)[sent].datagram));
      ++sent;
    }
    held->erase(held->begin(), held->begin() + static_cast<std::ptrdiff_t>(sent));
    if (d.destination_port == kRecordedImuPort) {
      held->push_back({t + lag_ns, {d.destination_port, {d.payload.begin(), d.payload.end()}}});
      return;
    }
    send_as_recorded(d, out);
  };
}

/// Poses stamped on the sensor clock (publish.stamp_source sensor).
std::vector<liod::StampedPose> sensor_stamped(const std::vector<Pose>& poses) {
  std::vector<liod::StampedPose> out;
  for (const Pose& p : poses) out.push_back(p.pose);
  return out;
}

TEST_F(DaemonFaults, ImuLagWithinTheBudgetCostsLatencyNotScans) {
  // Sensor stamps: with the IMU late, the host clock mapping (from IMU arrivals) would shift.
  start_daemon({"publish.stamp_source=sensor"});
  if (HasFatalFailure()) return;
  constexpr StampNs kLagNs = 500'000'000;
  replay(lagging_imu(kLagNs));
  if (HasFatalFailure()) return;
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  // Under runtime.imu_wait (1 s): nothing given up, the lag measured.
  EXPECT_EQ(last.number(kInputs, "scans_given_up_imu_late"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "scans_given_up_queue"), 0) << last.text();
  EXPECT_EQ(last.number(kEstimator, "resets"), 0) << last.text();
  const auto lag =
      first_where([](const Diagnostics& d) { return d.real(kInputs, "imu_lag_s") > 0.4; });
  ASSERT_TRUE(lag) << last_diagnostics();
  EXPECT_NEAR(lag->real(kInputs, "imu_lag_s"), 0.5, 0.11) << lag->text();
  const long long published = stop_daemon();
  const auto est = sensor_stamped(odometry_->items());
  EXPECT_EQ(published, static_cast<long long>(est.size()));
  // Every sweep the IMU covered before the recording ended (it ends 0.5 s early for the IMU),
  // past the 2 s initialisation window.
  const StampNs end_ns = sender_->last_capture_ns() - sender_->first_capture_ns();
  EXPECT_GE(est.size(),
            static_cast<std::size_t>((end_ns - kLagNs - 2 * kNsPerS) / kSweepPeriodNs) - 3);
  const auto r = liod::eval::evaluate(gt_, est);
  ASSERT_TRUE(r) << r.error();
  EXPECT_LT(r->ate_m.rmse, 0.10);
  std::printf(
      "IMU lag 0.5 s: %zu poses (published %lld), given up %lld, lag seen %.2f s, ATE "
      "RMSE %.3f m\n",
      est.size(), published, last.number(kInputs, "scans_given_up_imu_late"),
      lag->real(kInputs, "imu_lag_s"), r->ate_m.rmse);
}

TEST_F(DaemonFaults, ImuLagBeyondTheBudgetIsCountedAndAnError) {
  start_daemon({"publish.stamp_source=sensor", "runtime.imu_wait=0.3"});
  if (HasFatalFailure()) return;
  replay(lagging_imu(500'000'000));
  if (HasFatalFailure()) return;
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  const long long given_up = last.number(kInputs, "scans_given_up_imu_late");
  // About every sweep of the recording: each waits 0.3 s at most for an IMU 0.5 s behind.
  EXPECT_GE(given_up, 70) << last.text();
  const auto error = first_where([](const Diagnostics& d) {
    return d.by_name.at(kInputs).level == 2 &&
           d.message(kInputs).find("given up waiting for IMU data") != std::string::npos;
  });
  ASSERT_TRUE(error) << last_diagnostics();
  EXPECT_NE(error->message(kInputs).find("runtime.imu_wait 0.30 s"), std::string::npos)
      << error->text();
  EXPECT_NE(log().find("scans given up waiting for IMU data"), std::string::npos) << log();
  (void)stop_daemon();
  const std::string text = log();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(text, m, std::regex(R"(scans given up: (\d+) IMU late)"))) << text;
  EXPECT_EQ(std::atoll(m[1].str().c_str()), given_up);
  std::printf("IMU lag 0.5 s, budget 0.3 s: %lld sweeps given up; diagnostics: %s\n", given_up,
              error->message(kInputs).c_str());
}

// ---- (g) Bad IMU datagrams while the clock model warms up: flipped stamp bits and stale
// repeats in the first 0.5 s, before any genuine reference exists.
TEST_F(DaemonFaults, CorruptImuDuringTheWarmUpIsRejected) {
  start_daemon();
  if (HasFatalFailure()) return;
  std::vector<std::vector<std::uint8_t>> recent_imu;
  std::uint64_t corrupt = 0;
  std::uint64_t imu_seen = 0;
  replay([&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
    const bool imu = d.destination_port == kRecordedImuPort;
    if (!imu || t >= 500'000'000) {
      send_as_recorded(d, out);
      return;
    }
    std::vector<std::uint8_t> bytes(d.payload.begin(), d.payload.end());
    ASSERT_EQ(bytes.size(), 48U);
    ++imu_seen;
    // The very first datagram and every 3rd after: a copy with stamp bit 31 (2.1 s) or 34
    // (17 s) flipped goes first; every 4th: a stale repeat of one from 40 ms before.
    if (imu_seen % 3 == 1) {
      std::vector<std::uint8_t> flipped = bytes;
      const int bit = imu_seen % 2 == 1 ? 31 : 34;
      for (const std::size_t offset : {0U, 8U, 16U}) flipped[offset + bit / 8] ^= 1U << (bit % 8);
      out.push_back({d.destination_port, std::move(flipped)});
      ++corrupt;
    }
    if (imu_seen % 4 == 0 && recent_imu.size() >= 4) {
      out.push_back({d.destination_port, recent_imu[recent_imu.size() - 4]});
      ++corrupt;
    }
    recent_imu.push_back(bytes);
    out.push_back({d.destination_port, std::move(bytes)});
  });
  if (HasFatalFailure()) return;
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  EXPECT_EQ(last.number(kEstimator, "resets"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "imu_gaps"), 0) << last.text();
  // The corrupt ones are rejected, the genuine ones kept (a handful of genuine samples may wait
  // out the warm-up's first window).
  EXPECT_GE(last.number(kInputs, "imu_rejected"), static_cast<long long>(corrupt)) << last.text();
  EXPECT_LE(last.number(kInputs, "imu_rejected"), static_cast<long long>(corrupt) + 20)
      << last.text();
  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  const auto est = on_sensor_clock(received);
  const StampNs end_ns = sender_->last_capture_ns() - sender_->first_capture_ns();
  EXPECT_GE(est.size(), static_cast<std::size_t>((end_ns - 2 * kNsPerS) / kSweepPeriodNs) - 3);
  const auto since = [this](StampNs s) { return since_first(s); };
  const auto a = accuracy(gt_, est, 0, since);
  ASSERT_TRUE(a);
  EXPECT_LT(a->rmse_m, 0.10);
  std::printf(
      "warm-up corruption: %llu corrupt IMU datagrams in the first 0.5 s, rejected %lld; "
      "%zu poses (published %lld), resets %lld, ATE RMSE %.3f m, max %.3f m\n",
      static_cast<unsigned long long>(corrupt), last.number(kInputs, "imu_rejected"), est.size(),
      published, last.number(kEstimator, "resets"), a->rmse_m, a->max_m);
}

// ---- (h) The daemon is stopped (SIGSTOP, as a starved computer or a debugger does) for 3 s
// while the sensor streams: the kernel drops what its buffer cannot hold, the backlog arrives
// late. A receive gap, not a clock jump: bridged, no reset.
TEST_F(DaemonFaults, StoppedProcessIsAReceiveGapNotAClockJump) {
  // A receive buffer smaller than 3 s of LiDAR data, so the kernel drops; the bridge must span
  // the whole stop.
  start_daemon({"lidar.receive_buffer_bytes=2000000", "runtime.lidar_gap=4"});
  if (HasFatalFailure()) return;
  constexpr StampNs kStopAtNs = 4 * kNsPerS;
  constexpr StampNs kStopForNs = 3 * kNsPerS;
  bool stopped = false;
  bool resumed = false;
  replay([](const liod::drivers::io::UdpDatagram& d, StampNs /*t*/,
            std::vector<Outgoing>& out) { send_as_recorded(d, out); },
         [&](Sender& sender) {
           // The sender's progress is the recording's pace: stop at 4 s, resume 3 s later
           // (bounded: the recording lasts 9 s).
           const auto deadline = std::chrono::steady_clock::now() + 30s;
           const auto reach = [&](StampNs t) {
             while (sender.progress_ns() < t && std::chrono::steady_clock::now() < deadline) {
               std::this_thread::sleep_for(5ms);
             }
           };
           reach(kStopAtNs);
           stopped = ::kill(daemon_, SIGSTOP) == 0;
           reach(kStopAtNs + kStopForNs);
           resumed = ::kill(daemon_, SIGCONT) == 0;
         });
  if (HasFatalFailure()) return;
  ASSERT_TRUE(stopped && resumed);
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  const Diagnostics& last = v.back();
  EXPECT_GT(last.number(kInputs, "lidar_kernel_drops"), 0) << last.text();
  EXPECT_EQ(last.number(kInputs, "clock_jumps"), 0) << last.text();
  EXPECT_EQ(last.number(kEstimator, "resets"), 0) << last.text();
  EXPECT_EQ(last.number(kEstimator, "lidar_gaps_bridged"), 1) << last.text();
  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  const auto est = on_sensor_clock(received);
  const auto since = [this](StampNs s) { return since_first(s); };
  const auto a = accuracy(gt_, est, kStopAtNs + kStopForNs, since);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->matched, est.size());
  EXPECT_LT(a->rmse_m, 0.15);
  EXPECT_LT(a->max_after_m, 0.30);
  std::printf(
      "SIGSTOP 3 s: kernel drops %lld, gap %.2f s bridged %lld, clock jumps %lld, resets "
      "%lld; %zu poses (published %lld), ATE RMSE %.3f m, max after %.3f m\n",
      last.number(kInputs, "lidar_kernel_drops"), last.real(kInputs, "last_lidar_gap_s"),
      last.number(kEstimator, "lidar_gaps_bridged"), last.number(kInputs, "clock_jumps"),
      last.number(kEstimator, "resets"), est.size(), published, a->rmse_m, a->max_after_m);
}

// ---- (i) Every published field against the ground truth, on a clean run: the pose, the twist
// (linear and angular, base frame) and the covariances, of the scan-rate and the IMU-rate
// odometry. The angular rate once had the gyro bias subtracted twice: its mean error was minus
// the true bias (here -1.6e-3 rad/s about z).

/// The ground truth's body-frame velocity and angular rate at t, by central differences of the
/// IMU-rate poses (groundtruth.tum is the IMU frame, 200 Hz, exact B-spline samples).
struct TrueTwist {
  Eigen::Vector3d v_body_mps;
  Eigen::Vector3d w_body_radps;
};
std::optional<TrueTwist> true_twist(const std::vector<liod::StampedPose>& gt, StampNs t) {
  const auto it =
      std::lower_bound(gt.begin(), gt.end(), t,
                       [](const liod::StampedPose& p, StampNs s) { return p.stamp_ns < s; });
  if (it == gt.begin() || it == gt.end()) return std::nullopt;
  const liod::StampedPose& a = *(it - 1);
  const liod::StampedPose& b = *it;
  const double dt = static_cast<double>(b.stamp_ns - a.stamp_ns) * 1e-9;
  if (dt <= 0.0 || dt > 0.02) return std::nullopt;
  const Eigen::Matrix3d Ra = a.q.toRotationMatrix();
  const Eigen::AngleAxisd d(Ra.transpose() * b.q.toRotationMatrix());
  TrueTwist out;
  out.w_body_radps = d.axis() * d.angle() / dt;
  out.v_body_mps = Ra.transpose() * (b.p - a.p) / dt;
  return out;
}

/// Per-axis mean and RMS of (published - true) twist over the poses past `after_ns`.
struct TwistErrors {
  std::size_t n = 0;
  Eigen::Vector3d w_mean = Eigen::Vector3d::Zero();
  double w_rms = 0.0;
  Eigen::Vector3d v_mean = Eigen::Vector3d::Zero();
  double v_rms = 0.0;
};
TwistErrors twist_errors(const std::vector<liod::StampedPose>& gt, const std::vector<Pose>& poses,
                         const std::function<StampNs(const Pose&)>& sensor_time) {
  TwistErrors e;
  for (const Pose& p : poses) {
    const auto truth = true_twist(gt, sensor_time(p));
    if (!truth) continue;
    const Eigen::Vector3d dw = p.w_base_radps - truth->w_body_radps;
    const Eigen::Vector3d dv = p.v_base_mps - truth->v_body_mps;
    e.w_mean += dw;
    e.v_mean += dv;
    e.w_rms += dw.squaredNorm();
    e.v_rms += dv.squaredNorm();
    ++e.n;
  }
  if (e.n == 0) return e;
  const auto n = static_cast<double>(e.n);
  e.w_mean /= n;
  e.v_mean /= n;
  e.w_rms = std::sqrt(e.w_rms / n);
  e.v_rms = std::sqrt(e.v_rms / n);
  return e;
}

/// A covariance as published must be symmetric, positive definite and finite.
void expect_covariance(const Eigen::Matrix<double, 6, 6>& c, const char* what) {
  ASSERT_TRUE(c.allFinite()) << what;
  EXPECT_LT((c - c.transpose()).cwiseAbs().maxCoeff(), 1e-12 + 1e-9 * c.cwiseAbs().maxCoeff())
      << what;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(c);
  EXPECT_GT(es.eigenvalues().minCoeff(), 0.0) << what << "\n" << c;
}

TEST_F(DaemonFaults, EveryPublishedFieldMatchesTheGroundTruth) {
  OdometryLog imu_rate(domain_, &nav_msgs_msg_dds__Odometry__desc, "rt/liod/odometry_imu", to_pose);
  ASSERT_TRUE(imu_rate.ok());
  start_daemon();
  if (HasFatalFailure()) return;
  replay([](const liod::drivers::io::UdpDatagram& d, StampNs /*t*/, std::vector<Outgoing>& out) {
    send_as_recorded(d, out);
  });
  if (HasFatalFailure()) return;
  ASSERT_TRUE(imu_rate.wait_until([](const std::vector<Pose>& v) { return v.size() > 500; }, 5s));
  (void)stop_daemon();
  const std::vector<Pose> scans = odometry_->items();
  const std::vector<Pose> fast = imu_rate.items();
  ASSERT_GT(scans.size(), 50U);
  const StampNs shift = sender_->capture_to_host_ns() + kCaptureLatencyNs;
  const auto sensor_time = [shift](const Pose& p) { return p.host_ns - shift; };
  // The pose (one alignment) of both topics.
  for (const auto* poses : {&scans, &fast}) {
    const auto r = liod::eval::evaluate(gt_, on_sensor_clock(*poses));
    ASSERT_TRUE(r) << r.error();
    EXPECT_LT(r->ate_m.rmse, 0.05) << poses->size();
  }
  // The twist, in the base frame (the IMU here): no offset left in the angular rate beyond a
  // tenth of this IMU's z bias, and small noise-level errors.
  const TwistErrors es = twist_errors(gt_, scans, sensor_time);
  const TwistErrors ef = twist_errors(gt_, fast, sensor_time);
  ASSERT_GT(es.n, 50U);
  ASSERT_GT(ef.n, 500U);
  for (int k = 0; k < 3; ++k) {
    EXPECT_LT(std::abs(ef.w_mean[k]), 3e-4) << "IMU-rate angular rate, axis " << k;
    EXPECT_LT(std::abs(es.w_mean[k]), 8e-4) << "scan-rate angular rate, axis " << k;
    EXPECT_LT(std::abs(ef.v_mean[k]), 0.03) << "IMU-rate velocity, axis " << k;
    EXPECT_LT(std::abs(es.v_mean[k]), 0.03) << "scan-rate velocity, axis " << k;
  }
  EXPECT_LT(es.w_rms, 0.01);
  EXPECT_LT(ef.w_rms, 0.01);
  EXPECT_LT(es.v_rms, 0.05);
  EXPECT_LT(ef.v_rms, 0.08);
  // The covariances: valid matrices, the position's growing while driving (no map prior: the
  // odometry's uncertainty accumulates), the twist's angular block from the gyro bias.
  for (const Pose& p : scans) {
    expect_covariance(p.pose_cov, "pose covariance");
    expect_covariance(p.twist_cov, "twist covariance");
    if (HasFailure()) break;
  }
  const auto position_variance = [](const Pose& p) {
    return p.pose_cov(0, 0) + p.pose_cov(1, 1) + p.pose_cov(2, 2);
  };
  EXPECT_GT(position_variance(scans.back()), position_variance(scans[scans.size() / 3]));
  // The drift term (publish.drift_translation / drift_yaw, defaults here): the position sigma
  // per axis is the default fraction of the distance the published poses travelled (the
  // filter's own millimetre is negligible next to it), the yaw sigma likewise.
  double travelled_m = 0.0;
  for (std::size_t i = 1; i < scans.size(); ++i)
    travelled_m += (scans[i].pose.p - scans[i - 1].pose.p).norm();
  const liod::publish::DriftModel drift;
  const Pose& end = scans.back();
  const double sigma_x = std::sqrt(end.pose_cov(0, 0));
  const double sigma_yaw_deg = std::sqrt(end.pose_cov(5, 5)) * 180.0 / 3.14159265358979323846;
  ASSERT_GT(travelled_m, 10.0);
  EXPECT_NEAR(sigma_x, drift.translation_fraction * travelled_m,
              0.01 * drift.translation_fraction * travelled_m + 2e-3);
  EXPECT_NEAR(sigma_yaw_deg, drift.yaw_deg_per_m * travelled_m,
              0.01 * drift.yaw_deg_per_m * travelled_m + 0.01);
  std::printf("drift: %.1f m travelled, published position sigma %.3f m, yaw sigma %.3f deg\n",
              travelled_m, sigma_x, sigma_yaw_deg);
  std::printf(
      "every field: %zu scan poses, %zu IMU-rate; angular rate mean error (%.1e %.1e %.1e) / "
      "(%.1e %.1e %.1e) rad/s, RMS %.4f / %.4f; velocity mean error (%.3f %.3f %.3f) m/s, RMS "
      "%.3f / %.3f m/s (scan / IMU rate)\n",
      scans.size(), fast.size(), es.w_mean.x(), es.w_mean.y(), es.w_mean.z(), ef.w_mean.x(),
      ef.w_mean.y(), ef.w_mean.z(), es.w_rms, ef.w_rms, es.v_mean.x(), es.v_mean.y(), es.v_mean.z(),
      es.v_rms, ef.v_rms);
}

// ---- (j) Datagrams from another sender than lidar.source_address, on both ports.

/// A UDP socket bound to `address` (port chosen by the kernel), or -1.
int socket_from(const char* address) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  ::inet_pton(AF_INET, address, &a.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

/// Sends `count` small datagrams from `fd` to 127.0.0.1:`port`; how many went out.
int send_junk(int fd, std::uint16_t port, int count) {
  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(port);
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const std::array<std::uint8_t, 64> payload{};
  int sent = 0;
  for (int i = 0; i < count; ++i) {
    sent += ::sendto(fd, payload.data(), payload.size(), 0, reinterpret_cast<sockaddr*>(&to),
                     sizeof(to)) == static_cast<ssize_t>(payload.size());
  }
  return sent;
}

TEST_F(DaemonFaults, DatagramsFromOtherSendersAreCountedOnEveryPort) {
  start_daemon({"lidar.source_address=127.0.0.1"});
  if (HasFatalFailure()) return;
  const int stranger = socket_from("127.0.0.2");
  ASSERT_GE(stranger, 0) << std::strerror(errno);
  EXPECT_EQ(send_junk(stranger, lidar_port_, 7), 7);
  EXPECT_EQ(send_junk(stranger, imu_port_, 5), 5);
  ::close(stranger);
  const bool counted = diagnostics_->wait_until(
      [](const std::vector<Diagnostics>& v) {
        return !v.empty() && v.back().number(kInputs, "lidar_filtered_source") == 7 &&
               v.back().number(kInputs, "imu_filtered_source") == 5;
      },
      20s);
  EXPECT_TRUE(counted) << last_diagnostics();
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  EXPECT_EQ(v.back().number(kInputs, "lidar_datagrams"), 0) << "filtered ones are not data";
  EXPECT_EQ(v.back().number(kInputs, "imu_datagrams"), 0);
  (void)stop_daemon();
  EXPECT_NE(log().find("datagrams filtered (source_address): LiDAR 7, IMU 5"), std::string::npos)
      << log();
}

// ---- (g) Errors of the LiDAR socket: reported once, counted, and received through again.

/// The descriptor number of the UDP socket `pid` has bound to `port` (/proc/net/udp gives the
/// socket's inode, /proc/<pid>/fd the descriptor linked to it), or -1.
int socket_fd_of(pid_t pid, std::uint16_t port) {
  std::ifstream udp("/proc/net/udp");
  std::string line;
  std::getline(udp, line);  // the header
  unsigned long inode = 0;
  while (std::getline(udp, line)) {
    unsigned local_port = 0;
    unsigned long node = 0;
    if (std::sscanf(line.c_str(), " %*u: %*x:%x %*x:%*x %*x %*x:%*x %*x:%*x %*x %*u %*u %lu",
                    &local_port, &node) == 2 &&
        local_port == port) {
      inode = node;
    }
  }
  if (inode == 0) return -1;
  const std::string target = "socket:[" + std::to_string(inode) + "]";
  const fs::path fds = "/proc/" + std::to_string(pid) + "/fd";
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fds, ec)) {
    if (fs::read_symlink(entry.path(), ec).string() == target) {
      return std::atoi(entry.path().filename().c_str());
    }
  }
  return -1;
}

TEST_F(DaemonFaults, LidarSocketErrorsAreReportedAndRecovered) {
  start_daemon();
  if (HasFatalFailure()) return;
  // The daemon's own LiDAR socket, shared into this process (pidfd_getfd; the daemon is our
  // child). With IP_RECVERR on it, a datagram it sends to a port nobody listens on comes back
  // as an ICMP port unreachable, which becomes the socket's pending error: the daemon's next
  // receive fails with ECONNREFUSED, once, and the one after works again.
  const int target = socket_fd_of(daemon_, lidar_port_);
  ASSERT_GE(target, 0) << "no socket on UDP " << lidar_port_;
  const int pidfd = static_cast<int>(::syscall(SYS_pidfd_open, daemon_, 0));
  ASSERT_GE(pidfd, 0) << std::strerror(errno);
  const int fd = static_cast<int>(::syscall(SYS_pidfd_getfd, pidfd, target, 0));
  ::close(pidfd);
  if (fd < 0 && errno == EPERM) GTEST_SKIP() << "pidfd_getfd not permitted here";
  ASSERT_GE(fd, 0) << std::strerror(errno);
  int on = 1;
  ASSERT_EQ(::setsockopt(fd, IPPROTO_IP, IP_RECVERR, &on, sizeof(on)), 0) << std::strerror(errno);
  EXPECT_EQ(send_junk(fd, free_udp_port(), 1), 1);
  const bool failed = diagnostics_->wait_until(
      [](const std::vector<Diagnostics>& v) {
        return !v.empty() && v.back().number(kInputs, "lidar_receive_errors") == 1;
      },
      20s);
  EXPECT_TRUE(failed) << last_diagnostics();
  // The ICMP report stays on the socket's error queue (POLLERR) until read: read it, turn
  // IP_RECVERR off again.
  std::array<char, 512> buf{};
  std::array<char, 512> control{};
  while (true) {
    iovec iov{buf.data(), buf.size()};
    msghdr m{};
    m.msg_iov = &iov;
    m.msg_iovlen = 1;
    m.msg_control = control.data();
    m.msg_controllen = control.size();
    if (::recvmsg(fd, &m, MSG_ERRQUEUE | MSG_DONTWAIT) < 0) break;
  }
  on = 0;
  EXPECT_EQ(::setsockopt(fd, IPPROTO_IP, IP_RECVERR, &on, sizeof(on)), 0);
  ::close(fd);
  // Received through again: datagrams are counted, the error is cleared, no further errors.
  const int sender = socket_from("127.0.0.1");
  ASSERT_GE(sender, 0);
  EXPECT_EQ(send_junk(sender, lidar_port_, 3), 3);
  ::close(sender);
  const bool recovered = diagnostics_->wait_until(
      [](const std::vector<Diagnostics>& v) {
        return !v.empty() && v.back().number(kInputs, "lidar_datagrams") == 3 &&
               v.back().value(kInputs, "lidar_receive_error").empty();
      },
      20s);
  EXPECT_TRUE(recovered) << last_diagnostics();
  EXPECT_EQ(diagnostics_->items().back().number(kInputs, "lidar_receive_errors"), 1);
  EXPECT_TRUE(alive()) << log();
  (void)stop_daemon();
  const std::string text = log();
  const std::string reported =
      "LiDAR UDP " + std::to_string(lidar_port_) + ": udp receiver: recvmmsg(): Connection refused";
  const auto first = text.find(reported);
  EXPECT_NE(first, std::string::npos) << text;
  EXPECT_EQ(text.find(reported, first + 1), std::string::npos) << "logged once\n" << text;
  EXPECT_NE(text.find("LiDAR UDP " + std::to_string(lidar_port_) + ": receiving again"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("LiDAR receive errors 1"), std::string::npos) << text;
}

// ---- (k) Every fault path at once, for ThreadSanitizer (tools/test runs this test in the daemon
// under TSan): a LiDAR outage, corrupted datagrams on both ports, an IMU outage (a reset), a
// subscriber leaving and SIGUSR1, while all four pipeline threads and DDS run. It asserts what
// holds at any speed: the daemon survives, exits 0 on SIGTERM with its summary (a TSan report
// ends it with exit code 66), and every pose it published reached the reader. The other tests
// check the numbers at Release speed.
TEST_F(DaemonFaults, EveryFaultPathRunsRaceFree) {
  start_daemon();
  if (HasFatalFailure()) return;
  auto leaving = odometry_log(domain_);
  ASSERT_TRUE(leaving->ok());
  std::mt19937 rng(11);
  std::uint64_t n = 0;
  bool signalled = false;
  replay(
      [&](const liod::drivers::io::UdpDatagram& d, StampNs t, std::vector<Outgoing>& out) {
        const bool lidar = d.destination_port == kRecordedLidarPort;
        if (lidar && t >= 3 * kNsPerS && t < 4 * kNsPerS) return;     // LiDAR outage
        if (!lidar && t >= 6 * kNsPerS && t < 6'700'000'000) return;  // IMU outage
        send_as_recorded(d, out);
        if (t >= 2 * kNsPerS && t < 8 * kNsPerS && ++n % 7 == 0) {
          out.push_back(
              {d.destination_port, corrupt(out.back().bytes, static_cast<int>(rng() % 5), rng)});
        }
      },
      [&](Sender& sender) {
        const auto deadline = std::chrono::steady_clock::now() + 60s;
        while (sender.progress_ns() < 5 * kNsPerS && std::chrono::steady_clock::now() < deadline) {
          std::this_thread::sleep_for(5ms);
        }
        leaving.reset();  // a reliable subscriber leaves mid-run
        signalled = ::kill(daemon_, SIGUSR1) == 0;
      });
  if (HasFatalFailure()) return;
  EXPECT_TRUE(signalled);
  const long long published = stop_daemon();
  const std::vector<Pose> received = odometry_->items();
  EXPECT_EQ(published, static_cast<long long>(received.size()));
  EXPECT_GE(received.size(), 10U);
  const auto v = diagnostics_->items();
  ASSERT_FALSE(v.empty());
  // The IMU outage went LiDAR-only and came back; the clock faults re-initialise or not.
  EXPECT_GE(v.back().number(kEstimator, "imu_fallbacks"), 1) << v.back().text();
  EXPECT_EQ(v.back().number(kEstimator, "imu_returns"),
            v.back().number(kEstimator, "imu_fallbacks"))
      << v.back().text();
  std::printf("every fault path: %zu poses received, %lld published, resets %lld, fallbacks %lld\n",
              received.size(), published, v.back().number(kEstimator, "resets"),
              v.back().number(kEstimator, "imu_fallbacks"));
}

}  // namespace
