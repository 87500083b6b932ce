#include "liod-sim/faults.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "liod/simwire/packet_grid.hpp"

namespace liod::tools {
namespace {

using setup::Cli;
using setup::CliError;
using setup::ToolFailure;

constexpr double kDeg = std::numbers::pi / 180.0;

/// A number as a user writes it ("4.1", "0.001").
std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", v);
  return buf;
}

/// Numbers separated by commas (and spaces); CliError when one is not a number.
std::vector<double> numbers(const std::string& option, const std::string& text) {
  std::vector<double> out;
  std::size_t i = 0;
  while (i < text.size()) {
    while (i < text.size() && (text[i] == ' ' || text[i] == ',')) ++i;
    if (i >= text.size()) break;
    double v = 0.0;
    const auto r = std::from_chars(text.data() + i, text.data() + text.size(), v);
    if (r.ec != std::errc() || !std::isfinite(v)) {
      throw CliError("--" + option + " '" + text + "': not numbers");
    }
    out.push_back(v);
    i = static_cast<std::size_t>(r.ptr - text.data());
  }
  return out;
}

/// Every START,DURATION pair of every --`option` value [s after start_ns], durations within
/// [min_s, max_s].
std::vector<sim::TimeWindow> parse_windows(const Cli& cli, const std::string& option, double min_s,
                                           double max_s, StampNs start_ns) {
  std::vector<sim::TimeWindow> out;
  for (const std::string& v : cli.all(option)) {
    const std::vector<double> n = numbers(option, v);
    if (n.empty() || n.size() % 2 != 0) {
      throw CliError("--" + option + " '" + v + "': needs START,DURATION pairs [s]");
    }
    for (std::size_t i = 0; i < n.size(); i += 2) {
      if (n[i] < 0.0) {
        throw CliError("--" + option + " '" + v + "': START " + num(n[i]) +
                       " s is before the recording's start: allowed >= 0");
      }
      if (n[i + 1] < min_s || n[i + 1] > max_s) {
        throw CliError("--" + option + " '" + v + "': DURATION " + num(n[i + 1]) +
                       " s is out of range: allowed " + num(min_s) + " to " + num(max_s) + " s");
      }
      out.push_back({start_ns + from_seconds(n[i]), from_seconds(n[i + 1])});
    }
  }
  return out;
}

void check_inside(const std::vector<sim::TimeWindow>& windows, const char* option, StampNs start_ns,
                  StampNs end_ns) {
  for (const sim::TimeWindow& w : windows) {
    if (w.start_ns >= end_ns) {
      throw CliError(
          std::string("--") + option + " window at " + num(to_seconds(w.start_ns - start_ns)) +
          " s starts after the recording's end (" + num(to_seconds(end_ns - start_ns)) + " s)");
    }
  }
}

nlohmann::json windows_json(const std::vector<sim::TimeWindow>& windows, StampNs start_ns) {
  nlohmann::json out = nlohmann::json::array();
  for (const sim::TimeWindow& w : windows) {
    out.push_back({{"start_s", to_seconds(w.start_ns - start_ns)},
                   {"duration_s", to_seconds(w.duration_ns)},
                   {"start_ns", w.start_ns},
                   {"end_ns", w.end_ns()}});
  }
  return out;
}

nlohmann::json vec_json(const Eigen::Vector3d& v) {
  return nlohmann::json::array({v.x(), v.y(), v.z()});
}

nlohmann::json pose_json(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return {{"translation_m", vec_json(T.translation())},
          {"rotation_wxyz", nlohmann::json::array({q.w(), q.x(), q.y(), q.z()})}};
}

/// Opens `path` for writing, or ends the run naming it.
std::FILE* open_for_writing(const std::filesystem::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw ToolFailure(1, path.string() + ": cannot create");
  return f;
}

void close_written(std::FILE* f, const std::filesystem::path& path) {
  if (std::fclose(f) != 0) throw ToolFailure(1, path.string() + ": write failed");
}

const char* cause_name(sim::PacketLossCause c) {
  return c == sim::PacketLossCause::kOutage ? "outage" : "random";
}

}  // namespace

std::vector<std::string> fault_option_names() {
  return {"packet-loss", "packet-loss-burst", "lidar-outage",   "imu-dropout",
          "imu-delay",   "imu-jitter",        "extrinsic-error"};
}

