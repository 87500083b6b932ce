/// @file fuzz_ouster_metadata.cpp
/// Ouster metadata JSON: parse_metadata on arbitrary text; when it is accepted, the codec, the
/// XYZ table and the frame assembler are built from it (for large sensors only for some inputs,
/// see below) and a zero-filled packet of the codec's size is decoded and assembled (metadata
/// drives all their allocations and loops).

#include <vector>

#include "fuzz_common.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/drivers/ouster/xyz_lut.hpp"

namespace ouster = liod::drivers::ouster;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto meta = ouster::parse_metadata(text, "fuzz.json");
  if (!meta) {
    check(!meta.error().empty(), "ouster metadata: an error has a message");
    return 0;
  }
  auto codec = ouster::LidarPacketCodec::create(*meta);
  if (!codec) return 0;
  check(codec->sizes().packet > 0, "ouster metadata: a created codec has a packet size");
  // Building the XYZ table of a full-size sensor (128 x 2048 pixels) takes ~0.1 s under the
  // sanitizers; tables above kSmallPixels are built for one input in 16 (chosen by size, so a
  // finding reproduces) to keep the parser itself fuzzed at a useful rate.
  constexpr long kSmallPixels = 64L * 1024L;
  const long pixels = static_cast<long>(meta->pixels_per_column) * meta->columns_per_frame;
  if (pixels > kSmallPixels && size % 16 != 0) return 0;
  auto lut = ouster::XyzLut::create(*meta);
  if (!lut) return 0;
  auto assembler = ouster::FrameAssembler::create(*meta);
  if (!assembler) return 0;
  ouster::LidarPacket packet = codec->make_packet();
  std::vector<std::uint8_t> zeros(static_cast<std::size_t>(codec->sizes().packet), 0);
  (void)codec->decode(zeros, packet);
  ouster::Sweep sweep;
  (void)assembler->add_packet(zeros, sweep);
  (void)assembler->flush(sweep);
  return 0;
}
