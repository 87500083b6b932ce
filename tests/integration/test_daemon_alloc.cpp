// The daemon's hot path allocates nothing in steady state. The live pipeline runs in this
// process (the same liod_app library the `liod` binary runs) on a simulated Ouster recording
// replayed to its UDP ports at the recorded pace; every heap allocation is attributed to the
// pipeline thread that made it (liod/runtime/thread_role.hpp) and counted while the estimator
// tracks:
//  - LiDAR, IMU and estimator threads: operator new (every form) and malloc/calloc/realloc;
//  - publisher thread: operator new only. Cyclone DDS's own mallocs inside dds_write (the
//    serialised sample) are inside the DDS library, counted and printed, not asserted (as in
//    tests/unit/publish/test_dds_publisher_alloc.cpp);
//  - housekeeping (the 1 Hz STATUS line and diagnostics strings, log lines of rare events) is
//    marked by the pipeline and counted apart.
// Replaces the global allocation functions (tests/unit/runtime/alloc_counter.hpp), so it is its
// own executable; under a sanitizer nothing is replaced and the test skips.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "integration/process_helpers.hpp"
#include "integration/replay_helpers.hpp"
#include "liod/config/config.hpp"
#include "liod/runtime/thread_role.hpp"
#include "pipeline.hpp"
#include "unit/runtime/alloc_counter.hpp"

namespace {

using liod::runtime::ThreadRole;
using liod::test_support::AllocKind;

/// Per ThreadRole: hot-path operator new, hot-path malloc family, housekeeping (either).
std::array<std::atomic<std::size_t>, liod::runtime::kThreadRoles> g_new{};
std::array<std::atomic<std::size_t>, liod::runtime::kThreadRoles> g_malloc{};
std::array<std::atomic<std::size_t>, liod::runtime::kThreadRoles> g_housekeeping{};

void attribute(AllocKind kind) {
  const auto role = static_cast<std::size_t>(liod::runtime::thread_role());
  if (liod::runtime::in_housekeeping()) {
    g_housekeeping[role].fetch_add(1, std::memory_order_relaxed);
  } else {
    (kind == AllocKind::kNew ? g_new : g_malloc)[role].fetch_add(1, std::memory_order_relaxed);
  }
}

}  // namespace

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using liod::test_support::free_udp_port;
using liod::test_support::slurp;

/// Waits (polling the pipeline's counters, which is what the condition is) until `done` or the
/// deadline; true when done.
template <typename Done>
bool wait_until(Done&& done, std::chrono::seconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(5ms);
  }
  return true;
}

