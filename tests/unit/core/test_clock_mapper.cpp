// ClockMapper against simulated clocks (known offset, drift and exponential receive jitter) and
// the envelope fit against a brute-force solution of its linear programme.
//
// Error bound. With n samples per bucket and exponential excess delay of mean mu, a bucket's
// minimum has excess ~ Exp(mu / n): it exceeds 10 mu / n with probability e^-10. The envelope
// passes through two such minima (hull vertices, usually the lowest ones of the window), and a
// sample is mapped by extrapolating at most about one support spacing beyond them, which can at
// most double the support points' excess. Hence in steady state |error| <= 20 mu / n (+ 1 us of
// rounding), i.e. 61 us for mu = 300 us at 400 Hz with 0.25 s buckets: 5x smaller than the mean
// error of the raw receive time (mu), whose p99 (4.6 mu = 1.4 ms) is 23x larger. During the first
// buckets of an epoch no drift estimate exists yet, so a bucket's least-delayed sample is chosen
// on y = h - d alone, which can prefer a sample with up to |drift| x bucket_ns more delay: the
// bound for samples placed shortly after a (re)start adds that term (12.5 us at 50 ppm).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include "liod/core/clock_mapper.hpp"

namespace liod {
namespace {

struct Sample {
  std::uint64_t ticks = 0;  ///< what the device reports
  StampNs host_rx_ns = 0;   ///< when the host received it
  StampNs truth_ns = 0;     ///< the sample's true time on the host clock
};

struct SimSpec {
  double skew_ppm = 50.0;           ///< device clock rate minus 1 (device runs fast when > 0)
  double tick_ns = 100'000.0;       ///< SampleTimeFine: 10 kHz
  std::uint64_t period_ticks = 25;  ///< 400 Hz
  std::uint64_t tick0 = 123'456;
  std::uint64_t wrap = 0;
  StampNs host0_ns = 1'700'000'000'000'000'000;  ///< epoch-scale host clock
  StampNs min_latency_ns = 500'000;
  double mean_jitter_ns = 300'000.0;
  double duration_s = 60.0;
  std::uint64_t seed = 1;
};

/// Samples every period_ticks device ticks; the device clock runs at (1 + skew) of the host's.
std::vector<Sample> simulate(const SimSpec& s) {
  std::mt19937_64 rng(s.seed);
  std::exponential_distribution<double> jitter(1.0 / s.mean_jitter_ns);
  std::vector<Sample> out;
  const double period_ns = static_cast<double>(s.period_ticks) * s.tick_ns;
  const auto n = static_cast<std::size_t>(s.duration_s * 1e9 / period_ns);
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint64_t dticks = k * s.period_ticks;
    const double t_ns = static_cast<double>(dticks) * s.tick_ns / (1.0 + s.skew_ppm * 1e-6);
    Sample smp;
    smp.ticks = s.tick0 + dticks;
    if (s.wrap != 0) smp.ticks %= s.wrap;
    smp.truth_ns = s.host0_ns + static_cast<StampNs>(std::llround(t_ns));
    smp.host_rx_ns = smp.truth_ns + s.min_latency_ns + static_cast<StampNs>(jitter(rng));
    out.push_back(smp);
  }
  return out;
}

ClockMapperConfig config_for(const SimSpec& s) {
  ClockMapperConfig c;
  c.tick_ns = s.tick_ns;
  c.wrap_ticks = s.wrap;
  c.fixed_latency_ns = s.min_latency_ns;
  c.expected_period_ns = static_cast<StampNs>(static_cast<double>(s.period_ticks) * s.tick_ns);
  return c;
}

/// Steady-state bound (see the top of the file).
double steady_bound_ns(const SimSpec& s, const ClockMapperConfig& c) {
  const double period_ns = static_cast<double>(s.period_ticks) * s.tick_ns;
  const double n = static_cast<double>(c.bucket_ns) / period_ns;
  return 20.0 * s.mean_jitter_ns / n + 1'000.0;
}

/// Bound for every placed sample, the first ones after a (re)start included.
double bound_ns(const SimSpec& s, const ClockMapperConfig& c) {
  return steady_bound_ns(s, c) + std::abs(s.skew_ppm) * 1e-6 * static_cast<double>(c.bucket_ns);
}

struct RunStats {
  std::size_t placed = 0;
  double max_abs_err_ns = 0.0;
  std::size_t max_err_index = 0;  ///< sample index of the largest error
  double rms_err_ns = 0.0;
  double steady_max_abs_err_ns = 0.0;  ///< from 2 s after the first sample on
  double mean_raw_err_ns = 0.0;        ///< receive time minus truth (what no mapping would give)
  StampNs first_placed_truth_ns = 0;
  std::vector<ClockMapStatus> status;
};

RunStats run(ClockMapper& m, const std::vector<Sample>& samples) {
  RunStats r;
  double sq = 0.0;
  double raw = 0.0;
  for (const Sample& s : samples) {
    const ClockMapResult res = m.map(s.ticks, s.host_rx_ns);
    r.status.push_back(res.status);
    raw += static_cast<double>(s.host_rx_ns - s.truth_ns);
    if (!res.placed()) continue;
    if (r.placed == 0) r.first_placed_truth_ns = s.truth_ns;
    ++r.placed;
    const double e = static_cast<double>(res.host_ns - s.truth_ns);
    sq += e * e;
    if (s.truth_ns - samples.front().truth_ns > 2 * kNsPerSecond) {
      r.steady_max_abs_err_ns = std::max(r.steady_max_abs_err_ns, std::abs(e));
    }
    if (std::abs(e) > r.max_abs_err_ns) {
      r.max_abs_err_ns = std::abs(e);
      r.max_err_index = r.status.size() - 1;
    }
  }
  if (r.placed > 0) r.rms_err_ns = std::sqrt(sq / static_cast<double>(r.placed));
  r.mean_raw_err_ns = raw / static_cast<double>(samples.size());
  return r;
}

ClockMapper make(const ClockMapperConfig& c) {
  auto m = ClockMapper::create(c);
  EXPECT_TRUE(m.has_value()) << m.error();
  return std::move(*m);
}

TEST(ClockMapper, KnownOffsetDriftAndJitter) {
  for (const double skew_ppm : {50.0, -50.0, 0.0, 300.0}) {
    SimSpec spec;
    spec.skew_ppm = skew_ppm;
    spec.seed = 7 + static_cast<std::uint64_t>(skew_ppm + 1000);
    const auto samples = simulate(spec);
    const ClockMapperConfig cfg = config_for(spec);
    ClockMapper m = make(cfg);
    const RunStats r = run(m, samples);
    const double bound = bound_ns(spec, cfg);
    std::printf(
        "skew %+.0f ppm: %zu/%zu placed, max |err| %.1f us at sample %zu (bound %.1f us), "
        "after 2 s %.1f us (bound %.1f us), rms %.1f us; raw receive error mean %.1f us; skew "
        "estimate %.2f ppm\n",
        skew_ppm, r.placed, samples.size(), r.max_abs_err_ns * 1e-3, r.max_err_index, bound * 1e-3,
        r.steady_max_abs_err_ns * 1e-3, steady_bound_ns(spec, cfg) * 1e-3, r.rms_err_ns * 1e-3,
        r.mean_raw_err_ns * 1e-3, m.skew_ppm().value_or(-1e9));
    EXPECT_LE(r.max_abs_err_ns, bound) << "skew " << skew_ppm;
    EXPECT_LE(r.steady_max_abs_err_ns, steady_bound_ns(spec, cfg)) << "skew " << skew_ppm;
    EXPECT_GT(r.mean_raw_err_ns, 0.5 * spec.mean_jitter_ns);  // the jitter was really there
    ASSERT_TRUE(m.skew_ppm().has_value());
    EXPECT_NEAR(*m.skew_ppm(), skew_ppm, 2.0);
    // Only the warm-up (2 buckets of 0.25 s = 200 samples) is dropped.
    const std::size_t warmup = 2 * 100;
    EXPECT_EQ(r.placed, samples.size() - warmup);
    EXPECT_EQ(r.status.front(), ClockMapStatus::kWarmingUp);
    EXPECT_GE(r.first_placed_truth_ns - samples.front().truth_ns, 2 * cfg.bucket_ns * 99 / 100);
    const ClockMapperCounters& c = m.counters();
    EXPECT_EQ(c.samples, samples.size());
    EXPECT_EQ(c.placed + c.warming_up, c.samples);
    // to_host() of a device stamp 0.1 s past the last sample (no receive time of its own).
    SimSpec ahead = spec;
    ahead.duration_s = spec.duration_s + 0.2;
    const auto more = simulate(ahead);
    const Sample& future = more[samples.size() + 40];
    const auto mapped = m.to_host(future.ticks);
    ASSERT_TRUE(mapped.has_value());
    EXPECT_LE(std::abs(static_cast<double>(*mapped - future.truth_ns)), bound);
    EXPECT_EQ(c.clock_jumps + c.duplicates + c.non_monotonic + c.suspect + c.gaps, 0U);
  }
}

// A LiDAR-like clock in nanoseconds at 1 kHz with heavier jitter (mean 1 ms).
TEST(ClockMapper, NanosecondClockHeavyJitter) {
  SimSpec spec;
  spec.tick_ns = 1.0;
  spec.period_ticks = 1'000'000;
  spec.tick0 = 5'000'000'000'000ULL;
  spec.skew_ppm = -80.0;
  spec.mean_jitter_ns = 1'000'000.0;
  spec.duration_s = 40.0;
  spec.seed = 3;
  const auto samples = simulate(spec);
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));
  EXPECT_GT(r.placed, samples.size() * 95 / 100);
  EXPECT_NEAR(m.skew_ppm().value_or(0.0), -80.0, 2.0);
}

