#include "liod/core/clock_mapper.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace liod {

const char* to_string(ClockMapStatus status) {
  switch (status) {
    case ClockMapStatus::kPlaced:
      return "placed";
    case ClockMapStatus::kWarmingUp:
      return "warming_up";
    case ClockMapStatus::kDuplicate:
      return "duplicate";
    case ClockMapStatus::kNonMonotonic:
      return "non_monotonic";
    case ClockMapStatus::kSuspect:
      return "suspect";
  }
  return "unknown";
}

namespace {

/// z component of (a - o) x (b - o): > 0 when o -> a -> b turns left (counter-clockwise).
double cross(const EnvelopePoint& o, const EnvelopePoint& a, const EnvelopePoint& b) {
  return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
}

/// a - b and a + b with two's-complement wrap-around instead of overflow (garbage stamps).
std::int64_t wrapping_sub(std::int64_t a, std::int64_t b) {
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(a) - static_cast<std::uint64_t>(b));
}
std::int64_t wrapping_add(std::int64_t a, std::int64_t b) {
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(a) + static_cast<std::uint64_t>(b));
}

std::string bad(const char* key, const std::string& value, const char* allowed) {
  return std::string("clock_mapper.") + key + " = " + value + ": " + allowed;
}

}  // namespace

std::optional<EnvelopeLine> fit_lower_envelope(std::span<const EnvelopePoint> points,
                                               std::span<EnvelopePoint> hull_scratch,
                                               double max_abs_slope) {
  const std::size_t n = points.size();
  if (n == 0 || hull_scratch.size() < n) return std::nullopt;
  if (n == 1) return EnvelopeLine{points[0].y, 0.0};
  // Lower hull, Andrew's monotone chain (points already sorted by x).
  std::size_t m = 0;
  double sum_x = 0.0;
  for (const EnvelopePoint& p : points) {
    sum_x += p.x;
    while (m >= 2 && cross(hull_scratch[m - 2], hull_scratch[m - 1], p) <= 0.0) --m;
    hull_scratch[m++] = p;
  }
  const double mean_x = sum_x / static_cast<double>(n);
  // The hull edge above mean(x) maximises the line at mean(x) (Moon et al. 1999).
  std::size_t k = 0;
  while (k + 2 < m && hull_scratch[k + 1].x < mean_x) ++k;
  const EnvelopePoint& a = hull_scratch[k];
  const EnvelopePoint& b = hull_scratch[k + 1];
  double slope = (b.y - a.y) / (b.x - a.x);
  if (std::abs(slope) <= max_abs_slope) return EnvelopeLine{a.y - slope * a.x, slope};
  // The value at mean(x) is concave in the slope: beyond the bound, the bound is optimal, with
  // the highest intercept that keeps the line below every point.
  slope = std::clamp(slope, -max_abs_slope, max_abs_slope);
  double intercept = std::numeric_limits<double>::infinity();
  for (const EnvelopePoint& p : points) intercept = std::min(intercept, p.y - slope * p.x);
  return EnvelopeLine{intercept, slope};
}

std::expected<ClockMapper, std::string> ClockMapper::create(const ClockMapperConfig& c) {
  if (!(std::isfinite(c.tick_ns) && c.tick_ns > 0.0)) {
    return std::unexpected(bad("tick_ns", std::to_string(c.tick_ns), "must be finite and > 0"));
  }
  if (c.wrap_ticks == 1) return std::unexpected(bad("wrap_ticks", "1", "must be 0 (none) or >= 2"));
  if (c.bucket_ns <= 0) {
    return std::unexpected(bad("bucket_ns", std::to_string(c.bucket_ns), "must be > 0"));
  }
  if (c.window_buckets < 2) {
    return std::unexpected(bad("window_buckets", std::to_string(c.window_buckets), "must be >= 2"));
  }
  if (c.warmup_buckets < 1 || c.warmup_buckets > c.window_buckets) {
    return std::unexpected(
        bad("warmup_buckets", std::to_string(c.warmup_buckets), "must be in [1, window_buckets]"));
  }
  if (!(std::isfinite(c.max_skew_ppm) && c.max_skew_ppm >= 0.0 && c.max_skew_ppm <= 1e5)) {
    return std::unexpected(
        bad("max_skew_ppm", std::to_string(c.max_skew_ppm), "must be in [0, 100000]"));
  }
  if (c.max_delay_ns <= 0) {
    return std::unexpected(bad("max_delay_ns", std::to_string(c.max_delay_ns), "must be > 0"));
  }
  if (c.early_tolerance_ns < 0) {
    return std::unexpected(
        bad("early_tolerance_ns", std::to_string(c.early_tolerance_ns), "must be >= 0"));
  }
  if (c.jump_confirm_samples < 1) {
    return std::unexpected(bad("jump_confirm_samples", "0", "must be >= 1"));
  }
  if (c.jump_confirm_ns < 0) {
    return std::unexpected(
        bad("jump_confirm_ns", std::to_string(c.jump_confirm_ns), "must be >= 0"));
  }
  if (c.expected_period_ns < 0) {
    return std::unexpected(
        bad("expected_period_ns", std::to_string(c.expected_period_ns), "must be >= 0"));
  }
  if (!(std::isfinite(c.gap_factor) && c.gap_factor > 1.0)) {
    return std::unexpected(bad("gap_factor", std::to_string(c.gap_factor), "must be > 1"));
  }
  if (c.fixed_latency_ns < 0) {
    return std::unexpected(
        bad("fixed_latency_ns", std::to_string(c.fixed_latency_ns), "must be >= 0"));
  }
  return ClockMapper(c);
}

