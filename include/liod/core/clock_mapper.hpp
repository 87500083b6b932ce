#pragma once
/// @file clock_mapper.hpp
/// Maps a device clock (Xsens SampleTimeFine ticks, CAN counters, LiDAR packet time) onto the
/// host clock from pairs (device ticks, host receive time), one per sample. Pure: time is always
/// an input, nothing here reads a clock. Receive times are HostRealNs (the daemon's and the
/// recordings' receive clock, liod/types/stamp.hpp), placed stamps MappedNs on that clock.
///
/// Model. With the device clock d (ns since the current epoch) and the host receive time h,
///     h = h0 + d + (a + b d) + delay,   delay >= 0,
/// where a + b d is the offset (b: drift, the skew) and delay is the receive latency above its
/// minimum (USB/serial/kernel scheduling jitter, always positive). The minimum-delay envelope
/// is the line a + b d that lies below every point y = h - h0 - d and is as high as possible on
/// average: the linear programme of S. B. Moon, P. Skelly, D. Towsley, "Estimation and removal
/// of clock skew from network delay measurements", IEEE INFOCOM 1999,
///     minimise  sum_i (y_i - a - b x_i)   subject to  y_i >= a + b x_i  for all i,
/// whose optimum is the edge of the lower convex hull of the points above the mean of x
/// (sum_i (y_i - a - b x_i) = n (mean(y) - (a + b mean(x))): maximise the line at mean(x)); the
/// hull approach is that of L. Zhang, Z. Liu, C. H. Xia, "Clock synchronization algorithms for
/// network measurements", IEEE INFOCOM 2002. The fit runs on the minimum-delay sample of each
/// bucket (bucket_ns of device time) over a sliding window of window_buckets buckets, so it
/// follows a slowly changing drift and costs O(window) per bucket.
///
/// A sample is mapped to h0 + d + a + b d - fixed_latency_ns: its device time on the host clock
/// plus the minimum latency, which no timing measurement can separate from the offset (give it
/// as fixed_latency_ns when known).
///
/// Bad input. Duplicates (same device stamp), non-monotonic stamps (device time going back),
/// samples whose arrival disagrees with the model (later than max_delay_ns above the envelope,
/// or earlier than it by more than early_tolerance_ns) are dropped and counted. When at least
/// jump_confirm_samples consecutive disagreeing samples agree with one another (device and host
/// steps equal within max_delay_ns) and span jump_confirm_ns of host time (a device clock reset,
/// a host clock step; a burst of late samples after a stall spans none), a clock jump is
/// declared: the model restarts at the confirming sample and warms up again. A device step
/// longer than the fit window (bucket_ns x window_buckets) restarts the model too (it would be
/// extrapolated too far). A placed stamp is never later than host_receive_ns - fixed_latency_ns
/// (a sample cannot have happened after it arrived). Gaps (device steps longer than gap_factor x
/// expected_period_ns) are counted; the sample after a gap is placed normally. A sample is only
/// ever placed by a model with at least warmup_buckets complete buckets of its own epoch: never a
/// wrong stamp, but the first warmup_buckets x bucket_ns after start or after a jump are dropped
/// (kWarmingUp).
///
/// Not thread-safe (one owner: the device thread). No allocation after construction.

#include <cstddef>
#include <cstdint>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "liod/types/stamp.hpp"