// SampleTimeFine is a 32-bit counter: it wraps after 4.97 days; start just before the wrap.
TEST(ClockMapper, CounterWrapIsUnwrapped) {
  SimSpec spec;
  spec.wrap = 1ULL << 32;
  spec.tick0 = spec.wrap - 100'000;  // wraps after 10 s
  spec.duration_s = 30.0;
  const auto samples = simulate(spec);
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_EQ(m.counters().wraps, 1U);
  EXPECT_EQ(m.counters().clock_jumps, 0U);
  EXPECT_EQ(m.counters().non_monotonic, 0U);
  EXPECT_EQ(r.placed, samples.size() - 200);
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));
}

/// The samples of `a` up to `t_s` and those of `b` after it.
std::vector<Sample> splice(const std::vector<Sample>& a, const std::vector<Sample>& b,
                           std::size_t at) {
  std::vector<Sample> out(a.begin(), a.begin() + static_cast<std::ptrdiff_t>(at));
  out.insert(out.end(), b.begin() + static_cast<std::ptrdiff_t>(at), b.end());
  return out;
}

// The device restarts (power cycle): its counter starts again near 0 while the host goes on.
TEST(ClockMapper, DeviceClockResetIsDetectedAndRecovered) {
  SimSpec spec;
  spec.duration_s = 40.0;
  const auto before = simulate(spec);
  const std::size_t at = 8'000;  // 20 s
  auto after = before;
  for (std::size_t k = at; k < after.size(); ++k) after[k].ticks = 1'000 + (k - at) * 25;
  const auto samples = splice(before, after, at);
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_EQ(m.counters().clock_jumps, 1U);
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));  // no placed sample has a wrong stamp
  // Placement resumes within confirmation (0.2 s) plus warm-up (0.5 s) plus a margin.
  std::size_t first_after = 0;
  for (std::size_t k = at; k < r.status.size(); ++k) {
    if (r.status[k] == ClockMapStatus::kPlaced) {
      first_after = k;
      break;
    }
  }
  ASSERT_GT(first_after, at);
  EXPECT_LT(first_after - at, static_cast<std::size_t>(1.0 * 400));
  EXPECT_GT(m.counters().non_monotonic, 0U);
}

