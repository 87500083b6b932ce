#pragma once
/// @file sample_stream.hpp
/// MTData2 payloads -> IMU samples with the device time: SampleTimeFine (100 us ticks) unwrapped
/// across its wrap, PacketCounter gaps, duplicates, non-monotonic device time and clock jumps
/// detected and counted. A sample is emitted only when its device time is consistent with the
/// stream; the mapping of device time to the host clock is done elsewhere (ClockMapper), so this
/// class reads no clock: the host receive stamp is an input carried alongside.
/// Not thread-safe: one SampleStream per device, used by its driver thread.

#include <cstdint>
#include <optional>
#include <string_view>

#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/types/imu_sample.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::xsens {

inline constexpr std::int64_t kTicksPerSecond = 10'000;  ///< SampleTimeFine rate [Hz]
inline constexpr StampNs kNsPerTick = 100'000;

/// One Xsens sample. imu.stamp_ns is the device time [ns] = device_ticks * 100 us (device clock,
/// not the host's); host_receive_ns is the host clock when the bytes were read.
struct XsensImuSample {
  ImuSample imu;                   ///< S frame (= liod IMU frame), m/s^2 and rad/s
  std::int64_t device_ticks = 0;   ///< unwrapped SampleTimeFine [100 us] within clock_epoch
  std::uint32_t clock_epoch = 0;   ///< +1 each time the device clock had to be re-anchored
  HostRealNs host_receive_ns = 0;  ///< host receive time [ns] (the caller's clock: realtime)
  std::uint16_t packet_counter = 0;
  bool has_packet_counter = false;
  std::uint32_t status_word = 0;  ///< 0 when the packet carried none
  bool from_increments = false;   ///< accel/gyro derived from DeltaV/DeltaQ
};

struct SampleStreamOptions {
  /// Configured output rate [Hz]; 0 = unknown (then only the forward-jump limit applies and
  /// DeltaV/DeltaQ cannot be turned into rates).
  double nominal_rate_hz = 0.0;
  /// SampleTimeFine modulus: 2^32 by default.
  std::uint64_t wrap_ticks = 1ULL << 32U;
  /// Without a nominal rate or PacketCounter: a forward step above this is a clock jump [ticks].
  std::int64_t max_forward_jump_ticks = kTicksPerSecond;
  /// With rate and PacketCounter: tolerated |dt - dcounter * period| as a fraction of the period
  /// (at least 2 ticks, which covers rates whose period is not a whole number of ticks).
  double period_tolerance = 0.5;
  /// Consecutive mutually consistent samples after a jump/backward step before the device
  /// clock is re-anchored (a device reset or a genuine clock jump).
  int reanchor_after = 3;
  /// Use DeltaV / DeltaQ * rate when Acceleration / RateOfTurn are absent (needs the rate).
  bool derive_from_increments = true;
};

enum class SampleVerdict : std::uint8_t {
  kAccepted,
  kDuplicate,       ///< same SampleTimeFine or PacketCounter as the previous sample
  kNonMonotonic,    ///< device time went backwards (not a wrap)
  kClockJump,       ///< device time inconsistent with the counter step / forward-jump limit
  kNoTime,          ///< no SampleTimeFine in the packet: cannot be placed in time
  kNoInertialData,  ///< neither Acceleration+RateOfTurn nor usable DeltaV+DeltaQ
};
[[nodiscard]] std::string_view to_string(SampleVerdict v);

struct SampleStreamCounters {
  std::uint64_t accepted = 0;
  std::uint64_t lost_packets = 0;  ///< packets missing according to PacketCounter (or time)
  std::uint64_t gap_events = 0;    ///< accepted samples that followed a gap
  std::uint64_t duplicates = 0;
  std::uint64_t non_monotonic = 0;
  std::uint64_t clock_jumps = 0;
  std::uint64_t reanchors = 0;  ///< device clock re-anchored (clock_epoch incremented)
  std::uint64_t wraps = 0;      ///< SampleTimeFine wrap-arounds passed
  std::uint64_t no_time = 0;
  std::uint64_t no_inertial = 0;
  std::uint64_t saturated = 0;  ///< accepted samples with an inertial clip flag
};

class SampleStream {
 public:
  explicit SampleStream(SampleStreamOptions options = {});

  /// Classifies one decoded packet; fills `out` only when the verdict is kAccepted.
  [[nodiscard]] SampleVerdict push(const MtData2& packet, HostRealNs host_receive_ns,
                                   XsensImuSample& out);

  /// Forget the stream history (e.g. after the device was re-opened); counters are kept.
  void restart();

  [[nodiscard]] const SampleStreamCounters& counters() const { return counters_; }
  [[nodiscard]] const SampleStreamOptions& options() const { return options_; }

 private:
  struct Anchor {
    std::uint32_t raw_ticks = 0;
    std::optional<std::uint16_t> counter;
  };
  /// Signed device-time step from a to b [ticks], modulo the wrap.
  [[nodiscard]] std::int64_t step_ticks(std::uint32_t from, std::uint32_t to) const;
  [[nodiscard]] bool consistent(const Anchor& from, std::uint32_t raw,
                                std::optional<std::uint16_t> counter, std::int64_t dt) const;
  bool fill_inertial(const MtData2& packet, XsensImuSample& out) const;

  SampleStreamOptions options_;
  double period_ticks_ = 0.0;
  std::optional<Anchor> last_;
  std::int64_t last_unwrapped_ = 0;
  std::uint32_t epoch_ = 0;
  std::optional<Anchor> candidate_;
  int candidate_run_ = 0;
  SampleStreamCounters counters_;
};

}  // namespace liod::drivers::xsens
