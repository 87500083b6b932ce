#pragma once
/// @file hesai_wire.hpp
/// A simulated Hesai PandarXT32 and its wire format: 1080-byte data packets (protocol 6.1, 8
/// blocks of 32 channels, strongest return, 4 mm distance unit, UTC date/time of the packet and UDP
/// sequence, drivers/FORMATS.md §4.1) from and to UDP port 2368, encoded with
/// drivers::hesai::encode_xt32_packet, and the unit's angle / firetime correction CSVs in the
/// vendor's layout.
///
/// The simulated sensor is the XT32 as liod's (and nebula's) decoder models it: the built-in
/// calibration's 32 elevations (+15 .. -16 deg, channel 1 on top) with azimuth offset 0, the
/// built-in firetimes (6 us + 1.512 us per channel) after the column start, a column every 50 us
/// (2000 columns per turn at 600 rpm) and every channel of a column at the column's block azimuth.
/// The simulator turns the head continuously, so each beam's azimuth offset cancels the rotation
/// during its firetime. Output frame: the Hesai sensor frame (hesai.hpp: x = r cos(el) sin(az),
/// y = r cos(el) cos(az), az clockwise from +y). Sweep k starts at column 2000 k (at 600 rpm) whose
/// block azimuth is kSweepStartAzimuthCdeg: one azimuth unit past the decoder's cut at 0 deg, so no
/// column lies on the cut and the decoder's sweeps are the simulator's.
///
/// Packet p holds columns [8 p, 8 p + 8); its stamp is the start of its last column (the decoder
/// puts block b at stamp - 50 us (7 - b)), rounded to the microsecond by the format. liod's Hesai
/// decoder gives the simulated points back with the range exact (simulated ranges are whole
/// distance units), the azimuth exact (block azimuths are whole 0.01 deg at 5, 10 and 20 Hz) and
/// stamps within 0.5 us.
/// Not thread-safe: one writer per recording, fed in sweep order.

#include <cstdint>
#include <expected>
#include <string>
#include <string_view>
#include <vector>

#include "liod/drivers/hesai/hesai.hpp"
#include "liod/sim/lidar_model.hpp"
#include "liod/sim/scan_simulator.hpp"
#include "liod/simwire/wire_common.hpp"

namespace liod::simwire {

/// The simulator model name of the XT32 (the vendor's, as liod's config takes it).
inline constexpr std::string_view kXt32ModelName = "PandarXT32";
/// Block azimuth of a sweep's first column [0.01 deg].
inline constexpr std::uint16_t kSweepStartAzimuthCdeg = 1;

/// The simulated PandarXT32 (see the file comment) at `mode`: "5", "10" (default, also "") or
/// "20" Hz, or "300rpm", "600rpm", "1200rpm". The error names the mode and the allowed ones.
std::expected<sim::LidarModel, std::string> xt32_lidar_model(std::string_view mode);

/// The calibration of the simulated unit (the decoder's built-in PandarXT32 tables).
drivers::hesai::Calibration xt32_calibration();

/// The angle correction as the vendor's CSV ("Channel,Elevation,Azimuth", degrees), readable by
/// drivers::hesai::parse_angle_csv.
std::string hesai_angle_csv(const drivers::hesai::AngleCorrection& angles);
/// The firetimes as the vendor's CSV ("Channel,fire time(us)"), readable by
/// drivers::hesai::parse_firetime_csv.
std::string hesai_firetime_csv(const drivers::hesai::FiretimeCorrection& firetimes);

class HesaiWireWriter : public LostPackets {
 public:
  /// UDP port of the data packets (drivers/FORMATS.md §4); source and destination.
  static constexpr std::uint16_t kDataPort = 2368;
  /// Delay between a packet's last firing and its capture time [ns].
  static constexpr StampNs kCaptureLatencyNs = 200'000;
  /// Columns (blocks) per data packet.
  static constexpr std::size_t kColumnsPerPacket = 8;

  /// `lidar` must simulate xt32_lidar_model() and outlive the writer.
  static std::expected<HesaiWireWriter, std::string> create(const sim::ScanSimulator& lidar,
                                                            UdpSink sink);

  /// Sweep k's returns (ScanSimulator::sweep with a returns vector); sweeps must come in order.
  /// Writes every packet whose columns all lie before the next sweep.
  std::expected<void, std::string> add_sweep(std::size_t k,
                                             const std::vector<sim::RayReturn>& rays);
  /// Writes the packet in progress (columns after the last sweep carry no return).
  std::expected<void, std::string> finish();

  std::size_t data_packets() const { return data_packets_; }
  /// Returns whose range did not fit the 16-bit distance field (written as no return).
  std::size_t clamped_returns() const { return clamped_; }
  const drivers::hesai::Calibration& calibration() const { return calibration_; }
  double distance_unit_m() const;

 private:
  HesaiWireWriter(const sim::ScanSimulator& lidar, drivers::hesai::Calibration calibration,
                  UdpSink sink);
  /// Writes packet `packet_` and clears the block buffer for the next one.
  std::expected<void, std::string> emit_packet();
  StampNs column_time_ns(std::uint64_t column) const;

  const sim::ScanSimulator* lidar_;
  drivers::hesai::Calibration calibration_;
  UdpSink sink_;
  drivers::hesai::Xt32EncodePacket packet_data_;
  std::vector<std::uint8_t> bytes_;
  std::uint64_t packet_ = 0;  ///< index of the packet being filled
  std::size_t data_packets_ = 0;
  std::size_t clamped_ = 0;
  bool packet_has_returns_ = false;
};

}  // namespace liod::simwire
