/// @file fuzz_velodyne_calibration.cpp
/// Velodyne calibration YAML: parse_calibration_yaml on arbitrary text; an accepted calibration
/// builds a decoder of every model, which decodes a synthetic well-formed packet (valid block
/// flags and azimuths, every range 10 m) so that the calibration's values reach the geometry.

#include <array>
#include <vector>

#include "fuzz_common.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"

namespace {

namespace velodyne = liod::drivers::velodyne;

constexpr std::size_t kBlockBytes = 100;
constexpr std::uint16_t kRange10mAt2mm = 5000;

std::array<std::uint8_t, velodyne::kDataPacketSize> make_packet(velodyne::Model model) {
  std::array<std::uint8_t, velodyne::kDataPacketSize> p{};
  for (int b = 0; b < velodyne::kBlocksPerPacket; ++b) {
    const std::size_t o = static_cast<std::size_t>(b) * kBlockBytes;
    const auto azimuth = static_cast<std::uint16_t>(b * 20);
    p[o] = 0xFF;
    p[o + 1] = 0xEE;
    p[o + 2] = static_cast<std::uint8_t>(azimuth & 0xFFU);
    p[o + 3] = static_cast<std::uint8_t>(azimuth >> 8U);
    for (int s = 0; s < velodyne::kSlotsPerBlock; ++s) {
      const std::size_t q = o + 4 + static_cast<std::size_t>(s) * 3;
      p[q] = static_cast<std::uint8_t>(kRange10mAt2mm & 0xFFU);
      p[q + 1] = static_cast<std::uint8_t>(kRange10mAt2mm >> 8U);
      p[q + 2] = 100;
    }
  }
  p[1204] = static_cast<std::uint8_t>(velodyne::ReturnMode::kStrongest);
  p[1205] = velodyne::product_id(model);
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto calibration = velodyne::parse_calibration_yaml(text, "fuzz.yaml");
  if (!calibration) {
    liod::fuzz::check(!calibration.error().empty(), "velodyne calibration: error has a message");
    return 0;
  }
  std::vector<velodyne::DecodedPoint> points;
  for (const velodyne::Model model :
       {velodyne::Model::kVlp16, velodyne::Model::kVlp32c, velodyne::Model::kHdl32e}) {
    velodyne::DecoderConfig config;
    config.model = model;
    const velodyne::Decoder decoder(config, *calibration);
    const auto packet = make_packet(model);
    points.clear();
    (void)decoder.decode(packet, 0, points);
  }
  return 0;
}
