#pragma once
/// @file recording.hpp
/// A recording directory, as liod-sim writes it and liod-replay reads it:
///
///   DIR/sim.json          every parameter, the seed, the extrinsic, summary figures
///   DIR/scans.csv         index,start_ns,end_ns,points,file  (one line per sweep; LiDAR clock)
///   DIR/scans/NNNNNN.pcd  binary PCD per sweep, fields x y z intensity t ring (t: s since start)
///   DIR/imu.csv           IMU samples on the IMU clock (see imu_csv.hpp)
///   DIR/groundtruth.tum   pose of the IMU frame in the world at IMU rate, LiDAR (true) clock
///   DIR/imu_bias.csv      true gyro and accel biases at each IMU sample (simulator only)

#include <expected>
#include <filesystem>
#include <string>
#include <vector>

#include "liod/types/scan.hpp"
#include "liod/types/stamp.hpp"

namespace liod::dataset {

struct ScanIndexEntry {
  std::size_t index = 0;
  StampNs start_ns = 0;
  StampNs end_ns = 0;
  std::size_t points = 0;
  std::string file;  ///< relative to the recording directory
};

/// Writes scans into DIR/scans/ and collects the index; close() writes scans.csv.
class ScanIndexWriter {
 public:
  /// Creates DIR and DIR/scans.
  static std::expected<ScanIndexWriter, std::string> create(const std::filesystem::path& dir);

  /// Writes sweep `scan` as DIR/scans/NNNNNN.pcd (NNNNNN = index) and records it.
  std::expected<void, std::string> write(std::size_t index, const LidarScan& scan);
  /// Writes DIR/scans.csv with the entries sorted by index.
  std::expected<void, std::string> close();

  const std::vector<ScanIndexEntry>& entries() const { return entries_; }

 private:
  std::filesystem::path dir_;
  std::vector<ScanIndexEntry> entries_;
};

/// Reads DIR/scans.csv. Errors name the file and line.
std::expected<std::vector<ScanIndexEntry>, std::string> read_scan_index(
    const std::filesystem::path& dir);

/// Reads one sweep with its stamps from the index entry.
std::expected<LidarScan, std::string> read_scan(const std::filesystem::path& dir,
                                                const ScanIndexEntry& entry);

}  // namespace liod::dataset
