/// @file fuzz_livox.cpp
/// Livox Mid-360 packets: every record of the input goes through parse_header, decode_points and
/// decode_imu under each CRC policy (the point decoder also with the FAST-LIO tag filter and a
/// point-period bound), and through two scan assemblers (default 10 Hz windows; 20 ms windows
/// with a short gap limit and the CRC enforced). Sweeps are checked with check_scan.

#include <array>
#include <cmath>
#include <vector>

#include "fuzz_common.hpp"
#include "liod/drivers/livox/livox.hpp"

namespace livox = liod::drivers::livox;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  livox::ScanAssemblerConfig fast;
  fast.frame_period_ns = 20'000'000;
  fast.frame_phase_ns = 3'000'000;
  fast.max_gap_ns = 50'000'000;
  fast.decoder.crc = livox::CrcPolicy::kEnforce;
  fast.decoder.fast_lio_tag_filter = true;
  std::array<livox::ScanAssembler, 2> assemblers{livox::ScanAssembler{},
                                                 livox::ScanAssembler{fast}};
  static std::vector<livox::Point> points;
  static liod::LidarScan scan;

  liod::fuzz::Records records({data, size});
  liod::fuzz::Bytes record;
  while (records.next(record)) {
    livox::PacketHeader header;
    const livox::PacketStatus parsed = livox::parse_header(record, header);
    check(!livox::to_string(parsed).empty(), "livox: status has a name");
    for (const livox::CrcPolicy crc :
         {livox::CrcPolicy::kIgnore, livox::CrcPolicy::kCount, livox::CrcPolicy::kEnforce}) {
      for (const bool tag_filter : {false, true}) {
        livox::DecoderConfig config;
        config.crc = crc;
        config.fast_lio_tag_filter = tag_filter;
        config.max_point_period_ns = tag_filter ? 10'000 : 0;
        points.clear();
        livox::DecodeCounts counts;
        const livox::PacketStatus status =
            livox::decode_points(record, config, points, &header, &counts);
        if (status == livox::PacketStatus::kOk) {
          check(parsed == livox::PacketStatus::kOk, "livox: decoded packets have a valid header");
          const std::size_t per_record = header.data_type == 0x11 ? 2 : 1;
          check(points.size() + counts.zero_points + counts.tag_rejected <=
                    per_record * header.dot_num,
                "livox: points + dropped <= returns in the packet");
          for (const livox::Point& p : points) {
            check(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z),
                  "livox: finite points");
          }
        } else {
          check(points.empty(), "livox: nothing appended on error");
        }
      }
      livox::DecoderConfig config;
      config.crc = crc;
      liod::ImuSample sample;
      bool crc_mismatch = false;
      if (livox::decode_imu(record, config, sample, nullptr, &crc_mismatch) ==
          livox::PacketStatus::kOk) {
        check(sample.gyro_radps.allFinite() && sample.accel_mps2.allFinite(),
              "livox imu: finite sample");
      }
    }
    for (livox::ScanAssembler& a : assemblers) {
      if (a.push(record, 0)) {
        while (a.has_sweep()) {
          a.take_sweep(scan);
          liod::fuzz::check_scan(scan, "livox");
        }
      }
    }
  }
  for (livox::ScanAssembler& a : assemblers) {
    while (a.flush(scan)) liod::fuzz::check_scan(scan, "livox");
    const livox::StreamStats& s = a.stats();
    check(s.partial_sweeps <= s.sweeps, "livox: partial sweeps <= sweeps");
  }
  return 0;
}
