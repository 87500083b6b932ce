// liod-echo as a user runs it: a separate process subscribes over the loopback network while this
// test publishes with DdsPublisher; the TUM file it writes must hold exactly the published poses.
// Domain 72 is this executable's own.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "liod/dataset/trajectory_io.hpp"
#include "liod/publish/dds_publisher.hpp"
#include "unit/publish/cyclone_reader.hpp"

extern char** environ;

namespace liod::publish {
namespace {

using namespace std::chrono_literals;

constexpr std::uint32_t kDomain = 72;

/// A child process running liod-echo with stdout/stderr redirected to files.
class EchoProcess {
 public:
  EchoProcess(std::vector<std::string> args, const std::filesystem::path& log) {
    args.insert(args.begin(), LIOD_ECHO_BIN);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                     O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    spawned_ = posix_spawn(&pid_, LIOD_ECHO_BIN, &actions, nullptr, argv.data(), environ) == 0;
    posix_spawn_file_actions_destroy(&actions);
  }
  EchoProcess(const EchoProcess&) = delete;
  EchoProcess& operator=(const EchoProcess&) = delete;
  ~EchoProcess() {
    if (spawned_ && !waited_) {
      kill(pid_, SIGKILL);
      wait();
    }
  }
  bool spawned() const { return spawned_; }
  void signal(int sig) const { kill(pid_, sig); }
  /// Exit status, or -1 when it did not exit normally.
  int wait() {
    int status = 0;
    waited_ = true;
    if (waitpid(pid_, &status, 0) != pid_) return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  pid_t pid_ = 0;
  bool spawned_ = false;
  bool waited_ = false;
};

std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class LiodEchoTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { testing::use_loopback_config(); }
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("liod_echo_test_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(LiodEchoTest, RecordsEveryPublishedPoseAsTum) {
  constexpr int kSamples = 25;
  PublisherConfig c;
  c.domain_id = kDomain;
  c.qos_depth = 2 * kSamples;  // the reliable history holds every unacknowledged sample
  c.odometry_topic = "/echo_test/odometry";
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();

  const auto tum = dir_ / "out.tum";
  const auto log = dir_ / "echo.log";
  EchoProcess echo({"--topic", "/echo_test/odometry", "--domain", std::to_string(kDomain),
                    "--count", std::to_string(kSamples), "--timeout", "30", "--tum", tum.string()},
                   log);
  ASSERT_TRUE(echo.spawned());
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 20s)) << read_file(log);

