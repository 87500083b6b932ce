/// @file test_livox_alloc.cpp
/// No allocation per packet: decode_points into a vector with capacity, and the sweep assembler
/// once its buffers have grown. This executable replaces the global operator new (plain and
/// array) to count calls while g_counting is set; under a sanitizer (its own allocator) the
/// tests skip.

#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "liod/drivers/livox/livox.hpp"

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define LIOD_LIVOX_ALLOC_COUNTING 0
#else
#define LIOD_LIVOX_ALLOC_COUNTING 1
#endif

namespace {
std::atomic<bool> g_counting{false};
std::atomic<std::size_t> g_allocations{0};
}  // namespace

#if LIOD_LIVOX_ALLOC_COUNTING
void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1);
  if (void* p = std::malloc(size == 0 ? 1 : size)) return p;
  throw std::bad_alloc();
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

namespace liod::drivers::livox {
namespace {

/// `seconds` of Mid-360 packets with ~3 % empty records.
std::vector<std::vector<std::uint8_t>> make_packets(int seconds) {
  std::vector<std::vector<std::uint8_t>> packets;
  PointEncoderConfig config;
  auto enc = PointEncoder::create(
      config, [&](Bytes b, StampNs) { packets.emplace_back(b.begin(), b.end()); });
  EXPECT_TRUE(enc.has_value());
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  const StampNs t0 = 1'700'000'000'000'000'000LL;
  for (std::int64_t n = 0; n < seconds * 200'000LL; ++n) {
    if (u(rng) < 0.03F) continue;
    LidarPoint p;
    p.x = 1.0F + u(rng);
    p.y = u(rng);
    enc->push(p, t0 + n * kMid360PointPeriodNs);
  }
  enc->flush();
  return packets;
}

TEST(LivoxAlloc, DecodeAndAssemblyDoNotAllocatePerPacket) {
  if (!LIOD_LIVOX_ALLOC_COUNTING) GTEST_SKIP() << "sanitizer build: allocator not replaced";
  const auto packets = make_packets(3);
  ASSERT_GT(packets.size(), 1000U);

  std::vector<Point> out;
  out.reserve(kMid360PointsPerPacket);
  DecoderConfig dc;
  dc.crc = CrcPolicy::kEnforce;
  g_allocations = 0;
  g_counting = true;
  std::size_t ok = 0;
  for (const auto& p : packets) {
    out.clear();
    if (decode_points(p, dc, out) == PacketStatus::kOk) ++ok;
  }
  g_counting = false;
  EXPECT_EQ(ok, packets.size());
  EXPECT_EQ(g_allocations.load(), 0U);

  ScanAssembler assembler;
  LidarScan scan;
  const std::size_t warm_up = packets.size() / 3;  // one second: ten sweeps
  std::size_t sweeps = 0;
  for (std::size_t i = 0; i < packets.size(); ++i) {
    if (i == warm_up) {
      g_allocations = 0;
      g_counting = true;
    }
    if (assembler.push(packets[i], 0)) {
      assembler.take_sweep(scan);
      if (i >= warm_up) ++sweeps;
    }
  }
  g_counting = false;
  EXPECT_EQ(g_allocations.load(), 0U);
  EXPECT_GE(sweeps, 19U);
  EXPECT_GT(scan.points.size(), 19'000U);
}

}  // namespace
}  // namespace liod::drivers::livox