// The host clock steps (NTP) by +2 s and by -2 s: the mapping follows the new host time.
TEST(ClockMapper, HostClockStepIsDetectedAndRecovered) {
  for (const StampNs step_ns : {StampNs{2'000'000'000}, StampNs{-2'000'000'000}}) {
    SimSpec spec;
    spec.duration_s = 40.0;
    auto samples = simulate(spec);
    const std::size_t at = 8'000;
    for (std::size_t k = at; k < samples.size(); ++k) {
      samples[k].host_rx_ns += step_ns;
      samples[k].truth_ns += step_ns;
    }
    const ClockMapperConfig cfg = config_for(spec);
    ClockMapper m = make(cfg);
    const RunStats r = run(m, samples);
    EXPECT_EQ(m.counters().clock_jumps, 1U) << step_ns;
    EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg)) << step_ns;
    EXPECT_GT(r.placed, samples.size() - 200 - 400) << step_ns;
  }
}

TEST(ClockMapper, DuplicatesAreCountedAndDropped) {
  SimSpec spec;
  spec.duration_s = 20.0;
  const auto clean = simulate(spec);
  std::vector<Sample> samples;
  std::size_t dups = 0;
  for (std::size_t k = 0; k < clean.size(); ++k) {
    samples.push_back(clean[k]);
    if (k % 100 == 50) {
      Sample again = clean[k];
      again.host_rx_ns += 200'000;  // the same message delivered again, a little later
      samples.push_back(again);
      ++dups;
    }
  }
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_EQ(m.counters().duplicates, dups);
  EXPECT_EQ(std::count(r.status.begin(), r.status.end(), ClockMapStatus::kDuplicate),
            static_cast<std::ptrdiff_t>(dups));
  EXPECT_EQ(r.placed, clean.size() - 200);
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));
}

