// Steady-state allocation test of the whole estimator: after warm-up, Odometry::process() must
// not touch the heap (the daemon's estimator thread runs at the sensor rate for days).
//
// This executable replaces the global operator new/delete (every form: plain, array, aligned,
// nothrow) and, with glibc, malloc/calloc/realloc/free as well (Eigen's dynamic matrices call
// std::malloc directly, not operator new). Each counts its calls while g_counting is set, on
// every thread (the map's background rebuild thread included) and separately on the thread that
// calls process(). Under a sanitizer (which brings its own allocator) nothing is replaced and
// the test skips.
//
// Diagnosis: LIOD_ALLOC_BACKTRACE=1 prints a backtrace of every counted allocation to stderr
// (backtrace_symbols_fd, which does not allocate); resolve the addresses with addr2line.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <expected>
#include <new>
#include <string>
#include <thread>
#include <vector>

#include "liod/core/odometry.hpp"
#include "liod/core/scan_imu_sync.hpp"
#include "liod/sim/simulation.hpp"
#include "sim_bundles.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LIOD_ALLOC_COUNTING 0
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define LIOD_ALLOC_COUNTING 0
#endif
#endif
#ifndef LIOD_ALLOC_COUNTING
#if defined(__GLIBC__) || defined(__linux__)
#define LIOD_ALLOC_COUNTING 1
#else
#define LIOD_ALLOC_COUNTING 0
#endif
#endif

#if LIOD_ALLOC_COUNTING
#include <execinfo.h>
#include <unistd.h>

extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);
}
#endif