TEST(DaemonAlloc, SteadyStateHotPathMakesNoAllocation) {
  if (!liod::test_support::kAllocCountingEnabled) {
    GTEST_SKIP() << "allocation functions are not replaced under a sanitizer";
  }
  const fs::path dir =
      fs::temp_directory_path() / ("liod_daemon_alloc_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path rec = dir / "rec";
  ASSERT_EQ(
      std::system((std::string(LIOD_SIM_BIN) + " --out " + rec.string() +
                   " --scene street --duration 14 --rest 2 --seed 5 --wire ouster --quiet > " +
                   (dir / "sim.log").string() + " 2>&1")
                      .c_str()),
      0)
      << slurp(dir / "sim.log");

  const std::uint16_t lidar_port = free_udp_port();
  const std::uint16_t imu_port = free_udp_port();
  ::setenv("CYCLONEDDS_URI",
           "file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml", 1);
  const std::vector<std::string> sets = {
      "lidar.metadata=" + (rec / "ouster_metadata.json").string(),
      "lidar.port=" + std::to_string(lidar_port), "lidar.imu_port=" + std::to_string(imu_port),
      "publish.domain_id=" + std::to_string(20 + ::getpid() % 20), "publish.cloud=true",
      // The body-frame cloud, and the path at its largest (20 poses) before the count starts.
      "publish.cloud_body=true", "publish.path=true", "publish.path_max_poses=20"};
  auto cfg = liod::config::load_config_file(LIOD_SOURCE_DIR "/config/ouster.yaml", sets);
  ASSERT_TRUE(cfg) << cfg.error().to_string();

  std::atomic<int> log_errors{0};
  liod::app::PipelineHooks hooks;
  hooks.log = [&](liod::app::LogLevel level, const std::string& text) {
    if (level <= liod::app::LogLevel::kError) {
      log_errors.fetch_add(1);
      std::fprintf(stderr, "liod: %s\n", text.c_str());
    }
  };
  hooks.notify = [](const std::string&) {};
  auto pipeline = liod::app::Pipeline::create(*cfg, hooks);
  ASSERT_TRUE(pipeline) << pipeline.error();
  ASSERT_TRUE((*pipeline)->start());

  using liod::test_support::replay_recorded_port;
  std::thread lidar_thread(replay_recorded_port, rec / "ouster.pcap", 7502, lidar_port);
  std::thread imu_thread(replay_recorded_port, rec / "ouster.pcap", 7503, imu_port);

  // Warm-up: the 2 s rest (initialisation) and 4 s of driving, so that buffers reached their
  // steady sizes; then count over the next 5 s of driving (about 50 scans, 500 IMU samples).
  auto scans = [&] { return (*pipeline)->snapshot().scans_processed; };
  ASSERT_TRUE(wait_until([&] { return scans() >= 60; }, 60s)) << scans();
  // The pipeline's threads carry their roles (and names): the attribution below relies on it.
  std::vector<std::string> thread_names;
  for (const auto& task : fs::directory_iterator("/proc/self/task")) {
    std::string comm = slurp(task.path() / "comm");
    if (!comm.empty() && comm.back() == '\n') comm.pop_back();
    thread_names.push_back(comm);
  }
  for (const char* n : {"liod-lidar", "liod-imu", "liod-estimator", "liod-publish"}) {
    EXPECT_NE(std::find(thread_names.begin(), thread_names.end(), n), thread_names.end())
        << n << " not running";
  }
  const liod::app::PipelineSnapshot before = (*pipeline)->snapshot();
  liod::test_support::set_alloc_observer(&attribute);
  liod::test_support::AllocCountScope counting;
  const bool counted = wait_until([&] { return scans() >= before.scans_processed + 50; }, 60s);
  const liod::test_support::AllocCounts total = counting.stop();
  liod::test_support::set_alloc_observer(nullptr);
  const liod::app::PipelineSnapshot after = (*pipeline)->snapshot();
  lidar_thread.join();
  imu_thread.join();
  (*pipeline)->stop();
  ASSERT_TRUE(counted);

  const std::uint64_t scans_counted = after.scans_processed - before.scans_processed;
  const std::uint64_t imu_counted = after.imu_samples - before.imu_samples;
  const std::uint64_t published = after.odometry_published - before.odometry_published;
  const std::uint64_t fast = after.imu_rate_published - before.imu_rate_published;
  const std::uint64_t clouds = after.clouds_published - before.clouds_published;
  const char* names[] = {"other", "lidar", "imu", "estimator", "publisher"};
  for (int r = 0; r < liod::runtime::kThreadRoles; ++r) {
    std::printf("%-9s new %zu, malloc %zu, housekeeping %zu\n", names[r], g_new[r].load(),
                g_malloc[r].load(), g_housekeeping[r].load());
  }
  std::printf("all threads: %zu allocations\n", total.allocations);
  std::printf(
      "counted over %lu scans, %lu IMU samples, %lu odometry, %lu IMU-rate poses, %lu "
      "clouds published\n",
      static_cast<unsigned long>(scans_counted), static_cast<unsigned long>(imu_counted),
      static_cast<unsigned long>(published), static_cast<unsigned long>(fast),
      static_cast<unsigned long>(clouds));
  // The window saw the hot path at work on every thread.
  EXPECT_GE(scans_counted, 50U);
  EXPECT_GT(imu_counted, 5 * scans_counted);
  EXPECT_GT(published, 40U);
  EXPECT_GT(fast, 5 * published);
  EXPECT_GT(clouds, 20U);
  EXPECT_EQ(after.status_counts[0] - before.status_counts[0], 0U) << "still initialising";
  EXPECT_EQ(log_errors.load(), 0);
  for (const ThreadRole role : {ThreadRole::kLidar, ThreadRole::kImu, ThreadRole::kEstimator}) {
    const auto r = static_cast<std::size_t>(role);
    EXPECT_EQ(g_new[r].load(), 0U) << names[r] << " thread: operator new on the hot path";
    EXPECT_EQ(g_malloc[r].load(), 0U) << names[r] << " thread: malloc on the hot path";
  }
  const auto pub = static_cast<std::size_t>(ThreadRole::kPublisher);
  EXPECT_EQ(g_new[pub].load(), 0U) << "publisher thread: operator new on the hot path";
  fs::remove_all(dir);
}

}  // namespace