ClockMapper::ClockMapper(const ClockMapperConfig& config)
    : config_(config),
      window_(config.window_buckets),
      fit_points_(config.window_buckets),
      hull_(config.window_buckets) {}

void ClockMapper::reset() {
  have_last_ = false;
  window_size_ = 0;
  window_start_ = 0;
  bucket_open_ = false;
  buckets_closed_ = 0;
  line_.reset();
  suspect_run_ = 0;
}

std::optional<double> ClockMapper::skew_ppm() const {
  if (!line_) return std::nullopt;
  // slope = host per device - 1, so device per host - 1 = 1 / (1 + slope) - 1.
  return (1.0 / (1.0 + line_->slope) - 1.0) * 1e6;
}

double ClockMapper::device_ns_since_epoch(std::int64_t ext_ticks) const {
  return static_cast<double>(wrapping_sub(ext_ticks, epoch_ticks_)) * config_.tick_ns;
}

void ClockMapper::start_epoch(std::int64_t ext_ticks, StampNs host_ns) {
  epoch_ticks_ = ext_ticks;
  epoch_host_ns_ = host_ns;
  window_size_ = 0;
  window_start_ = 0;
  bucket_open_ = false;
  buckets_closed_ = 0;
  line_.reset();
  suspect_run_ = 0;
  epoch_min_y_ = 0.0;
}

void ClockMapper::restart_at(std::uint64_t raw, std::int64_t ext_ticks, StampNs host_ns) {
  have_last_ = true;
  last_raw_ = raw;
  last_ext_ = ext_ticks;
  start_epoch(ext_ticks, host_ns);
  add_to_bucket(0.0, 0.0);
}

void ClockMapper::add_to_bucket(double x, double y) {
  epoch_min_y_ = std::min(epoch_min_y_, y);
  const auto index =
      static_cast<std::int64_t>(std::floor(x / static_cast<double>(config_.bucket_ns)));
  if (bucket_open_ && index == bucket_index_) {
    // The least-delayed sample of the bucket: compare delays with the current drift removed
    // (with a drift s, y alone would favour the bucket's end by up to s x bucket_ns).
    const double s = line_ ? line_->slope : 0.0;
    if (y - s * x < bucket_min_.y - s * bucket_min_.x) bucket_min_ = EnvelopePoint{x, y};
    return;
  }
  if (bucket_open_) {  // a later bucket: close the current one into the window
    const std::size_t cap = window_.size();
    if (window_size_ < cap) {
      window_[(window_start_ + window_size_) % cap] = bucket_min_;
      ++window_size_;
    } else {
      window_[window_start_] = bucket_min_;
      window_start_ = (window_start_ + 1) % cap;
    }
    ++buckets_closed_;
    refit();
  }
  bucket_open_ = true;
  bucket_index_ = index;
  bucket_min_ = EnvelopePoint{x, y};
}

void ClockMapper::refit() {
  if (buckets_closed_ < config_.warmup_buckets) return;
  const std::size_t cap = window_.size();
  for (std::size_t i = 0; i < window_size_; ++i) {
    fit_points_[i] = window_[(window_start_ + i) % cap];
  }
  line_ = fit_lower_envelope(std::span<const EnvelopePoint>(fit_points_.data(), window_size_),
                             hull_, config_.max_skew_ppm * 1e-6);
}

bool ClockMapper::note_suspect(std::int64_t ext_ticks, StampNs host_ns) {
  bool consistent = false;
  if (suspect_run_ > 0) {
    const double dd = static_cast<double>(wrapping_sub(ext_ticks, suspect_ext_)) * config_.tick_ns;
    const double dh = static_cast<double>(wrapping_sub(host_ns, suspect_host_ns_));
    consistent = dd > 0.0 && std::abs(dh - dd) <= static_cast<double>(config_.max_delay_ns);
  }
  if (consistent) {
    ++suspect_run_;
  } else {
    suspect_run_ = 1;
    suspect_first_host_ns_ = host_ns;
  }
  suspect_ext_ = ext_ticks;
  suspect_host_ns_ = host_ns;
  return suspect_run_ >= config_.jump_confirm_samples &&
         wrapping_sub(host_ns, suspect_first_host_ns_) >= config_.jump_confirm_ns;
}

