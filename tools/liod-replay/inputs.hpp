#pragma once
/// @file inputs.hpp
/// liod-replay's inputs as one stream of events in arrival order: a liod-sim recording directory
/// (PCD sweeps + imu.csv), or a pcap recording decoded by liod's own drivers with the sensor's
/// clock as every stamp.

#include <deque>
#include <expected>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "liod/bag/ros_messages.hpp"
#include "liod/config/config.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/scan.hpp"

namespace liod::tools {

struct InputEvent {
  enum class Kind { kScan, kImu };
  Kind kind = Kind::kImu;
  LidarScan scan;
  ImuSample imu;
  /// When the datum was received: a pcap's capture time of the datagram that completed it [ns
  /// since the epoch]; 0 = unknown (a recording directory, an external IMU log).
  HostRealNs received_ns = 0;
};

class InputSource {
 public:
  virtual ~InputSource() = default;
  /// The next event; false at the end of the input.
  virtual bool next(InputEvent& out) = 0;
  /// Sweeps the input holds (a recording directory) or produced so far (pcap).
  [[nodiscard]] virtual std::size_t scans() const = 0;
  /// What the input's reader counted (decoder and file counters), for the stats file.
  [[nodiscard]] virtual nlohmann::json stats() const = 0;
};

/// A ROS bag's topics and cloud time convention (--lidar-topic, --imu-topic, --cloud-time-field,
/// --cloud-time-unit); empty: chosen from the bag (bag_input.hpp).
struct BagInputOptions {
  std::string lidar_topic;
  std::string imu_topic;
  bag::CloudOptions cloud;
};

/// Opens a recording directory, a .pcap / .pcapng file or a ROS bag (bag_input.hpp). For pcap input
/// the sensor comes from the config's lidar section, and an Ouster's extrinsic may be taken from
/// its metadata (cfg is updated; `note` receives a line for the log). With `imu_input` (an external
/// IMU log, see external_imu.hpp) its samples replace the input's own IMU (imu.csv, or the LiDAR's
/// built-in IMU packets), merged in arrival order before each sweep.
std::expected<std::unique_ptr<InputSource>, std::string> open_input(
    const std::filesystem::path& path, config::LiodConfig& cfg, std::string& note,
    const std::filesystem::path& imu_input = {}, const BagInputOptions& bag_options = {});

}  // namespace liod::tools