FaultFlags parse_faults(const Cli& cli, std::uint64_t seed, StampNs start_ns) {
  FaultFlags f;
  f.loss.seed = seed;
  f.loss.probability = cli.real("packet-loss", 0.0, 0.0, 0.9);
  if (cli.has("packet-loss-burst") && !cli.has("packet-loss")) {
    throw CliError("--packet-loss-burst needs --packet-loss P (the long-run loss fraction)");
  }
  f.loss.mean_burst_packets = cli.real("packet-loss-burst", 0.0, 1.0, 1e6);
  f.loss.outages = parse_windows(cli, "lidar-outage", 1e-3, 3600.0, start_ns);
  f.packet_loss = f.loss.probability > 0.0 || !f.loss.outages.empty();
  f.imu_dropouts = parse_windows(cli, "imu-dropout", 1e-3, 3600.0, start_ns);
  f.delay.seed = seed;
  f.delay.delay_s = cli.real("imu-delay", 0.0, 0.0, 1.0);
  f.delay.jitter_s = cli.real("imu-jitter", 0.0, 0.0, 0.1);
  f.imu_delay = cli.has("imu-delay") || cli.has("imu-jitter");
  if (cli.has("extrinsic-error")) {
    const std::vector<double> e = numbers("extrinsic-error", cli.str("extrinsic-error", ""));
    if (e.size() != 2) {
      throw CliError("--extrinsic-error '" + cli.str("extrinsic-error", "") +
                     "': needs DEG,M (rotation error in degrees, translation error in metres)");
    }
    if (e[0] < 0.0 || e[0] > 90.0) {
      throw CliError("--extrinsic-error: DEG " + num(e[0]) + " is out of range: allowed 0 to 90");
    }
    if (e[1] < 0.0 || e[1] > 1.0) {
      throw CliError("--extrinsic-error: M " + num(e[1]) + " is out of range: allowed 0 to 1");
    }
    f.extrinsic_error = true;
    f.extrinsic_error_rad = e[0] * kDeg;
    f.extrinsic_error_m = e[1];
  }
  return f;
}

AppliedFaults::AppliedFaults(const FaultFlags& flags, const sim::ScanSimulator& lidar,
                             std::span<const ImuSample> imu, StampNs clock_offset_ns,
                             StampNs start_ns, StampNs end_ns, const Eigen::Isometry3d& T_imu_lidar,
                             std::uint64_t seed)
    : flags_(flags), start_ns_(start_ns), imu_in_(imu.size()), T_true_(T_imu_lidar) {
  check_inside(flags.loss.outages, "lidar-outage", start_ns, end_ns);
  check_inside(flags.imu_dropouts, "imu-dropout", start_ns, end_ns);
  if (flags.packet_loss) {
    auto grid = simwire::lidar_packet_grid(lidar);
    if (!grid) throw CliError("--packet-loss / --lidar-outage: " + grid.error());
    auto loss =
        sim::PacketLoss::create(flags.loss, *grid, simwire::lidar_packet_count(lidar, *grid));
    if (!loss) throw CliError("--packet-loss: " + loss.error());
    loss_.emplace(std::move(*loss));
  }
  imu_ = sim::drop_imu_windows(imu, flags.imu_dropouts, clock_offset_ns, &imu_dropped_);
  if (flags.imu_delay) delays_ = sim::imu_host_delays(imu_, flags.delay);
  if (flags.extrinsic_error) {
    perturbation_ =
        sim::draw_extrinsic_perturbation(flags.extrinsic_error_rad, flags.extrinsic_error_m, seed);
    T_hint_ = perturbation_->apply(T_imu_lidar);
  }
}

std::size_t AppliedFaults::drop_lost_points(LidarScan& scan, std::vector<sim::RayReturn>& rays,
                                            std::vector<std::uint8_t>* labels) const {
  if (!loss_ || rays.size() != scan.points.size()) return 0;
  const bool with_labels = labels != nullptr && labels->size() == rays.size();
  std::size_t kept = 0;
  for (std::size_t i = 0; i < rays.size(); ++i) {
    if (loss_->group_lost(rays[i].group)) continue;
    scan.points[kept] = scan.points[i];
    rays[kept] = rays[i];
    if (with_labels) (*labels)[kept] = (*labels)[i];
    ++kept;
  }
  const std::size_t removed = rays.size() - kept;
  scan.points.resize(kept);
  rays.resize(kept);
  if (with_labels) labels->resize(kept);
  return removed;
}

void AppliedFaults::count_sweep(std::size_t lost_points, bool empty) {
  lost_points_ += lost_points;
  if (empty) ++empty_sweeps_;
}

