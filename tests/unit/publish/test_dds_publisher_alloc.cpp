// Steady-state heap use of DdsPublisher: after the first message of each kind, publishing makes
// no C++ allocation (operator new, every form). Cyclone's own mallocs on the publishing thread
// (the serialised sample of each write) are counted and printed, not asserted: they are inside
// the DDS library. Replaces the global allocation functions, so it is its own executable
// (domain 73); under a sanitizer nothing is replaced and the test skips.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <vector>

#include "liod/publish/dds_publisher.hpp"
#include "nav_msgs.h"
#include "unit/publish/cyclone_reader.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LIOD_ALLOC_COUNTING 0
#elif defined(__GLIBC__)
#define LIOD_ALLOC_COUNTING 1
#else
#define LIOD_ALLOC_COUNTING 0
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::size_t> g_new_calls{0};      ///< operator new, every thread
thread_local std::size_t t_malloc_calls = 0;  ///< malloc/calloc/realloc on this thread
}  // namespace

#if LIOD_ALLOC_COUNTING
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t n, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t alignment, std::size_t size);
void __libc_free(void* p);

void* malloc(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) ++t_malloc_calls;
  return __libc_malloc(size);
}
void* calloc(std::size_t n, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) ++t_malloc_calls;
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) ++t_malloc_calls;
  return __libc_realloc(p, size);
}
void free(void* p) {
  __libc_free(p);
}
}

namespace {
void* counted_new(std::size_t size, std::size_t alignment) {
  if (g_counting.load(std::memory_order_relaxed)) g_new_calls.fetch_add(1);
  void* p = alignment > alignof(std::max_align_t) ? __libc_memalign(alignment, size == 0 ? 1 : size)
                                                  : __libc_malloc(size == 0 ? 1 : size);
  return p;
}
}  // namespace

void* operator new(std::size_t size) {
  if (void* p = counted_new(size, 0)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (void* p = counted_new(size, 0)) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  return counted_new(size, 0);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  return counted_new(size, 0);
}
void* operator new(std::size_t size, std::align_val_t al) {
  if (void* p = counted_new(size, static_cast<std::size_t>(al))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size, std::align_val_t al) {
  if (void* p = counted_new(size, static_cast<std::size_t>(al))) return p;
  throw std::bad_alloc();
}
void* operator new(std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return counted_new(size, static_cast<std::size_t>(al));
}
void* operator new[](std::size_t size, std::align_val_t al, const std::nothrow_t&) noexcept {
  return counted_new(size, static_cast<std::size_t>(al));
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
#endif

namespace liod::publish {
namespace {

using namespace std::chrono_literals;

constexpr std::uint32_t kDomain = 73;

TEST(DdsPublisherAlloc, SteadyStatePublishingMakesNoCppAllocation) {
#if !LIOD_ALLOC_COUNTING
  GTEST_SKIP() << "allocation functions are not replaced under a sanitizer";
#endif
  testing::use_loopback_config();
  PublisherConfig c;
  c.domain_id = kDomain;
  c.publish_cloud = true;
  c.publish_cloud_body = true;
  c.publish_path = true;
  c.path_max_poses = 20;  // reached in the first rounds: the path then slides in its storage
  c.qos_depth = 100;
  auto pub = DdsPublisher::create(c);
  ASSERT_TRUE(pub.has_value()) << pub.error();
  testing::CycloneReader<nav_msgs_msg_dds__Odometry_> reader(
      kDomain, &nav_msgs_msg_dds__Odometry__desc, "rt/liod/odometry");
  ASSERT_TRUE(pub->wait_for_subscribers(Stream::kOdometry, 1, 5s));

  const std::vector<Eigen::Vector3f> points(500, Eigen::Vector3f(1.0f, 2.0f, 3.0f));
  std::vector<DiagnosticEntry> entries(3);
  for (auto& e : entries) {
    e = {DiagnosticEntry::Level::kOk, "name", "message", "hw", {{"k", "v"}, {"k2", "v2"}}};
  }
  OdometryMessage m;
  m.stamp_ns = 10;
  PathHistory path(static_cast<std::size_t>(c.path_max_poses), 0.0);
  const auto publish_all = [&] {
    m.p_odom_base_m.x() += 0.5;
    path.add({m.stamp_ns, m.q_odom_base, m.p_odom_base_m});
    bool ok = pub->publish_odometry(m).has_value();
    ok = pub->publish_imu_rate_odometry(m).has_value() && ok;
    ok = pub->publish_tf(m).has_value() && ok;
    ok = pub->publish_cloud(m.stamp_ns, points).has_value() && ok;
    ok = pub->publish_cloud_body(m.stamp_ns, points).has_value() && ok;
    ok = pub->publish_path(m.stamp_ns, path.poses()).has_value() && ok;
    ok = pub->publish_diagnostics(m.stamp_ns, entries).has_value() && ok;
    return ok;
  };
  ASSERT_TRUE(publish_all());  // first round: the cloud and diagnostics buffers grow

  constexpr int kRounds = 50;
  bool ok = true;
  g_new_calls = 0;
  t_malloc_calls = 0;
  g_counting = true;
  for (int i = 0; i < kRounds; ++i) {
    m.stamp_ns += 1000;
    ok = publish_all() && ok;
  }
  g_counting = false;
  EXPECT_TRUE(ok);
  EXPECT_EQ(g_new_calls.load(), 0u);
  std::printf("Cyclone mallocs on the publishing thread: %.1f per write (%zu over %d writes)\n",
              static_cast<double>(t_malloc_calls) / (7.0 * kRounds), t_malloc_calls, 7 * kRounds);

  int received = 0;
  while (received < kRounds + 1 &&
         reader.take([](const nav_msgs_msg_dds__Odometry_&) { return 1; }, 5s)) {
    ++received;
  }
  EXPECT_EQ(received, kRounds + 1);  // the counted writes were delivered
}

}  // namespace
}  // namespace liod::publish
