// Decode throughput of the Ouster and Velodyne drivers, single core (issue 4 target: >= 30 million
// points per second; the fastest sensor here, an OS-128 at 2048x10, sends ~2.6 million).
//   Ouster: one simulated-layout OS1-64 1024x10 RNG19 frame (64 packets of 16 columns, every
//   pixel a return) encoded by liod's own encoder, then decoded and turned into points by the
//   FrameAssembler (packet decode + CRC-64 + XYZ look-up table + sweep assembly).
//   Velodyne: the real VLP-16 rotation of ../shared/data/real/mrpt (75 packets, skipped when the
//   data is absent), decoded to points (DecodedPoint) and assembled.
// items_per_second is points per second. Run by hand with --benchmark_repetitions=5 for medians.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"
#include "liod/types/scan.hpp"

namespace {

using namespace liod::drivers;

ouster::Metadata os1_64_rng19() {
  ouster::Metadata m;
  m.prod_line = "OS-1-64";
  m.udp_profile_lidar = "RNG19_RFL8_SIG16_NIR16";
  m.lidar_mode = "1024x10";
  m.fps = 10.0;
  m.columns_per_frame = 1024;
  m.columns_per_packet = 16;
  m.pixels_per_column = 64;
  m.column_window = {0, 1023};
  m.pixel_shift_by_row.assign(64, 0);
  for (int i = 0; i < 64; ++i) {
    m.beam_altitude_angles_deg.push_back(16.6 - 0.52 * i);
    m.beam_azimuth_angles_deg.push_back((i % 4) * 1.4 - 2.1);
  }
  m.lidar_origin_to_beam_origin_mm = 15.806;
  m.beam_to_lidar_transform(0, 3) = 15.806;
  m.lidar_to_sensor_transform = Eigen::Matrix4d::Identity();
  m.lidar_to_sensor_transform(0, 0) = -1.0;
  m.lidar_to_sensor_transform(1, 1) = -1.0;
  m.lidar_to_sensor_transform(2, 3) = 36.18;
  m.firmware_major = 3;
  return m;
}

void BM_OusterFrame(benchmark::State& state) {
  const ouster::Metadata meta = os1_64_rng19();
  auto codec = ouster::LidarPacketCodec::create(meta);
  auto assembler = ouster::FrameAssembler::create(meta);
  if (!codec || !assembler) {
    state.SkipWithError("ouster set-up failed");
    return;
  }
  // One frame of packets; each iteration stamps a new frame id into them (and re-computes the
  // CRC-64 footer) outside the timed region, so the assembler sees a new frame every time.
  std::vector<std::vector<std::uint8_t>> packets;
  ouster::LidarPacket p = codec->make_packet();
  for (std::uint32_t frame = 0; frame < 1; ++frame) {
    for (int first = 0; first < 1024; first += 16) {
      p.frame_id = frame;
      for (int c = 0; c < 16; ++c) {
        const int m = first + c;
        p.columns[static_cast<std::size_t>(c)] = {
            static_cast<std::uint64_t>(frame * 100'000'000ULL +
                                       static_cast<std::uint64_t>(m) * 97'656ULL),
            static_cast<std::uint16_t>(m), true};
        for (int r = 0; r < 64; ++r) {
          const auto i = static_cast<std::size_t>(c * 64 + r);
          p.range_mm[i] = 2000U + static_cast<std::uint32_t>((m * 37 + r * 101) % 50000);
          p.reflectivity[i] = static_cast<std::uint16_t>((m + r) % 255);
        }
      }
      std::vector<std::uint8_t> bytes(static_cast<std::size_t>(codec->sizes().packet));
      if (!codec->encode(p, bytes)) {
        state.SkipWithError("ouster encode failed");
        return;
      }
      packets.push_back(std::move(bytes));
    }
  }
  ouster::Sweep sweep;
  std::size_t points = 0;
  std::uint16_t frame_id = 0;
  constexpr std::size_t kFrameIdOffset = 2;  // STANDARD header: packet_type u16, frame_id u16
  constexpr std::size_t kCrcBytes = 8;
  for (auto _ : state) {
    state.PauseTiming();
    ++frame_id;
    for (auto& b : packets) {
      b[kFrameIdOffset] = static_cast<std::uint8_t>(frame_id & 0xFFU);
      b[kFrameIdOffset + 1] = static_cast<std::uint8_t>(frame_id >> 8U);
      const std::uint64_t crc = ouster::crc64_xz(Bytes(b.data(), b.size() - kCrcBytes));
      for (std::size_t k = 0; k < kCrcBytes; ++k) {
        b[b.size() - kCrcBytes + k] = static_cast<std::uint8_t>(crc >> (8U * k));
      }
    }
    state.ResumeTiming();
    for (const auto& b : packets) {
      if (assembler->add_packet(Bytes(b.data(), b.size()), sweep)) points += sweep.points.size();
    }
    benchmark::DoNotOptimize(sweep.points.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(points));
  state.counters["packet_bytes"] = static_cast<double>(codec->sizes().packet);
}
BENCHMARK(BM_OusterFrame)->Unit(benchmark::kMillisecond);

std::vector<std::vector<std::uint8_t>> vlp16_packets() {
  std::vector<std::vector<std::uint8_t>> out;
  const std::string path =
      std::string(LIOD_REAL_DATA_DIR) +
      "/mrpt/modules/mrpt_data/datasets/test_velodyne_VLP16_rawlog_extracted.pcap";
  io::PcapFilter f;
  f.destination_ports = {2368};
  auto r = io::PcapReader::open(path, f);
  if (!r) return out;
  io::UdpDatagram d;
  while (r->next(d) == io::ReadStatus::kDatagram)
    out.emplace_back(d.payload.begin(), d.payload.end());
  return out;
}

void BM_VelodyneDecode(benchmark::State& state) {
  const auto packets = vlp16_packets();
  if (packets.empty()) {
    state.SkipWithError("real VLP-16 capture not found (../shared/data/real/mrpt)");
    return;
  }
  velodyne::DecoderConfig cfg;
  cfg.model = velodyne::Model::kVlp16;
  const velodyne::Decoder decoder(cfg, velodyne::default_calibration(velodyne::Model::kVlp16));
  std::vector<velodyne::DecodedPoint> pts;
  pts.reserve(400);
  std::size_t points = 0;
  const liod::StampNs reference = 1'453'364'282LL * 1'000'000'000LL;
  for (auto _ : state) {
    for (const auto& b : packets) {
      pts.clear();
      (void)decoder.decode(Bytes(b.data(), b.size()), reference, pts);
      points += pts.size();
    }
    benchmark::DoNotOptimize(pts.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(points));
}
BENCHMARK(BM_VelodyneDecode)->Unit(benchmark::kMicrosecond);

void BM_VelodyneAssemble(benchmark::State& state) {
  const auto rotation = vlp16_packets();
  if (rotation.empty()) {
    state.SkipWithError("real VLP-16 capture not found (../shared/data/real/mrpt)");
    return;
  }
  // 20 consecutive rotations: the real one repeated with its stamps (microseconds past the hour,
  // bytes 1200-1203) advanced by 100 ms per repetition, so the assembler sees a live stream.
  constexpr int kRotations = 20;
  constexpr std::size_t kStampOffset = 1200;
  std::vector<std::vector<std::uint8_t>> packets;
  for (int k = 0; k < kRotations; ++k) {
    for (const auto& p : rotation) {
      std::vector<std::uint8_t> b = p;
      std::uint32_t us = 0;
      for (std::size_t i = 0; i < 4; ++i)
        us |= static_cast<std::uint32_t>(b[kStampOffset + i]) << (8U * i);
      us += static_cast<std::uint32_t>(k) * 100'000U;
      for (std::size_t i = 0; i < 4; ++i)
        b[kStampOffset + i] = static_cast<std::uint8_t>(us >> (8U * i));
      packets.push_back(std::move(b));
    }
  }
  velodyne::DecoderConfig cfg;
  cfg.model = velodyne::Model::kVlp16;
  const velodyne::Decoder decoder(cfg, velodyne::default_calibration(velodyne::Model::kVlp16));
  liod::LidarScan scan;
  std::size_t points = 0;
  const liod::StampNs reference = 1'453'364'282LL * 1'000'000'000LL;
  for (auto _ : state) {
    // One assembler per pass over the 20 rotations (time restarts with the next pass).
    velodyne::ScanAssembler assembler(decoder);
    for (const auto& b : packets) {
      if (assembler.push(Bytes(b.data(), b.size()), reference)) {
        assembler.take_sweep(scan);
        points += scan.points.size();
      }
    }
    if (assembler.flush(scan)) points += scan.points.size();
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(points));
}
BENCHMARK(BM_VelodyneAssemble)->Unit(benchmark::kMicrosecond);

}  // namespace