// Two samples delivered out of order: k + 1 arrives first (k is missing then: a gap), k arrives
// just after it and is dropped as non-monotonic (never placed out of order).
TEST(ClockMapper, NonMonotonicStampsAreCountedAndDropped) {
  SimSpec spec;
  spec.duration_s = 20.0;
  auto samples = simulate(spec);
  std::size_t swaps = 0;
  for (std::size_t k = 1'000; k + 1 < samples.size(); k += 200) {
    std::swap(samples[k], samples[k + 1]);
    samples[k + 1].host_rx_ns = std::max(samples[k + 1].host_rx_ns, samples[k].host_rx_ns + 10'000);
    ++swaps;
  }
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_EQ(m.counters().non_monotonic, swaps);
  EXPECT_EQ(m.counters().gaps, swaps);
  EXPECT_EQ(m.counters().clock_jumps, 0U);
  EXPECT_EQ(r.placed, samples.size() - 200 - swaps);
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));
}

// The host stalls for 120 ms (USB buffering): the queued samples arrive together. The late ones
// are dropped as suspect, not mistaken for a clock jump; the others are placed correctly.
TEST(ClockMapper, StallBurstIsNotAClockJump) {
  SimSpec spec;
  spec.duration_s = 20.0;
  auto samples = simulate(spec);
  const std::size_t at = 4'000;
  const StampNs release = samples[at + 48].host_rx_ns;  // 48 samples = 120 ms
  for (std::size_t k = at; k < at + 48; ++k) samples[k].host_rx_ns = release;
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_EQ(m.counters().clock_jumps, 0U);
  EXPECT_GT(m.counters().suspect, 0U);
  EXPECT_LT(m.counters().suspect, 48U);  // those delayed by less than max_delay_ns are placed
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));
}

TEST(ClockMapper, GapsAreCountedAndLongGapsRestart) {
  SimSpec spec;
  spec.duration_s = 60.0;
  const auto clean = simulate(spec);
  std::vector<Sample> samples;
  for (std::size_t k = 0; k < clean.size(); ++k) {
    const bool short_gap = k >= 4'000 && k < 4'800;  // 2 s missing (shorter than the window)
    const bool long_gap = k >= 8'000 && k < 16'000;  // 20 s missing (longer than the window)
    if (!short_gap && !long_gap) samples.push_back(clean[k]);
  }
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  const RunStats r = run(m, samples);
  EXPECT_EQ(m.counters().gaps, 2U);
  EXPECT_EQ(m.counters().clock_jumps, 0U);
  EXPECT_EQ(r.placed, samples.size() - 2 * 200);  // warm-up at the start and after the long gap
  EXPECT_LE(r.max_abs_err_ns, bound_ns(spec, cfg));
}

