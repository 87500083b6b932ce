/// @file bench_livox.cpp
/// Livox Mid-360 packet throughput: CRC-32, decoding one 96-point packet, assembling a second of
/// packets into sweeps, and encoding points into packets. Items are points (records for CRC).

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "liod/drivers/livox/livox.hpp"

namespace {

using liod::LidarPoint;
using liod::LidarScan;
using liod::StampNs;
namespace livox = liod::drivers::livox;

constexpr StampNs kStart = 1'700'000'000'000'000'000LL;
constexpr std::int64_t kPointsPerSecond = 200'000;

/// One second of Mid-360 points (200 000, 5 us apart, ~3 % without return).
std::vector<LidarPoint> make_points() {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> coord(-30.0F, 30.0F);
  std::uniform_real_distribution<float> unit(0.0F, 1.0F);
  std::vector<LidarPoint> points;
  points.reserve(kPointsPerSecond);
  for (std::int64_t n = 0; n < kPointsPerSecond; ++n) {
    if (unit(rng) < 0.03F) continue;
    LidarPoint p;
    p.x = coord(rng);
    p.y = coord(rng);
    p.z = coord(rng) * 0.2F;
    p.intensity = unit(rng) * 255.0F;
    p.offset_ns = static_cast<std::uint32_t>(n * livox::kMid360PointPeriodNs);
    points.push_back(p);
  }
  return points;
}

std::vector<std::vector<std::uint8_t>> make_packets() {
  std::vector<std::vector<std::uint8_t>> packets;
  livox::PointEncoderConfig config;
  config.has_grid_origin = true;
  config.grid_origin_ns = kStart;
  auto enc = livox::PointEncoder::create(
      config, [&](liod::drivers::Bytes b, StampNs) { packets.emplace_back(b.begin(), b.end()); });
  LidarScan scan;
  scan.start_ns = kStart;
  scan.points = make_points();
  enc->push_scan(scan);
  enc->flush();
  return packets;
}

void BM_Crc32Packet(benchmark::State& state) {
  const auto packets = make_packets();
  const auto& p = packets.front();
  for (auto _ : state) benchmark::DoNotOptimize(livox::packet_crc32(p));
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(p.size() - livox::offset::kTimestamp));
}
BENCHMARK(BM_Crc32Packet);

void BM_DecodePacket(benchmark::State& state) {
  const auto packets = make_packets();
  livox::DecoderConfig config;
  config.crc = state.range(0) != 0 ? livox::CrcPolicy::kEnforce : livox::CrcPolicy::kIgnore;
  std::vector<livox::Point> out;
  out.reserve(livox::kMid360PointsPerPacket);
  std::size_t i = 0;
  for (auto _ : state) {
    out.clear();
    const auto status = livox::decode_points(packets[i], config, out);
    benchmark::DoNotOptimize(status);
    benchmark::DoNotOptimize(out.data());
    i = (i + 1) % packets.size();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          livox::kMid360PointsPerPacket);
}
BENCHMARK(BM_DecodePacket)->Arg(0)->Arg(1)->ArgName("crc");

void BM_AssembleOneSecond(benchmark::State& state) {
  const auto packets = make_packets();
  livox::ScanAssemblerConfig config;
  config.decoder.crc = livox::CrcPolicy::kCount;
  LidarScan scan;
  std::int64_t points = 0;
  for (auto _ : state) {
    livox::ScanAssembler assembler(config);
    for (const auto& p : packets) {
      if (assembler.push(p, 0)) assembler.take_sweep(scan);
    }
    assembler.flush(scan);
    points += static_cast<std::int64_t>(assembler.stats().points);
  }
  state.SetItemsProcessed(points);
}
BENCHMARK(BM_AssembleOneSecond)->Unit(benchmark::kMillisecond);

void BM_EncodeOneSecond(benchmark::State& state) {
  LidarScan scan;
  scan.start_ns = kStart;
  scan.points = make_points();
  std::size_t bytes = 0;
  livox::PointEncoderConfig config;
  auto enc = livox::PointEncoder::create(
      config, [&](liod::drivers::Bytes b, StampNs) { bytes += b.size(); });
  StampNs start = kStart;
  for (auto _ : state) {
    scan.start_ns = start;
    enc->push_scan(scan);
    start += liod::kNsPerSecond;
  }
  enc->flush();
  benchmark::DoNotOptimize(bytes);
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) *
                          static_cast<std::int64_t>(scan.points.size()));
}
BENCHMARK(BM_EncodeOneSecond)->Unit(benchmark::kMillisecond);

}  // namespace
