#pragma once
/// @file xbus_log.hpp
/// IMU samples -> an Xbus byte log of MTData2 messages, as an MTi would stream them (for the
/// simulator, e.g. liod-sim writing an external-IMU recording, and for tests). The samples'
/// stamp_ns is taken as device time: SampleTimeFine = stamp_ns / 100 us modulo 2^32.
/// Not thread-safe (one writer per log); write() does not allocate.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/types/imu_sample.hpp"

namespace liod::drivers::xsens {

struct XbusLogOptions {
  Precision precision = Precision::kFloat32;  ///< of Acceleration and RateOfTurn
  bool with_status_word = true;  ///< saturated samples set the inertial clip bits and bit 19
  bool with_increments = false;  ///< also DeltaV / DeltaQ over `increment_interval_s`
  double increment_interval_s = 0.0025;
  std::uint16_t first_packet_counter = 0;
};

class XbusLogWriter {
 public:
  explicit XbusLogWriter(XbusLogOptions options = {});
  /// Bytes of one complete MTData2 message for `sample` written to `out`; 0 when `out` is small.
  [[nodiscard]] std::size_t write(const ImuSample& sample, std::span<std::uint8_t> out);
  /// Largest message write() produces [bytes].
  [[nodiscard]] static constexpr std::size_t max_message_bytes() { return 160; }

 private:
  XbusLogOptions options_;
  std::uint16_t counter_;
};

/// The whole log of `samples` (allocates the returned buffer).
[[nodiscard]] std::vector<std::uint8_t> encode_xbus_log(std::span<const ImuSample> samples,
                                                        const XbusLogOptions& options = {});

}  // namespace liod::drivers::xsens