void AppliedFaults::write_files(const std::filesystem::path& dir, bool ouster_metadata) const {
  if (loss_) {
    const auto path = dir / "lidar_lost_packets.csv";
    std::FILE* f = open_for_writing(path);
    std::fputs("packet,begin_ns,end_ns,cause\n", f);
    for (std::uint64_t k = 0; k < loss_->packets(); ++k) {
      const sim::PacketLossCause c = loss_->cause(k);
      if (c == sim::PacketLossCause::kNone) continue;
      std::fprintf(f, "%llu,%lld,%lld,%s\n", static_cast<unsigned long long>(k),
                   static_cast<long long>(loss_->grid().packet_begin_ns(k)),
                   static_cast<long long>(loss_->grid().packet_end_ns(k)), cause_name(c));
    }
    close_written(f, path);
  }
  if (delays_) {
    const auto path = dir / "imu_delay.csv";
    std::FILE* f = open_for_writing(path);
    std::fputs("stamp_ns,host_delay_ns\n", f);
    for (std::size_t i = 0; i < imu_.size(); ++i) {
      std::fprintf(f, "%lld,%lld\n", static_cast<long long>(imu_[i].stamp_ns),
                   static_cast<long long>(delays_->delay_ns[i]));
    }
    close_written(f, path);
  }
  if (perturbation_) {
    const auto path = dir / "extrinsic_hint.set";
    std::FILE* f = open_for_writing(path);
    std::fprintf(f,
                 "# liod-sim --extrinsic-error: the LiDAR-IMU extrinsic off by %.9g deg and "
                 "%.9g m\n# (the truth is in sim.json). liod-replay --set-file takes it.\n",
                 perturbation_->angle_rad / kDeg, perturbation_->distance_m);
    const Eigen::Vector3d& t = T_hint_.translation();
    std::fprintf(f, "mapping.extrinsic_T=[%.17g, %.17g, %.17g]\n", t.x(), t.y(), t.z());
    const Eigen::Matrix3d R = T_hint_.linear();
    std::fprintf(
        f, "mapping.extrinsic_R=[%.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g, %.17g]\n",
        R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
    if (ouster_metadata) std::fputs("lidar.extrinsic_from_metadata=false\n", f);
    close_written(f, path);
  }
}

void AppliedFaults::describe(nlohmann::json& j) const {
  if (!flags_.any()) return;
  nlohmann::json& out = j["faults"];
  out = nlohmann::json::object();
  if (loss_) {
    const sim::PacketLoss::Summary s = loss_->summary();
    const double packets = static_cast<double>(loss_->packets());
    j["files"]["lidar_lost_packets"] = "lidar_lost_packets.csv";
    out["lidar_packet_loss"] = {
        {"probability", flags_.loss.probability},
        {"model", flags_.loss.mean_burst_packets == 0.0 ? "independent" : "gilbert"},
        {"mean_burst_packets", flags_.loss.mean_burst_packets},
        {"groups_per_packet", loss_->grid().groups_per_packet},
        {"packets", loss_->packets()},
        {"lost_random", s.random},
        {"lost_outage", s.outage},
        {"lost_fraction", packets > 0 ? static_cast<double>(s.random + s.outage) / packets : 0.0},
        {"runs", s.runs},
        {"mean_run_packets", s.mean_run()},
        {"longest_run_packets", s.longest_run},
        {"lost_points", lost_points_},
        {"empty_sweeps_not_written", empty_sweeps_}};
    out["lidar_outages"] = windows_json(flags_.loss.outages, start_ns_);
  }
  if (!flags_.imu_dropouts.empty()) {
    nlohmann::json w = windows_json(flags_.imu_dropouts, start_ns_);
    for (std::size_t i = 0; i < w.size(); ++i) w[i]["samples_dropped"] = imu_dropped_[i];
    out["imu_dropouts"] = w;
    out["imu_samples_simulated"] = imu_in_;
    out["imu_samples_written"] = imu_.size();
  }
  if (delays_) {
    j["files"]["imu_delay"] = "imu_delay.csv";
    out["imu_delay"] = {
        {"delay_s", flags_.delay.delay_s},
        {"jitter_s", flags_.delay.jitter_s},
        {"jitter_model", "Gaussian, clipped to +-3 sigma, then raised to keep arrivals in order"},
        {"applied_mean_s", delays_->mean_s},
        {"applied_stddev_s", delays_->stddev_s},
        {"applied_min_s", delays_->min_s},
        {"applied_max_s", delays_->max_s},
        {"raised_for_order", delays_->raised},
        {"applies_to", "host receive stamps: imu.candump, imu_xbus_times.csv"}};
  }
  if (perturbation_) {
    j["files"]["extrinsic_hint"] = "extrinsic_hint.set";
    out["extrinsic"] = {{"angle_deg", perturbation_->angle_rad / kDeg},
                        {"axis", vec_json(perturbation_->axis)},
                        {"distance_m", perturbation_->distance_m},
                        {"direction", vec_json(perturbation_->direction)},
                        {"rule",
                         "R_hint = AngleAxis(angle, axis) R_true, t_hint = t_true + "
                         "distance direction"},
                        {"hint", pose_json(T_hint_)}};
  }
}

}  // namespace liod::tools