namespace liod {

struct ClockMapperConfig {
  double tick_ns = 1.0;             ///< device clock period [ns per tick]; SampleTimeFine: 100'000
  std::uint64_t wrap_ticks = 0;     ///< counter modulus (2^32 for SampleTimeFine); 0: no wrap
  StampNs bucket_ns = 250'000'000;  ///< device time per envelope bucket [ns]
  std::size_t window_buckets = 64;  ///< buckets in the sliding fit window
  std::size_t warmup_buckets = 2;   ///< complete buckets before samples are placed
  double max_skew_ppm = 1000.0;     ///< drift estimates are clamped to +-this [ppm]
  StampNs max_delay_ns = 50'000'000;       ///< arrival later than the envelope by more: suspect
  StampNs early_tolerance_ns = 1'000'000;  ///< arrival earlier than the envelope by more: suspect
  std::size_t jump_confirm_samples = 5;    ///< consecutive consistent suspects for a jump ...
  StampNs jump_confirm_ns = 200'000'000;   ///< ... spanning this much host time (not a burst)
  StampNs expected_period_ns = 0;          ///< nominal sample period; 0 disables gap detection
  double gap_factor = 1.5;                 ///< device step > gap_factor x period: a gap
  StampNs fixed_latency_ns = 0;            ///< known minimum receive latency, subtracted [ns]
};

enum class ClockMapStatus {
  kPlaced,        ///< host_ns is valid
  kWarmingUp,     ///< the model of this epoch is not ready yet: dropped
  kDuplicate,     ///< same device stamp as the previous sample: dropped
  kNonMonotonic,  ///< device stamp before the previous one: dropped
  kSuspect,       ///< arrival disagrees with the model (late, early, or an unconfirmed jump)
};

const char* to_string(ClockMapStatus status);

struct ClockMapResult {
  ClockMapStatus status = ClockMapStatus::kWarmingUp;
  MappedNs host_ns = 0;     ///< the sample's time on the host clock; valid when placed() [ns]
  bool gap = false;         ///< a gap in device time preceded this sample
  bool clock_jump = false;  ///< a jump was confirmed at this sample; the model restarted
  bool placed() const { return status == ClockMapStatus::kPlaced; }
};

/// samples = placed + warming_up + duplicates + non_monotonic + suspect (one status each).
struct ClockMapperCounters {
  std::uint64_t samples = 0;
  std::uint64_t placed = 0;
  std::uint64_t warming_up = 0;
  std::uint64_t duplicates = 0;
  std::uint64_t non_monotonic = 0;
  std::uint64_t suspect = 0;
  std::uint64_t gaps = 0;
  std::uint64_t clock_jumps = 0;
  std::uint64_t wraps = 0;  ///< device counter wrap-arounds unwrapped
};

/// A point of the delay envelope: x = device time [ns], y = host minus device time [ns], both
/// relative to the epoch's origin.
struct EnvelopePoint {
  double x = 0.0;
  double y = 0.0;
};

/// y = intercept + slope x.
struct EnvelopeLine {
  double intercept = 0.0;  ///< [ns]
  double slope = 0.0;      ///< skew (host per device minus 1), dimensionless
  double at(double x) const { return intercept + slope * x; }
};

/// The Moon et al. LP over `points` (sorted by strictly increasing x), with |slope| <=
/// max_abs_slope: the lower-hull edge above mean(x), or the bounding slope through the lowest
/// point when that edge is steeper. One point: slope 0 through it. `hull_scratch` must hold
/// points.size() elements. Empty input: nullopt.
std::optional<EnvelopeLine> fit_lower_envelope(std::span<const EnvelopePoint> points,
                                               std::span<EnvelopePoint> hull_scratch,
                                               double max_abs_slope);

class ClockMapper {
 public:
  /// Checks the configuration; the error names the key, its value and what is allowed.
  static std::expected<ClockMapper, std::string> create(const ClockMapperConfig& config);

  /// Maps one sample: `device_ticks` the device's raw stamp (wrapping at wrap_ticks when set),
  /// `host_receive_ns` the host time the sample was received [ns].
  ClockMapResult map(std::uint64_t device_ticks, HostRealNs host_receive_ns);

  /// Maps a device stamp with the current model without feeding it (e.g. a scan's end, which
  /// has no receive time of its own). nullopt while warming up, or when the stamp is farther
  /// than the fit window (bucket_ns x window_buckets) from the last accepted sample.
  std::optional<MappedNs> to_host(std::uint64_t device_ticks) const;

  /// Forgets the model (the next sample starts a new epoch); counters are kept.
  void reset();

  const ClockMapperCounters& counters() const { return counters_; }
  /// The current drift estimate: device clock rate relative to the host's, minus 1 [ppm]
  /// (positive when the device clock runs fast); nullopt while warming up.
  std::optional<double> skew_ppm() const;
  const ClockMapperConfig& config() const { return config_; }

 private:
  explicit ClockMapper(const ClockMapperConfig& config);

  /// Unwrapped ticks of a raw stamp: the last accepted one plus the signed (shortest) step.
  std::int64_t unwrap(std::uint64_t device_ticks) const;
  void start_epoch(std::int64_t ext_ticks, StampNs host_ns);
  double device_ns_since_epoch(std::int64_t ext_ticks) const;
  void add_to_bucket(double x, double y);
  void refit();
  /// Feeds a sample that disagrees with the model; true when it confirms a clock jump.
  bool note_suspect(std::int64_t ext_ticks, StampNs host_ns);
  /// Restarts the epoch at an accepted sample (a jump or a long gap) and adds it.
  void restart_at(std::uint64_t raw, std::int64_t ext_ticks, StampNs host_ns);

  ClockMapperConfig config_;
  ClockMapperCounters counters_;

  // Device counter unwrapping.
  bool have_last_ = false;
  std::uint64_t last_raw_ = 0;
  std::int64_t last_ext_ = 0;  ///< unwrapped ticks of the last accepted sample

  // Epoch: origin of x and y.
  std::int64_t epoch_ticks_ = 0;
  StampNs epoch_host_ns_ = 0;

  // Envelope buckets (a ring of window_buckets points, oldest first from window_start_).
  std::vector<EnvelopePoint> window_;
  std::size_t window_start_ = 0;
  std::size_t window_size_ = 0;
  std::int64_t bucket_index_ = 0;
  bool bucket_open_ = false;
  EnvelopePoint bucket_min_;
  std::size_t buckets_closed_ = 0;
  std::vector<EnvelopePoint> fit_points_;
  std::vector<EnvelopePoint> hull_;
  std::optional<EnvelopeLine> line_;

  // Jump confirmation: the run of consecutive suspects consistent with one another.
  std::size_t suspect_run_ = 0;
  std::int64_t suspect_ext_ = 0;
  StampNs suspect_host_ns_ = 0;
  StampNs suspect_first_host_ns_ = 0;
  double epoch_min_y_ = 0.0;  ///< lowest y of the epoch (the warm-up's late check)
};

}  // namespace liod