TEST(ClockMapper, ToHostNeedsAModelAndNearbyStamps) {
  SimSpec spec;
  spec.duration_s = 5.0;
  const auto samples = simulate(spec);
  const ClockMapperConfig cfg = config_for(spec);
  ClockMapper m = make(cfg);
  EXPECT_FALSE(m.to_host(samples[0].ticks).has_value());
  for (std::size_t k = 0; k < 100; ++k) (void)m.map(samples[k].ticks, samples[k].host_rx_ns);
  EXPECT_FALSE(m.to_host(samples[99].ticks).has_value());  // still warming up
  for (std::size_t k = 100; k < samples.size(); ++k) {
    (void)m.map(samples[k].ticks, samples[k].host_rx_ns);
  }
  const auto near = m.to_host(samples[1'000].ticks);
  ASSERT_TRUE(near.has_value());
  EXPECT_LE(std::abs(static_cast<double>(*near - samples[1'000].truth_ns)), bound_ns(spec, cfg));
  // 60 s beyond the last sample: farther than the 16 s window.
  EXPECT_FALSE(m.to_host(samples.back().ticks + 600'000).has_value());
}

// Random garbage (any ticks, any receive times): never a crash, every sample gets exactly one
// status, and no placed stamp is later than its arrival.
TEST(ClockMapper, GarbageInputIsCountedNeverPlacedAfterArrival) {
  for (const std::uint64_t wrap : {std::uint64_t{1} << 32, std::uint64_t{0}}) {
    std::mt19937_64 rng(11 + wrap);
    ClockMapperConfig cfg;
    cfg.tick_ns = 100'000.0;
    cfg.wrap_ticks = wrap;
    cfg.fixed_latency_ns = 100'000;
    ClockMapper m = make(cfg);
    std::uniform_int_distribution<int> kind(0, 999);  // rare garbage, so that epochs form
    std::uint64_t ticks = 1'000;
    StampNs host = 1'000'000'000;
    std::size_t after_arrival = 0;
    std::size_t placed = 0;
    std::size_t extreme = 0;
    for (int i = 0; i < 200'000; ++i) {
      const int k = kind(rng);
      if (k == 0) {
        ticks = rng();  // anything, the full 64-bit range without a wrap
      } else if (k == 1) {
        host += static_cast<StampNs>(rng() % 4'000'000'000ULL) - 2'000'000'000;  // host steps
      } else if (k == 2 && wrap == 0) {
        // An absurd receive time near the int64 limits (must not overflow anything).
        (void)m.map(rng(), static_cast<StampNs>(rng()));
        ++extreme;
      } else if (k < 12) {
        // duplicate: the same ticks again
      } else if (k < 20) {
        ticks -= rng() % 50;  // steps back
      } else {
        ticks += 25;
      }
      host += 2'500'000;
      const StampNs rx = host + static_cast<StampNs>(rng() % 3'000'000);  // delay jitter
      const ClockMapResult r = m.map(ticks, rx);
      if (r.placed()) ++placed;
      if (r.placed() && r.host_ns > rx - cfg.fixed_latency_ns) ++after_arrival;
    }
    EXPECT_EQ(after_arrival, 0U) << "wrap " << wrap;
    const ClockMapperCounters& c = m.counters();
    EXPECT_EQ(c.samples, 200'000U + extreme);
    EXPECT_EQ(c.placed + c.warming_up + c.duplicates + c.non_monotonic + c.suspect, c.samples);
    EXPECT_GE(c.placed, placed);
    // A garbage stamp or host step every ~500 samples costs a jump confirmation and a warm-up
    // (0.7 s = 280 samples): still a good part of the stream must be placed.
    EXPECT_GT(placed, 50'000U) << "wrap " << wrap;
    EXPECT_GT(c.duplicates, 0U);
    EXPECT_GT(c.non_monotonic, 0U);
    EXPECT_GT(c.suspect, 0U);
    EXPECT_GT(c.clock_jumps, 0U);
  }
}

TEST(ClockMapper, RejectsBadConfigNamingTheKey) {
  ClockMapperConfig c;
  c.tick_ns = 0.0;
  auto m = ClockMapper::create(c);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("tick_ns"), std::string::npos);
  c = {};
  c.window_buckets = 1;
  m = ClockMapper::create(c);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("window_buckets"), std::string::npos);
  c = {};
  c.gap_factor = 0.5;
  m = ClockMapper::create(c);
  ASSERT_FALSE(m.has_value());
  EXPECT_NE(m.error().find("gap_factor"), std::string::npos);
}

// --- The envelope fit against an exhaustive solution of the LP --------------------------------

/// sum of residuals y_i - line(x_i), or +inf when the line is above a point or too steep.
double lp_objective(const std::vector<EnvelopePoint>& pts, double a, double b, double max_slope) {
  if (std::abs(b) > max_slope * (1.0 + 1e-12)) return std::numeric_limits<double>::infinity();
  double sum = 0.0;
  for (const EnvelopePoint& p : pts) {
    const double r = p.y - (a + b * p.x);
    if (r < -1e-6 * (1.0 + std::abs(p.y))) return std::numeric_limits<double>::infinity();
    sum += r;
  }
  return sum;
}

/// The LP optimum lies at a vertex of its feasible set in (a, b): two active constraints, each
/// "line through point i" or "slope at a bound". Try every such vertex.
double brute_force_optimum(const std::vector<EnvelopePoint>& pts, double max_slope) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < pts.size(); ++i) {
    for (std::size_t j = i + 1; j < pts.size(); ++j) {
      const double b = (pts[j].y - pts[i].y) / (pts[j].x - pts[i].x);
      best = std::min(best, lp_objective(pts, pts[i].y - b * pts[i].x, b, max_slope));
    }
    for (const double b : {-max_slope, max_slope}) {
      best = std::min(best, lp_objective(pts, pts[i].y - b * pts[i].x, b, max_slope));
    }
  }
  return best;
}

TEST(EnvelopeFit, MatchesBruteForceLp) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> dx(0.1, 3.0);
  std::exponential_distribution<double> excess(1.0);
  std::uniform_real_distribution<double> slope_d(-0.5, 0.5);
  std::size_t bounded = 0;
  for (int trial = 0; trial < 2'000; ++trial) {
    const std::size_t n = 2 + static_cast<std::size_t>(trial % 8);
    const double slope = slope_d(rng);
    const double max_slope = trial % 3 == 0 ? 0.1 : 10.0;  // every third: the bound may bite
    std::vector<EnvelopePoint> pts;
    double x = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      x += dx(rng);
      pts.push_back({x, 5.0 + slope * x + excess(rng)});
    }
    std::vector<EnvelopePoint> hull(n);
    const auto line = fit_lower_envelope(pts, hull, max_slope);
    ASSERT_TRUE(line.has_value());
    const double got = lp_objective(pts, line->intercept, line->slope, max_slope);
    const double want = brute_force_optimum(pts, max_slope);
    ASSERT_TRUE(std::isfinite(got)) << "trial " << trial << ": fitted line infeasible";
    EXPECT_NEAR(got, want, 1e-9 * (1.0 + want)) << "trial " << trial << " n " << n;
    if (std::abs(line->slope) >= max_slope * (1.0 - 1e-12)) ++bounded;
  }
  EXPECT_GT(bounded, 50U);  // the slope bound was exercised
}

TEST(EnvelopeFit, EdgeCases) {
  std::vector<EnvelopePoint> hull(4);
  EXPECT_FALSE(fit_lower_envelope({}, hull, 1.0).has_value());
  const std::vector<EnvelopePoint> one{{3.0, 7.0}};
  const auto l1 = fit_lower_envelope(one, hull, 1.0);
  ASSERT_TRUE(l1.has_value());
  EXPECT_DOUBLE_EQ(l1->at(3.0), 7.0);
  // Collinear points: the line through them.
  const std::vector<EnvelopePoint> line{{0.0, 1.0}, {1.0, 1.5}, {2.0, 2.0}, {3.0, 2.5}};
  const auto l2 = fit_lower_envelope(line, hull, 1.0);
  ASSERT_TRUE(l2.has_value());
  EXPECT_NEAR(l2->slope, 0.5, 1e-12);
  EXPECT_NEAR(l2->intercept, 1.0, 1e-12);
}

}  // namespace
}  // namespace liod
