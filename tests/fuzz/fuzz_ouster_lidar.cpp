/// @file fuzz_ouster_lidar.cpp
/// Ouster lidar packets: every record of the input goes through LidarPacketCodec::decode and a
/// FrameAssembler of each configuration below (LEGACY 16/32/64, RNG19, RNG19 dual, RNG15 with
/// CRC and a wrapping column window, FUSA), built from the real metadata files. Checks that
/// emitted sweeps are consistent: received <= expected columns, at most one point per pixel,
/// finite coordinates, point offsets inside [start, end] of the sweep.

#include <cmath>
#include <vector>

#include "fuzz_common.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"

namespace {

namespace ouster = liod::drivers::ouster;
using liod::fuzz::check;
using liod::fuzz::setup;

constexpr const char* kMetadataFiles[] = {
    "ouster-sdk/tests/pcaps/OS-1-64_sensor_config_reduced.json",               // LEGACY 64
    "ouster-sdk/tests/pcaps/OS-1-32-G_v2.1.1_1024x10.json",                    // LEGACY 32
    "ouster-sdk/tests/pcaps/OS-2-128-U1_v2.3.0_1024x10.json",                  // RNG19
    "ouster-sdk/tests/pcaps/OS-0-32-U1_v2.2.0_1024x10.json",                   // RNG19 dual
    "ouster-sdk/tests/pcaps/crc_test.json",                                    // RNG15, CRC
    "ouster-sdk/tests/pcaps/windowed_frame2_0.json",                           // wrapping window
    "ouster-sdk/tests/pcaps/OS-1-128_767798045_1024x10_20230712_120049.json",  // FUSA
};

struct Config {
  ouster::Metadata meta;
  ouster::LidarPacketCodec codec;
  ouster::LidarPacket packet;
  ouster::FrameAssembler pristine;  ///< as created
  ouster::FrameAssembler working;   ///< reset to `pristine` (copy, no allocation) per input
};

std::vector<Config>& configs() {
  static std::vector<Config> all = [] {
    std::vector<Config> out;
    for (const char* file : kMetadataFiles) {
      auto meta = setup(ouster::parse_metadata(liod::fuzz::read_data_file(file), file), file);
      auto codec = setup(ouster::LidarPacketCodec::create(meta), file);
      auto packet = codec.make_packet();
      auto assembler = setup(ouster::FrameAssembler::create(meta), file);
      out.push_back(
          Config{std::move(meta), std::move(codec), std::move(packet), assembler, assembler});
    }
    return out;
  }();
  return all;
}

void check_sweep(const ouster::Sweep& sweep, int rows) {
  check(sweep.columns_received >= 0 && sweep.columns_received <= sweep.columns_expected,
        "ouster sweep: columns_received within [0, columns_expected]");
  check(!sweep.complete || sweep.columns_received == sweep.columns_expected,
        "ouster sweep: complete means every window column received");
  check(sweep.points.size() <=
            static_cast<std::size_t>(sweep.columns_received) * static_cast<std::size_t>(rows),
        "ouster sweep: at most one point per received pixel");
  if (sweep.points.empty()) return;
  check(sweep.end_ns >= sweep.start_ns, "ouster sweep: end_ns >= start_ns");
  for (const liod::LidarPoint& p : sweep.points) {
    check(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z),
          "ouster sweep: finite point");
    check(static_cast<liod::StampNs>(p.offset_ns) <= sweep.end_ns - sweep.start_ns,
          "ouster sweep: point offset_ns within the sweep's [start_ns, end_ns]");
    check(p.ring < rows, "ouster sweep: ring < pixels_per_column");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<Config>& all = configs();
  // An assembler is reset at the first record of its packet size (before that it would only
  // count wrong-size packets), so every input starts from a fresh one.
  std::vector<ouster::FrameAssembler*> assemblers(all.size(), nullptr);
  static ouster::Sweep sweep;

  liod::fuzz::Records records({data, size});
  liod::fuzz::Bytes record;
  while (records.next(record)) {
    for (std::size_t i = 0; i < all.size(); ++i) {
      Config& c = all[i];
      const ouster::PacketStatus status = c.codec.decode(record, c.packet);
      if (status == ouster::PacketStatus::kOk) {
        check(c.packet.columns.size() == static_cast<std::size_t>(c.codec.columns_per_packet()),
              "ouster decode: one column header per packet column");
      } else {
        check(!ouster::to_string(status).empty(), "ouster decode: status has a name");
      }
      if (!assemblers[i] && record.size() == static_cast<std::size_t>(c.codec.sizes().packet)) {
        c.working = c.pristine;
        assemblers[i] = &c.working;
      }
      if (assemblers[i] && assemblers[i]->add_packet(record, sweep)) {
        check_sweep(sweep, c.meta.pixels_per_column);
      }
    }
  }
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (!assemblers[i]) continue;
    if (assemblers[i]->flush(sweep)) check_sweep(sweep, all[i].meta.pixels_per_column);
    const ouster::AssemblerStats& s = assemblers[i]->stats();
    check(s.bad_packets + s.late_packets <= s.packets, "ouster assembler: drops <= packets");
    check(s.partial_sweeps <= s.sweeps, "ouster assembler: partial sweeps <= sweeps");
  }
  return 0;
}
