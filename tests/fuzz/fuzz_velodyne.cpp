/// @file fuzz_velodyne.cpp
/// Velodyne data and position packets: every record of the input goes through the decoder and a
/// scan assembler of VLP-16 (built-in calibration, and nebula-compatible interpolation), VLP-32C
/// and HDL-32E (the real ros-drivers calibration files) whose product id the record carries, and
/// through parse_position_packet and,
/// for a GPRMC sentence, gprmc_time_ns. Sweeps are checked with check_scan.

#include <vector>

#include "fuzz_common.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"

namespace {

namespace velodyne = liod::drivers::velodyne;
using liod::fuzz::check;
using liod::fuzz::setup;

constexpr liod::StampNs kReferenceNs = 1'700'000'000'000'000'000;  // host clock, 2023-11-14

std::vector<velodyne::Decoder>& decoders() {
  static std::vector<velodyne::Decoder> all = [] {
    constexpr const char* kCalibrationDir =
        "nebula/src/nebula_velodyne/nebula_velodyne_decoders/calibration/";
    const std::string dir = kCalibrationDir;
    std::vector<velodyne::Decoder> out;
    out.emplace_back(velodyne::DecoderConfig{},
                     velodyne::default_calibration(velodyne::Model::kVlp16));
    velodyne::DecoderConfig compat;
    compat.interpolation = velodyne::AzimuthInterpolation::kNebulaCompat;
    out.emplace_back(compat, velodyne::default_calibration(velodyne::Model::kVlp16));
    velodyne::DecoderConfig vlp32;
    vlp32.model = velodyne::Model::kVlp32c;
    out.emplace_back(vlp32, setup(velodyne::parse_calibration_yaml(
                                      liod::fuzz::read_data_file(dir + "VLP32.yaml"), "VLP32.yaml"),
                                  "VLP32.yaml"));
    velodyne::DecoderConfig hdl32;
    hdl32.model = velodyne::Model::kHdl32e;
    out.emplace_back(hdl32, setup(velodyne::parse_calibration_yaml(
                                      liod::fuzz::read_data_file(dir + "HDL32.yaml"), "HDL32.yaml"),
                                  "HDL32.yaml"));
    return out;
  }();
  return all;
}

/// One assembler per decoder as constructed, and the one an input uses, reset to it by copy
/// assignment (no allocation: the decoder tables keep their storage).
std::vector<velodyne::ScanAssembler>& pristine() {
  static std::vector<velodyne::ScanAssembler> all(decoders().begin(), decoders().end());
  return all;
}
std::vector<velodyne::ScanAssembler>& working() {
  static std::vector<velodyne::ScanAssembler> all = pristine();
  return all;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::vector<velodyne::Decoder>& all = decoders();
  // An assembler is reset to a fresh one (copy-assigned) at the first data-packet-sized record
  // carrying its model's product id: other records would only be counted malformed.
  std::vector<velodyne::ScanAssembler*> assemblers(all.size(), nullptr);
  static std::vector<velodyne::DecodedPoint> points;
  static liod::LidarScan scan;
  static velodyne::PositionPacket position;

  liod::fuzz::Records records({data, size});
  liod::fuzz::Bytes record;
  while (records.next(record)) {
    for (std::size_t i = 0; i < all.size(); ++i) {
      points.clear();
      velodyne::PacketInfo info;
      const velodyne::PacketStatus status = all[i].decode(record, kReferenceNs, points, &info);
      check(!velodyne::to_string(status).empty(), "velodyne: status has a name");
      if (status != velodyne::PacketStatus::kOk) {
        check(points.empty(), "velodyne decode: nothing appended on error");
      }
      check(points.size() <= static_cast<std::size_t>(velodyne::kPointsPerPacket),
            "velodyne decode: at most 384 points per packet");
      if (!assemblers[i] && record.size() == velodyne::kDataPacketSize &&
          record[velodyne::kDataPacketSize - 1] == velodyne::product_id(all[i].config().model)) {
        working()[i] = pristine()[i];
        assemblers[i] = &working()[i];
      }
      if (assemblers[i] && assemblers[i]->push(record, kReferenceNs)) {
        assemblers[i]->take_sweep(scan);
        liod::fuzz::check_scan(scan, "velodyne");
      }
    }
    if (velodyne::parse_position_packet(record, position) == velodyne::PositionStatus::kOk &&
        position.is_gprmc) {
      (void)velodyne::gprmc_time_ns(position.nmea);
    }
    (void)velodyne::gprmc_time_ns(
        std::string_view(reinterpret_cast<const char*>(record.data()), record.size()));
  }
  for (const auto& a : assemblers) {
    if (a && a->flush(scan)) liod::fuzz::check_scan(scan, "velodyne");
  }
  return 0;
}