std::int64_t ClockMapper::unwrap(std::uint64_t device_ticks) const {
  std::int64_t delta = 0;
  if (config_.wrap_ticks != 0) {
    const std::uint64_t w = config_.wrap_ticks;
    const std::uint64_t fwd = (device_ticks % w + w - last_raw_ % w) % w;
    delta = fwd > w / 2 ? -static_cast<std::int64_t>(w - fwd) : static_cast<std::int64_t>(fwd);
  } else {
    delta = static_cast<std::int64_t>(device_ticks - last_raw_);
  }
  return wrapping_add(last_ext_, delta);
}

std::optional<MappedNs> ClockMapper::to_host(std::uint64_t device_ticks) const {
  if (!have_last_ || !line_) return std::nullopt;
  const std::int64_t ext = unwrap(device_ticks);
  const double window_ns =
      static_cast<double>(config_.bucket_ns) * static_cast<double>(config_.window_buckets);
  if (std::abs(static_cast<double>(wrapping_sub(ext, last_ext_)) * config_.tick_ns) > window_ns) {
    return std::nullopt;  // too far from the data: the model would be extrapolated too far
  }
  const double x = device_ns_since_epoch(ext);
  return wrapping_sub(wrapping_add(epoch_host_ns_, std::llround(x + line_->at(x))),
                      config_.fixed_latency_ns);
}

ClockMapResult ClockMapper::map(std::uint64_t device_ticks, HostRealNs host_receive_ns) {
  ClockMapResult result;
  ++counters_.samples;
  if (!have_last_) {
    const auto ext = config_.wrap_ticks != 0
                         ? static_cast<std::int64_t>(device_ticks % config_.wrap_ticks)
                         : static_cast<std::int64_t>(device_ticks);
    restart_at(device_ticks, ext, host_receive_ns);
    ++counters_.warming_up;
    return result;
  }
  // Unwrap: the signed step from the last accepted raw stamp.
  const std::int64_t ext = unwrap(device_ticks);
  const std::int64_t delta = wrapping_sub(ext, last_ext_);
  if (delta == 0) {
    ++counters_.duplicates;
    result.status = ClockMapStatus::kDuplicate;
    return result;
  }
  auto confirm_jump = [&] {
    ++counters_.clock_jumps;
    restart_at(device_ticks, ext, host_receive_ns);
    ++counters_.warming_up;
    result.status = ClockMapStatus::kWarmingUp;
    result.clock_jump = true;
    return result;
  };
  if (delta < 0) {
    if (note_suspect(ext, host_receive_ns)) return confirm_jump();
    ++counters_.non_monotonic;
    result.status = ClockMapStatus::kNonMonotonic;
    return result;
  }
  if (config_.wrap_ticks != 0 &&
      device_ticks % config_.wrap_ticks < last_raw_ % config_.wrap_ticks) {
    ++counters_.wraps;
  }
  const double step_ns = static_cast<double>(delta) * config_.tick_ns;
  if (config_.expected_period_ns > 0 &&
      step_ns > config_.gap_factor * static_cast<double>(config_.expected_period_ns)) {
    ++counters_.gaps;
    result.gap = true;
  }
  const double window_ns =
      static_cast<double>(config_.bucket_ns) * static_cast<double>(config_.window_buckets);
  if (step_ns > window_ns) {  // the model would be extrapolated too far: start over
    restart_at(device_ticks, ext, host_receive_ns);
    ++counters_.warming_up;
    result.status = ClockMapStatus::kWarmingUp;
    return result;
  }
  const double x = device_ns_since_epoch(ext);
  const double y = static_cast<double>(wrapping_sub(host_receive_ns, epoch_host_ns_)) - x;
  bool suspect = false;
  if (line_) {
    const double r = y - line_->at(x);
    suspect = r > static_cast<double>(config_.max_delay_ns) ||
              r < -static_cast<double>(config_.early_tolerance_ns);
  } else {
    // Warming up: only "late" can be judged (a lower minimum is simply the better estimate).
    suspect = y - epoch_min_y_ >
              static_cast<double>(config_.max_delay_ns) + config_.max_skew_ppm * 1e-6 * x;
  }
  if (suspect) {
    if (note_suspect(ext, host_receive_ns)) return confirm_jump();
    ++counters_.suspect;
    result.status = ClockMapStatus::kSuspect;
    return result;
  }
  suspect_run_ = 0;
  last_raw_ = device_ticks;
  last_ext_ = ext;
  add_to_bucket(x, y);
  if (!line_) {
    ++counters_.warming_up;
    result.status = ClockMapStatus::kWarmingUp;
    return result;
  }
  // Never later than the arrival: a sample below the envelope is its own better bound.
  const double offset = std::min(line_->at(x), y);
  result.host_ns = wrapping_sub(wrapping_add(epoch_host_ns_, std::llround(x + offset)),
                                config_.fixed_latency_ns);
  result.status = ClockMapStatus::kPlaced;
  ++counters_.placed;
  return result;
}

}  // namespace liod
