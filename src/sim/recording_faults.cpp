#include "liod/sim/recording_faults.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <utility>

namespace liod::sim {

StampNs PacketGrid::group_time_ns(std::uint64_t group) const {
  return first_ns +
         static_cast<StampNs>(std::llround(static_cast<double>(group) * group_period_ns));
}

StampNs PacketGrid::packet_begin_ns(std::uint64_t packet) const {
  return group_time_ns(packet * groups_per_packet);
}

StampNs PacketGrid::packet_end_ns(std::uint64_t packet) const {
  return group_time_ns((packet + 1) * groups_per_packet);
}

StampNs PacketGrid::packet_last_firing_end_ns(std::uint64_t packet) const {
  return group_time_ns((packet + 1) * groups_per_packet - 1) + max_beam_offset_ns + 1;
}

std::expected<PacketLoss, std::string> PacketLoss::create(const PacketLossConfig& config,
                                                          const PacketGrid& grid,
                                                          std::uint64_t packets) {
  const double p = config.probability;
  if (!(p >= 0.0 && p < 1.0)) {
    return std::unexpected("packet loss probability " + std::to_string(p) + ": allowed 0 <= p < 1");
  }
  const double mean = config.mean_burst_packets;
  if (mean != 0.0 && !(mean >= 1.0 && std::isfinite(mean))) {
    return std::unexpected("mean burst length " + std::to_string(mean) +
                           " packets: allowed 0 (independent losses) or >= 1");
  }
  if (mean != 0.0 && p / (mean * (1.0 - p)) > 1.0) {
    return std::unexpected(
        "a loss fraction of " + std::to_string(p) + " cannot have bursts as short as " +
        std::to_string(mean) +
        " packets on average: allowed mean >= p / (1 - p) = " + std::to_string(p / (1.0 - p)));
  }
  if (grid.groups_per_packet == 0 || !(grid.group_period_ns > 0.0)) {
    return std::unexpected(std::string("packet grid without packets"));
  }
  for (const TimeWindow& w : config.outages) {
    if (w.duration_ns <= 0) return std::unexpected(std::string("an outage of no duration"));
  }
  PacketLoss loss(config, grid);
  loss.random_.assign(packets, false);
  if (p > 0.0) {
    std::mt19937_64 rng(config.seed ^ 0x5041434B4C4F5353ULL);  // "PACKLOSS"
    std::uniform_real_distribution<double> u(0.0, 1.0);
    if (mean == 0.0) {
      for (std::uint64_t k = 0; k < packets; ++k) loss.random_[k] = u(rng) < p;
    } else {
      const double to_good = 1.0 / mean;
      const double to_bad = p / (mean * (1.0 - p));
      bool bad = u(rng) < p;  // the chain starts in its stationary distribution
      for (std::uint64_t k = 0; k < packets; ++k) {
        loss.random_[k] = bad;
        bad = bad ? !(u(rng) < to_good) : u(rng) < to_bad;
      }
    }
  }
  return loss;
}

PacketLossCause PacketLoss::cause(std::uint64_t packet) const {
  if (!config_.outages.empty()) {
    const StampNs a = grid_.packet_begin_ns(packet);
    const StampNs b = grid_.packet_last_firing_end_ns(packet);
    for (const TimeWindow& w : config_.outages) {
      if (w.overlaps(a, b)) return PacketLossCause::kOutage;
    }
  }
  if (packet < random_.size() && random_[packet]) return PacketLossCause::kRandom;
  return PacketLossCause::kNone;
}

PacketLoss::Summary PacketLoss::summary() const {
  Summary s;
  std::uint64_t run = 0;
  for (std::uint64_t k = 0; k < random_.size(); ++k) {
    const PacketLossCause c = cause(k);
    if (c == PacketLossCause::kNone) {
      run = 0;
      continue;
    }
    (c == PacketLossCause::kRandom ? s.random : s.outage) += 1;
    if (run == 0) ++s.runs;
    ++run;
    s.longest_run = std::max(s.longest_run, run);
  }
  return s;
}

std::vector<ImuSample> drop_imu_windows(std::span<const ImuSample> samples,
                                        std::span<const TimeWindow> windows,
                                        StampNs clock_offset_ns,
                                        std::vector<std::size_t>* dropped) {
  if (dropped != nullptr) dropped->assign(windows.size(), 0);
  std::vector<ImuSample> out;
  out.reserve(samples.size());
  for (const ImuSample& s : samples) {
    bool keep = true;
    for (std::size_t w = 0; w < windows.size(); ++w) {
      if (windows[w].contains(s.stamp_ns - clock_offset_ns)) {
        keep = false;
        if (dropped != nullptr) ++(*dropped)[w];
      }
    }
    if (keep) out.push_back(s);
  }
  return out;
}

ImuDelays imu_host_delays(std::span<const ImuSample> samples, const ImuDelayConfig& config) {
  ImuDelays out;
  out.delay_ns.reserve(samples.size());
  std::mt19937_64 rng(config.seed ^ 0x494D5544454C4159ULL);  // "IMUDELAY"
  std::normal_distribution<double> normal(0.0, 1.0);
  StampNs last_arrival = 0;
  double sum = 0.0;
  double sum2 = 0.0;
  for (std::size_t i = 0; i < samples.size(); ++i) {
    const double j = std::clamp(normal(rng), -3.0, 3.0) * config.jitter_s;
    StampNs d = std::max<StampNs>(0, from_seconds(config.delay_s + j));
    if (i > 0 && samples[i].stamp_ns + d < last_arrival) {
      d = last_arrival - samples[i].stamp_ns;
      ++out.raised;
    }
    last_arrival = samples[i].stamp_ns + d;
    out.delay_ns.push_back(d);
    const double ds = to_seconds(d);
    sum += ds;
    sum2 += ds * ds;
    out.min_s = i == 0 ? ds : std::min(out.min_s, ds);
    out.max_s = i == 0 ? ds : std::max(out.max_s, ds);
  }
  if (!samples.empty()) {
    const auto n = static_cast<double>(samples.size());
    out.mean_s = sum / n;
    out.stddev_s = std::sqrt(std::max(0.0, sum2 / n - out.mean_s * out.mean_s));
  }
  return out;
}

Eigen::Isometry3d ExtrinsicPerturbation::apply(const Eigen::Isometry3d& T_imu_lidar) const {
  Eigen::Isometry3d T = T_imu_lidar;
  T.linear() = Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix() * T_imu_lidar.linear();
  T.translation() = T_imu_lidar.translation() + distance_m * direction;
  return T;
}

ExtrinsicPerturbation draw_extrinsic_perturbation(double angle_rad, double distance_m,
                                                  std::uint64_t seed) {
  std::mt19937_64 rng(seed ^ 0x4558545245525221ULL);  // "EXTRERR!"
  std::normal_distribution<double> normal(0.0, 1.0);
  auto unit = [&]() {
    for (;;) {
      const Eigen::Vector3d v(normal(rng), normal(rng), normal(rng));
      if (v.norm() > 1e-6) return Eigen::Vector3d(v.normalized());
    }
  };
  ExtrinsicPerturbation e;
  e.axis = unit();
  e.angle_rad = angle_rad;
  e.direction = unit();
  e.distance_m = distance_m;
  return e;
}

}  // namespace liod::sim
