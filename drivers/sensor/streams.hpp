#pragma once
/// @file streams.hpp
/// Private: the per-vendor LidarStream constructors behind make_lidar_stream(), and helpers they
/// share. Not installed.

#include <cstdint>
#include <expected>
#include <memory>
#include <optional>
#include <string>

#include "liod/drivers/push_status.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"

namespace liod::drivers::sensor::detail {

using StreamResult = std::expected<std::unique_ptr<LidarStream>, std::string>;

/// Velodyne and Hesai send their data to UDP 2368 by default; Velodyne position packets always
/// go to 8308.
inline constexpr std::uint16_t kVelodyneHesaiDataPort = 2368;
inline constexpr std::uint16_t kVelodynePositionPort = 8308;

/// A Velodyne's ports: spec.lidar_port or 2368, and the fixed position port (none when the data
/// were configured onto it; --imu-port has no meaning here).
inline StreamPorts velodyne_ports(const SensorSpec& spec) {
  StreamPorts ports;
  ports.lidar = spec.lidar_port.value_or(kVelodyneHesaiDataPort);
  if (ports.lidar != kVelodynePositionPort) ports.position = kVelodynePositionPort;
  return ports;
}

StreamResult make_ouster_stream(const KnownModel& model, const SensorSpec& spec);
StreamResult make_velodyne_stream(const KnownModel& model, const SensorSpec& spec);
/// lidar.model auto (see make_lidar_stream).
StreamResult make_auto_stream(const SensorSpec& spec);
#ifdef LIOD_HAVE_HESAI
StreamResult make_hesai_stream(const KnownModel& model, const SensorSpec& spec);
#endif
#ifdef LIOD_HAVE_LIVOX
StreamResult make_livox_stream(const KnownModel& model, const SensorSpec& spec);
#endif

/// Upper case without '-', '_' and spaces ("OS-1-64" and "os1_64" both give "OS164").
std::string normalize_model_name(std::string_view name);

/// The common counters as the first entries of a stats() list.
void append_common(const CommonCounters& c, std::vector<Counter>& out);

/// Counts one emitted sweep into `c`.
void count_sweep(CommonCounters& c, const LidarScan& scan, const SweepInfo& info);

/// Hands the sweeps a stream takes out of its assembler to the sink, each counted in the common
/// counters and numbered in emission order. Lives for one push() or flush().
class SweepEmitter {
 public:
  SweepEmitter(CommonCounters& counters, LidarScan& scan, Sink& sink)
      : counters_(counters), scan_(scan), sink_(sink) {}

  /// Where the assembler puts the sweep to emit next.
  [[nodiscard]] LidarScan& scan() { return scan_; }
  /// Sweeps the stream emitted before this one.
  [[nodiscard]] std::uint64_t emitted() const { return counters_.sweeps; }
  /// Emits scan() as the next sweep.
  void emit(bool complete, std::optional<std::uint32_t> frame_id = std::nullopt);

 private:
  CommonCounters& counters_;
  LidarScan& scan_;
  Sink& sink_;
};

/// Counts one push() result into `c` and returns it (not for drops: see count_drop).
PushResult count_push(CommonCounters& c, PushResult r);

/// Counts one malformed or dropped datagram with its reason into `c`; returns its PushResult.
PushResult count_drop(CommonCounters& c, DropReason reason);

/// Counts a scan assembler's verdict on one lidar packet into `c` and returns its PushResult: a
/// malformed packet with the reason `reason_of` gives for the decoder's status, duplicates and
/// reordered packets as dropped, the rest as kLidar.
template <typename Status>
PushResult count_lidar(CommonCounters& c, const PushStatus<Status>& s,
                       DropReason (*reason_of)(Status)) {
  switch (s.verdict) {
    case PacketVerdict::kMalformed:
      return count_drop(c, reason_of(s.packet));
    case PacketVerdict::kDuplicate:
      return count_drop(c, DropReason::kDuplicate);
    case PacketVerdict::kReordered:
      return count_drop(c, DropReason::kReordered);
    case PacketVerdict::kAccepted:
      break;
  }
  return count_push(c, PushResult::kLidar);
}

/// An error when `path` is empty or not a readable regular file, naming `what` and the model.
std::expected<void, std::string> require_file(const std::string& path, std::string_view what,
                                              std::string_view model);

}  // namespace liod::drivers::sensor::detail