  std::vector<OdometryMessage> sent;
  for (int i = 0; i < kSamples; ++i) {
    OdometryMessage m;
    m.stamp_ns = StampNs{1'700'000'000} * kNsPerSecond + i * 100'000'000LL + 17;
    m.p_odom_base_m = Eigen::Vector3d(0.1 * i, -0.05 * i * i, 1.0 + 1e-3 * i);
    m.q_odom_base = Eigen::Quaterniond(Eigen::AngleAxisd(0.1 * i, Eigen::Vector3d::UnitZ()) *
                                       Eigen::AngleAxisd(0.02, Eigen::Vector3d::UnitX()));
    ASSERT_TRUE(pub->publish_odometry(m).has_value());
    sent.push_back(m);
  }
  EXPECT_TRUE(pub->flush(10s));
  ASSERT_EQ(echo.wait(), 0) << read_file(log);
  // The printed line of sample 5: stamp, position, yaw 0.5 rad, frames.
  const std::string printed = read_file(log);
  EXPECT_NE(printed.find("1700000000.500000017  x 0.500  y -1.250  z "), std::string::npos)
      << printed;
  EXPECT_NE(printed.find("yaw 28.65 deg  (odom -> base_link)"), std::string::npos) << printed;

  dataset::TrajectoryReadOptions options;
  options.duplicate_stamps = dataset::DuplicateStamps::kReject;
  const auto got = dataset::read_tum(tum, options);
  ASSERT_TRUE(got.has_value()) << got.error();
  ASSERT_EQ(got->size(), sent.size());
  for (std::size_t i = 0; i < sent.size(); ++i) {
    EXPECT_EQ((*got)[i].stamp_ns, sent[i].stamp_ns) << i;
    EXPECT_LT(((*got)[i].p - sent[i].p_odom_base_m).norm(), 2e-9) << i;
    EXPECT_LT((*got)[i].q.angularDistance(sent[i].q_odom_base), 2e-8) << i;
  }
}

TEST_F(LiodEchoTest, StalledOrKilledSubscriberNeverBlocksThePublisher) {
  // The subscriber stops (SIGSTOP) while 2000 poses are written, resumes and gets the latest pose;
  // then it is killed and a new one subscribes. Every write succeeds without blocking (a blocked
  // reliable write would take the 100 ms max_blocking_time each).
  PublisherConfig c;
  c.domain_id = kDomain;
  c.odometry_topic = "/echo_test/stall";
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  const auto tum = dir_ / "stall.tum";
  const auto log = dir_ / "echo.log";
  OdometryMessage m;
  m.stamp_ns = kNsPerSecond;
  {
    EchoProcess echo({"--topic", "/echo_test/stall", "--domain", std::to_string(kDomain),
                      "--timeout", "60", "--quiet", "--tum", tum.string()},
                     log);
    ASSERT_TRUE(echo.spawned());
    ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 20s)) << read_file(log);
    ASSERT_TRUE(pub->publish_odometry(m).has_value());
    ASSERT_TRUE(pub->flush(10s));  // acknowledged: the subscriber is up
    echo.signal(SIGSTOP);
    const auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < 2000; ++i) {
      m.stamp_ns += 1'000'000;
      ASSERT_TRUE(pub->publish_odometry(m).has_value()) << i;
    }
    const double burst_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(burst_s, 2.0) << "writes blocked on the stopped subscriber";
    echo.signal(SIGCONT);
    EXPECT_TRUE(pub->flush(10s)) << "the resumed subscriber did not acknowledge";
    echo.signal(SIGINT);  // without --count, an interrupt is a normal end
    EXPECT_EQ(echo.wait(), 0) << read_file(log);
  }
  const auto got = dataset::read_tum(tum);
  ASSERT_TRUE(got.has_value()) << got.error();
  ASSERT_FALSE(got->empty());
  EXPECT_EQ(got->back().stamp_ns, m.stamp_ns);  // the latest pose reached it

  EchoProcess dead({"--topic", "/echo_test/stall", "--domain", std::to_string(kDomain), "--timeout",
                    "60", "--quiet"},
                   log);
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 20s));
  dead.signal(SIGKILL);
  EXPECT_EQ(dead.wait(), -1);
  const auto t1 = std::chrono::steady_clock::now();
  for (int i = 0; i < 100; ++i) {
    m.stamp_ns += 1'000'000;
    ASSERT_TRUE(pub->publish_odometry(m).has_value()) << i;
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count(), 1.0);
  // The killed reader counts as matched until its lease expires (10 s by default): wait for one
  // more than are matched now.
  const std::size_t matched_before = pub->matched_subscribers(Stream::kOdometry);
  const auto tum2 = dir_ / "again.tum";
  EchoProcess again({"--topic", "/echo_test/stall", "--domain", std::to_string(kDomain), "--count",
                     "1", "--timeout", "30", "--quiet", "--tum", tum2.string()},
                    log);
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, matched_before + 1, 20s))
      << read_file(log);
  m.stamp_ns += 1'000'000;
  ASSERT_TRUE(pub->publish_odometry(m).has_value());
  EXPECT_EQ(again.wait(), 0) << read_file(log);
  const auto got2 = dataset::read_tum(tum2);
  ASSERT_TRUE(got2.has_value()) << got2.error();
  ASSERT_EQ(got2->size(), 1u);
  EXPECT_EQ(got2->front().stamp_ns, m.stamp_ns);
}

TEST_F(LiodEchoTest, TimeoutBeforeCountIsAnErrorWithAMessage) {
  const auto log = dir_ / "echo.log";
  EchoProcess echo({"--topic", "/echo_test/nobody", "--domain", std::to_string(kDomain), "--count",
                    "3", "--timeout", "0.3"},
                   log);
  ASSERT_TRUE(echo.spawned());
  EXPECT_EQ(echo.wait(), 1);
  const std::string out = read_file(log);
  EXPECT_NE(out.find("timeout"), std::string::npos) << out;
  EXPECT_NE(out.find("received 0 of 3"), std::string::npos) << out;
  EXPECT_NE(out.find("rt/echo_test/nobody"), std::string::npos) << out;
}

TEST_F(LiodEchoTest, BadArgumentsExitWithUsageError) {
  const auto log = dir_ / "echo.log";
  EchoProcess bad_domain({"--domain", "999"}, log);
  ASSERT_TRUE(bad_domain.spawned());
  EXPECT_EQ(bad_domain.wait(), 2);
  EXPECT_NE(read_file(log).find("--domain 999"), std::string::npos) << read_file(log);
  EchoProcess bad_topic({"--topic", "/a//b"}, log);
  EXPECT_EQ(bad_topic.wait(), 2);
  EXPECT_NE(read_file(log).find("/a//b"), std::string::npos) << read_file(log);
}

}  // namespace
}  // namespace liod::publish