namespace {

std::atomic<bool> g_counting{false};
std::atomic<std::size_t> g_new_calls{0};     ///< operator new (all forms), every thread
std::atomic<std::size_t> g_malloc_calls{0};  ///< malloc/calloc/realloc, every thread
thread_local std::size_t t_calls = 0;        ///< both kinds, this thread only
thread_local bool t_in_hook = false;         ///< no recursion from the backtrace printer
bool g_backtrace = false;

#if LIOD_ALLOC_COUNTING
void note(std::atomic<std::size_t>& counter) {
  if (!g_counting.load(std::memory_order_relaxed) || t_in_hook) return;
  counter.fetch_add(1, std::memory_order_relaxed);
  ++t_calls;
  if (g_backtrace) {
    t_in_hook = true;
    void* frames[32];
    const int n = ::backtrace(frames, 32);
    static const char kHeader[] = "---- counted allocation\n";
    (void)::write(STDERR_FILENO, kHeader, sizeof(kHeader) - 1);
    ::backtrace_symbols_fd(frames, n, STDERR_FILENO);
    t_in_hook = false;
  }
}

void* new_impl(std::size_t size) {
  note(g_new_calls);
  void* p = __libc_malloc(size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}

void* new_aligned_impl(std::size_t size, std::align_val_t al) {
  note(g_new_calls);
  void* p = __libc_memalign(static_cast<std::size_t>(al), size == 0 ? 1 : size);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
#endif

}  // namespace

#if LIOD_ALLOC_COUNTING
// glibc's documented way to replace malloc: define malloc, free, calloc and realloc (the other
// allocation functions of glibc then still work on the same heap).
extern "C" {
void* malloc(std::size_t size) {
  note(g_malloc_calls);
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  note(g_malloc_calls);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  note(g_malloc_calls);
  return __libc_realloc(p, size);
}
void free(void* p) {
  __libc_free(p);
}
}

void* operator new(std::size_t size) {
  return new_impl(size);
}
void* operator new[](std::size_t size) {
  return new_impl(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return new_impl(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  try {
    return new_impl(size);
  } catch (...) {
    return nullptr;
  }
}
void* operator new(std::size_t size, std::align_val_t al) {
  return new_aligned_impl(size, al);
}
void* operator new[](std::size_t size, std::align_val_t al) {
  return new_aligned_impl(size, al);
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return new_aligned_impl(size, al);
  } catch (...) {
    return nullptr;
  }
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  try {
    return new_aligned_impl(size, al);
  } catch (...) {
    return nullptr;
  }
}
void operator delete(void* p) noexcept {
  __libc_free(p);
}
void operator delete[](void* p) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  __libc_free(p);
}
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept {
  __libc_free(p);
}
#endif

namespace liod {
namespace {

/// Simulated bundles, prepared before any counting (as liod-replay feeds the synchronizer).
std::expected<std::vector<ScanBundle>, std::string> simulate_bundles(
    const sim::SimulationConfig& config) {
  auto sim_or = sim::Simulation::create(config);
  if (!sim_or) return std::unexpected(sim_or.error());
  return test_support::simulate_bundles(*sim_or, /*flush_tail=*/false).bundles;
}

/// Allocations during the process() calls of one sequence after warm-up.
struct AllocCounts {
  std::size_t scans = 0;
  std::size_t new_calls = 0;
  std::size_t malloc_calls = 0;
  std::size_t calling_thread = 0;
  std::size_t scans_with_allocations = 0;
  std::size_t tracked = 0;
  std::string per_scan;  ///< allocation count of each counted scan, for the failure message
};

/// Warm-up: the first kWarmupScans scans after the map was seeded.
constexpr std::size_t kWarmupScans = 20;

/// Counts the allocations of process() on the scans after the warm-up. With `replay`, the whole
/// sequence is first processed once and the estimator reset() (which keeps every buffer's
/// capacity), so the counted pass repeats scans whose buffer sizes were all seen before: any
/// allocation left is one made per scan, not a buffer growing to a new high-water mark.
AllocCounts count_steady_state(const std::vector<ScanBundle>& bundles, const OdometryConfig& config,
                               bool replay) {
  AllocCounts c;
  auto odo = Odometry::create(config);
  EXPECT_TRUE(odo.has_value());
  if (!odo) return c;
  if (replay) {
    for (const ScanBundle& b : bundles) (void)odo->process(b);
    odo->reset();
  }
  std::size_t k = 0;
  std::size_t after_map = 0;
  for (; k < bundles.size() && after_map < kWarmupScans; ++k) {
    const OdometryResult r = odo->process(bundles[k]);
    if (after_map > 0 || r.health.status == OdometryStatus::kMapInitialized) ++after_map;
  }
  for (; k < bundles.size(); ++k) {
    const std::size_t new0 = g_new_calls.load();
    const std::size_t malloc0 = g_malloc_calls.load();
    t_calls = 0;
    g_counting.store(true);
    const OdometryResult r = odo->process(bundles[k]);
    g_counting.store(false);
    const std::size_t dn = g_new_calls.load() - new0;
    const std::size_t dm = g_malloc_calls.load() - malloc0;
    c.new_calls += dn;
    c.malloc_calls += dm;
    c.calling_thread += t_calls;
    if (dn + dm > 0) ++c.scans_with_allocations;
    if (r.health.status == OdometryStatus::kTracking ||
        r.health.status == OdometryStatus::kDegenerate) {
      ++c.tracked;
    }
    ++c.scans;
    c.per_scan += std::to_string(dn + dm) + " ";
  }
  return c;
}

sim::SimulationConfig sequence(sim::SceneKind scene, sim::MotionKind motion, std::uint64_t seed) {
  sim::SimulationConfig c;
  c.seed = seed;
  c.scene = scene;
  c.motion.kind = motion;
  c.motion.seed = seed;
  c.motion.duration_s = 4.0;  // 2 s rest + 4 s: ~60 scans, 20 of warm-up, ~30 counted
  c.rest_s = 2.0;
  c.lidar = "VLP-16";  // cheap to simulate; the pipeline's buffers do not depend on the model
  c.noise.dropout_probability = 0.005;
  c.T_imu_lidar.translation() = Eigen::Vector3d(0.0, 0.0, 0.1);
  c.imu.gyro_bias_initial = Eigen::Vector3d(0.0015, -0.002, 0.001);
  c.imu.accel_bias_initial = Eigen::Vector3d(0.03, -0.02, 0.04);
  return c;
}

OdometryConfig odometry_config() {
  OdometryConfig c;
  c.extrinsic.extrinsic_T = Eigen::Vector3d(0.0, 0.0, 0.1);
  return c;
}

/// Simulates the sequence and counts; prints the figures.
AllocCounts measure(const sim::SimulationConfig& sim_config, const char* name, bool replay) {
  const char* env = std::getenv("LIOD_ALLOC_BACKTRACE");
  g_backtrace = env != nullptr && env[0] == '1';
  if (g_backtrace) {  // backtrace() loads libgcc on first use, which allocates: do it now
    void* frames[4];
    (void)::backtrace(frames, 4);
  }
  auto bundles = simulate_bundles(sim_config);
  EXPECT_TRUE(bundles.has_value()) << bundles.error();
  if (!bundles) return {};
  const AllocCounts c = count_steady_state(*bundles, odometry_config(), replay);
  std::printf(
      "%s%s: %zu counted scans (%zu updated): %zu operator new, %zu malloc calls (%zu on "
      "the calling thread), %zu scans allocated\nper scan: %s\n",
      name, replay ? " (replayed after reset)" : "", c.scans, c.tracked, c.new_calls,
      c.malloc_calls, c.calling_thread, c.scans_with_allocations, c.per_scan.c_str());
  // The counted scans must have run the whole pipeline, or zero would prove nothing.
  EXPECT_GE(c.scans, 20U);
  EXPECT_EQ(c.tracked, c.scans);
  return c;
}

// The counter itself works: allocations inside the window are seen (else a broken replacement
// would pass the tests below trivially).
TEST(OdometryAlloc, CounterSeesAllocations) {
  if (!LIOD_ALLOC_COUNTING) GTEST_SKIP() << "allocation counting is off under sanitizers";
  const std::size_t new0 = g_new_calls.load();
  const std::size_t malloc0 = g_malloc_calls.load();
  g_counting.store(true);
  std::vector<int>* v = new std::vector<int>(100);
  void* volatile m = std::malloc(64);
  g_counting.store(false);
  std::free(m);
  delete v;
  EXPECT_EQ(g_new_calls.load() - new0, 2U);
  EXPECT_EQ(g_malloc_calls.load() - malloc0, 1U);
}

// Every buffer has reached its high-water mark (the sequence was processed once before): no
// scan may allocate. A bounded room (the map saturates) and a street drive (the map grows; the
// ikd-Tree's node pool keeps its chunks across reset()).
TEST(OdometryAlloc, NoAllocationPerScanOnceBuffersAreWarmRoom) {
  if (!LIOD_ALLOC_COUNTING) GTEST_SKIP() << "allocation counting is off under sanitizers";
  const AllocCounts c =
      measure(sequence(sim::SceneKind::kRoom, sim::MotionKind::kHandheld, 21), "room", true);
  EXPECT_EQ(c.new_calls, 0U) << "per scan: " << c.per_scan;
  EXPECT_EQ(c.malloc_calls, 0U) << "per scan: " << c.per_scan;
}

TEST(OdometryAlloc, NoAllocationPerScanOnceBuffersAreWarmStreet) {
  if (!LIOD_ALLOC_COUNTING) GTEST_SKIP() << "allocation counting is off under sanitizers";
  const AllocCounts c =
      measure(sequence(sim::SceneKind::kStreet, sim::MotionKind::kDrive, 22), "street", true);
  EXPECT_EQ(c.new_calls, 0U) << "per scan: " << c.per_scan;
  EXPECT_EQ(c.malloc_calls, 0U) << "per scan: " << c.per_scan;
}

// The first pass after a 20-scan warm-up, as the daemon runs: scratch buffers grow to twice the
// next power of two of a new high-water mark, and the map's node pool and rebuild buffers are
// reserved from the configuration (Odometry::create), so no scan allocates although the map
// reaches a new maximum size on most of them.
TEST(OdometryAlloc, NoAllocationPerScanAfterWarmUpFirstPass) {
  if (!LIOD_ALLOC_COUNTING) GTEST_SKIP() << "allocation counting is off under sanitizers";
  const AllocCounts room =
      measure(sequence(sim::SceneKind::kRoom, sim::MotionKind::kHandheld, 21), "room", false);
  const AllocCounts street =
      measure(sequence(sim::SceneKind::kStreet, sim::MotionKind::kDrive, 22), "street", false);
  EXPECT_EQ(room.new_calls + room.malloc_calls, 0U) << "room per scan: " << room.per_scan;
  EXPECT_EQ(street.new_calls + street.malloc_calls, 0U) << "street per scan: " << street.per_scan;
}

}  // namespace
}  // namespace liod
