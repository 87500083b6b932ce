#pragma once
/// @file imu_assembler.hpp
/// CAN frames -> liod::ImuSample: pairs one angular-rate and one acceleration message that belong
/// to the same measurement. J1939 (ARI + ACCS from one source address) has no sequence number, so
/// the two are paired by receive time (within max_pair_gap_ns). Xsens groups frames by sample:
/// SampleTime / GroupCounter open a group, and the RateOfTurn + Acceleration of that group form the
/// sample (with the device's 10 kHz sample time when present). Frames whose stamp is missing or
/// earlier than the previous frame's are dropped, never passed on with a wrong stamp; messages left
/// without partner are counted.
///
/// Thread-safety: one assembler per frame stream, not thread-safe; no allocation after
/// construction.

#include <cstdint>
#include <optional>

#include "liod/drivers/can/can_frame.hpp"
#include "liod/drivers/can/j1939.hpp"
#include "liod/drivers/can/xsens_can.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::can {

enum class CanImuProtocol : std::uint8_t { kJ1939, kXsens };

/// How the J1939 axes map to the IMU frame's x, y, z.
enum class J1939AxisOrder : std::uint8_t {
  /// x, y, z = payload slots 1, 2, 3 (ARI pitch, roll, yaw; ACCS lateral, longitudinal, vertical):
  /// the X/Y/Z labels of the Aceinna OpenIMU documentation.
  kPayloadSlots,
  /// x = roll rate / longitudinal, y = pitch rate / lateral, z = yaw rate / vertical.
  kVehicle,
};

struct CanImuAssemblerConfig {
  CanImuProtocol protocol = CanImuProtocol::kJ1939;
  /// Pair only messages at most this far apart [ns]; Xsens: the span of one group.
  StampNs max_pair_gap_ns = 5'000'000;
  // J1939
  std::optional<std::uint8_t> j1939_source_address;  ///< accept only this sender (default: any)
  J1939AxisOrder j1939_axis_order = J1939AxisOrder::kPayloadSlots;
  // Xsens
  XsensCanIds xsens_ids;
  bool xsens_high_rate = false;  ///< use RateOfTurnHR / AccelerationHR instead of the normal ones
};

/// One IMU sample from CAN.
struct CanImuSample {
  /// stamp_ns: receive time of the first frame of the pair/group [ns, host clock of the frames];
  /// gyro [rad/s] and accel [m/s^2] in the IMU frame; saturated from range limits / clip flags.
  ImuSample imu;
  std::optional<std::uint32_t> device_ticks_10khz;  ///< Xsens SampleTime of the group
  std::optional<std::uint16_t> group_counter;       ///< Xsens GroupCounter of the group
  std::uint8_t source_address = 0;                  ///< J1939 sender (0 for Xsens)
};

/// Counters since construction. Every frame offered lands in exactly one of ignored, malformed,
/// invalid_value, unstamped, non_monotonic or accepted.
struct CanImuCounters {
  std::uint64_t frames = 0;         ///< frames offered
  std::uint64_t ignored = 0;        ///< identifiers / senders not configured, remote/error frames
  std::uint64_t malformed = 0;      ///< payload too short or otherwise undecodable
  std::uint64_t invalid_value = 0;  ///< J1939 error / not-available / reserved values
  std::uint64_t unstamped = 0;      ///< frame without a receive time
  std::uint64_t non_monotonic = 0;  ///< stamp earlier than the previous accepted frame's
  std::uint64_t accepted = 0;
  std::uint64_t unpaired_rate = 0;   ///< rate messages without an acceleration partner
  std::uint64_t unpaired_accel = 0;  ///< acceleration messages without a rate partner
  std::uint64_t samples = 0;
  std::uint64_t device_errors = 0;    ///< Xsens Error messages
  std::uint64_t device_warnings = 0;  ///< Xsens Warning messages
};

class CanImuAssembler {
 public:
  explicit CanImuAssembler(const CanImuAssemblerConfig& config);

  /// Offers one frame; returns the sample it completes, if any.
  std::optional<CanImuSample> push(const CanFrame& frame);

  /// End of stream: a pending half pair is counted as unpaired and discarded.
  void flush();

  [[nodiscard]] const CanImuCounters& counters() const { return counters_; }
  [[nodiscard]] const CanImuAssemblerConfig& config() const { return config_; }

 private:
  struct Pending {
    bool valid = false;
    StampNs stamp_ns = 0;
    std::uint8_t source_address = 0;
    Eigen::Vector3d value = Eigen::Vector3d::Zero();
    bool at_limit = false;
  };
  struct XsensGroup {
    bool open = false;
    bool emitted = false;
    StampNs first_ns = 0;
    std::optional<std::uint32_t> ticks;
    std::optional<std::uint16_t> counter;
    std::optional<std::uint32_t> status;
  };

  std::optional<CanImuSample> push_j1939(const CanFrame& frame);
  std::optional<CanImuSample> push_xsens(const CanFrame& frame);
  bool accept_stamp(const CanFrame& frame);
  std::optional<CanImuSample> try_pair();
  void drop_pending();
  void close_group();

  CanImuAssemblerConfig config_;
  CanImuCounters counters_;
  StampNs last_ns_ = 0;
  bool have_last_ = false;
  Pending rate_;
  Pending accel_;
  XsensGroup group_;
};

}  // namespace liod::drivers::can
