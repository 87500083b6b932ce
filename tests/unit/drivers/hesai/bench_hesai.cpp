/// @file bench_hesai.cpp
/// PandarXT32 throughput on encoder-made packets (one 10 Hz turn, 10 % without return): decoding
/// single (strongest) and dual (last + strongest) packets, assembling packets into sweeps, and
/// encoding. Items are decoded points (encoded channel slots for the encoder).

#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "liod/drivers/hesai/hesai.hpp"

namespace {

namespace hs = liod::drivers::hesai;
using liod::StampNs;

constexpr StampNs kStart = 1'700'000'000'000'000'000LL;
constexpr int kPacketsPerTurnSingle = 250;  // 8 columns of 0.18 deg per packet

std::vector<hs::Xt32EncodePacket> make_specs(hs::ReturnMode mode) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> range(0.5F, 100.0F);
  std::uniform_int_distribution<int> refl(0, 255);
  std::bernoulli_distribution no_return(0.1);
  const int returns = hs::returns_of(static_cast<std::uint8_t>(mode));
  const int packets = kPacketsPerTurnSingle * returns;
  const int columns = 8 / returns;
  std::vector<hs::Xt32EncodePacket> out;
  for (int i = 0; i < packets; ++i) {
    hs::Xt32EncodePacket p;
    p.return_mode = mode;
    p.sequence = static_cast<std::uint32_t>(i);
    p.stamp_ns = kStart + static_cast<StampNs>(i) * columns * 50'000;
    for (int b = 0; b < 8; ++b) {
      auto& blk = p.blocks[static_cast<std::size_t>(b)];
      blk.azimuth_cdeg = static_cast<std::uint16_t>((i * columns + b / returns) * 18 % 36000);
      for (std::size_t c = 0; c < 32; ++c) {
        blk.range_m[c] = no_return(rng) ? 0.0F : range(rng);
        blk.intensity[c] = static_cast<std::uint8_t>(refl(rng));
      }
    }
    out.push_back(p);
  }
  return out;
}

std::vector<std::vector<std::uint8_t>> make_packets(hs::ReturnMode mode) {
  std::vector<std::vector<std::uint8_t>> out;
  for (const auto& spec : make_specs(mode)) {
    std::vector<std::uint8_t> buf(hs::kXt32PacketSize);
    if (!hs::encode_xt32_packet(spec, buf)) return {};
    out.push_back(std::move(buf));
  }
  return out;
}

hs::Decoder make_decoder() {
  return hs::Decoder({}, *hs::default_calibration(hs::Model::kPandarXT32));
}

void decode_bench(benchmark::State& state, hs::ReturnMode mode) {
  const auto packets = make_packets(mode);
  const hs::Decoder dec = make_decoder();
  std::vector<hs::DecodedPoint> points;
  points.reserve(8 * 32);
  std::size_t i = 0;
  std::int64_t decoded = 0;
  for (auto _ : state) {
    points.clear();
    benchmark::DoNotOptimize(dec.decode(packets[i], points));
    decoded += static_cast<std::int64_t>(points.size());
    i = (i + 1) % packets.size();
  }
  state.SetItemsProcessed(decoded);
}

void BM_DecodeXt32Single(benchmark::State& state) {
  decode_bench(state, hs::ReturnMode::kStrongest);
}
BENCHMARK(BM_DecodeXt32Single);

void BM_DecodeXt32Dual(benchmark::State& state) {
  decode_bench(state, hs::ReturnMode::kLastStrongest);
}
BENCHMARK(BM_DecodeXt32Dual);

void BM_AssembleXt32Turn(benchmark::State& state) {
  auto packets = make_packets(hs::ReturnMode::kStrongest);
  hs::ScanAssembler assembler(make_decoder());
  liod::LidarScan scan;
  std::int64_t points = 0;
  std::uint32_t sequence = 0;
  constexpr std::size_t kSequenceOffset = 1076;  // drivers/FORMATS.md §4.1
  for (auto _ : state) {
    for (auto& p : packets) {
      // Keep the UDP sequence increasing across turns (4 byte stores, negligible).
      for (std::size_t k = 0; k < 4; ++k) {
        p[kSequenceOffset + k] = static_cast<std::uint8_t>((sequence >> (8 * k)) & 0xFFU);
      }
      ++sequence;
      if (assembler.push(p, 0)) {
        assembler.take_sweep(scan);
        points += static_cast<std::int64_t>(scan.points.size());
      }
    }
  }
  state.SetItemsProcessed(points);
}
BENCHMARK(BM_AssembleXt32Turn)->Unit(benchmark::kMillisecond);

void BM_EncodeXt32(benchmark::State& state) {
  const auto specs = make_specs(hs::ReturnMode::kStrongest);
  std::vector<std::uint8_t> buf(hs::kXt32PacketSize);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(hs::encode_xt32_packet(specs[i], buf));
    i = (i + 1) % specs.size();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations()) * 8 * 32);
}
BENCHMARK(BM_EncodeXt32);

}  // namespace
