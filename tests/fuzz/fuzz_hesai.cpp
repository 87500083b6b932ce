/// @file fuzz_hesai.cpp
/// Hesai data packets: every record of the input goes through the decoder and a scan assembler
/// of each model (PandarXT32 and XT16 with built-in angles, Pandar64, Pandar40P and PandarQT64
/// with nebula's real angle-correction files; the assembler of the model whose packet size the
/// record has). Sweeps are checked with check_scan.

#include <vector>

#include "fuzz_common.hpp"
#include "liod/drivers/hesai/hesai.hpp"

namespace {

namespace hesai = liod::drivers::hesai;
using liod::fuzz::check;
using liod::fuzz::setup;

hesai::Calibration calibration_from_file(hesai::Model model, const char* file) {
  const std::string dir = "nebula/src/nebula_hesai/nebula_hesai_decoders/calibration/";
  auto angles = setup(hesai::parse_angle_csv(liod::fuzz::read_data_file(dir + file), file), file);
  return setup(
      hesai::make_calibration(model, std::move(angles), hesai::default_firetime_correction(model)),
      file);
}

std::vector<hesai::Decoder>& decoders() {
  static std::vector<hesai::Decoder> all = [] {
    std::vector<hesai::Decoder> out;
    const auto add = [&out](hesai::Model model, hesai::Calibration calibration) {
      hesai::DecoderConfig config;
      config.model = model;
      out.emplace_back(config, std::move(calibration));
    };
    add(hesai::Model::kPandarXT32,
        setup(hesai::default_calibration(hesai::Model::kPandarXT32), "XT32"));
    add(hesai::Model::kPandarXT16,
        setup(hesai::default_calibration(hesai::Model::kPandarXT16), "XT16"));
    add(hesai::Model::kPandar64, calibration_from_file(hesai::Model::kPandar64, "Pandar64.csv"));
    add(hesai::Model::kPandar40P, calibration_from_file(hesai::Model::kPandar40P, "Pandar40P.csv"));
    add(hesai::Model::kPandarQT64,
        calibration_from_file(hesai::Model::kPandarQT64, "PandarQT64.csv"));
    return out;
  }();
  return all;
}

/// One assembler per decoder as constructed, and the one an input uses, reset to it by copy
/// assignment (no allocation: the decoder tables keep their storage).
std::vector<hesai::ScanAssembler>& pristine() {
  static std::vector<hesai::ScanAssembler> all(decoders().begin(), decoders().end());
  return all;
}
std::vector<hesai::ScanAssembler>& working() {
  static std::vector<hesai::ScanAssembler> all = pristine();
  return all;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<hesai::Decoder>& all = decoders();
  // An assembler is reset to a fresh one (copy-assigned) at the first record of its model's
  // packet size: other records would only be counted malformed.
  std::vector<hesai::ScanAssembler*> assemblers(all.size(), nullptr);
  static std::vector<hesai::DecodedPoint> points;
  static liod::LidarScan scan;

  liod::fuzz::Records records({data, size});
  liod::fuzz::Bytes record;
  while (records.next(record)) {
    for (std::size_t i = 0; i < all.size(); ++i) {
      points.clear();
      hesai::PacketInfo info;
      const hesai::PacketStatus status = all[i].decode(record, points, &info);
      check(!hesai::to_string(status).empty(), "hesai: status has a name");
      const hesai::PacketLayout& l = hesai::layout(all[i].config().model);
      if (status == hesai::PacketStatus::kOk) {
        check(info.returns == 1 || info.returns == 2, "hesai decode: 1 or 2 returns");
        check(points.size() <= static_cast<std::size_t>(l.blocks * l.channels),
              "hesai decode: at most blocks * channels points");
      } else {
        check(points.empty(), "hesai decode: nothing appended on error");
      }
      if (!assemblers[i] &&
          (record.size() == l.size_with_sequence || record.size() == l.size_without_sequence)) {
        working()[i] = pristine()[i];
        assemblers[i] = &working()[i];
      }
      if (assemblers[i] && assemblers[i]->push(record, 0)) {
        assemblers[i]->take_sweep(scan);
        liod::fuzz::check_scan(scan, "hesai");
      }
    }
  }
  for (const auto& a : assemblers) {
    if (!a) continue;
    while (a->flush(scan)) liod::fuzz::check_scan(scan, "hesai");
    check(a->stats().partial_sweeps <= a->stats().sweeps, "hesai: partial sweeps <= sweeps");
  }
  return 0;
}
