/// @file fuzz_hesai_correction.cpp
/// Hesai angle and firetime correction CSV parsers on arbitrary text; an accepted table is
/// combined with the other model tables by make_calibration for every model, and a decoder is
/// built from each calibration that validates (its constructor precomputes from the values).

#include "fuzz_common.hpp"
#include "liod/drivers/hesai/hesai.hpp"

namespace hesai = liod::drivers::hesai;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto angles = hesai::parse_angle_csv(text, "fuzz_angles.csv");
  auto firetimes = hesai::parse_firetime_csv(text, "fuzz_firetimes.csv");
  if (!angles) check(!angles.error().empty(), "hesai angle csv: error has a message");
  if (!firetimes) check(!firetimes.error().empty(), "hesai firetime csv: error has a message");
  if (angles) {
    check(angles->elevation_deg.size() == angles->azimuth_offset_deg.size(),
          "hesai angle csv: one elevation and one azimuth per channel");
  }
  for (const hesai::Model model :
       {hesai::Model::kPandarXT32, hesai::Model::kPandarXT16, hesai::Model::kPandar64,
        hesai::Model::kPandar40P, hesai::Model::kPandarQT64}) {
    hesai::DecoderConfig config;
    config.model = model;
    if (angles) {
      auto calibration =
          hesai::make_calibration(model, *angles, hesai::default_firetime_correction(model));
      if (calibration) (void)hesai::Decoder(config, *calibration);
    }
    if (firetimes) {
      auto default_angles = hesai::default_angle_correction(model);
      if (default_angles) {
        auto calibration = hesai::make_calibration(model, *default_angles, *firetimes);
        if (calibration) (void)hesai::Decoder(config, *calibration);
      }
    }
  }
  return 0;
}
