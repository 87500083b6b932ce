// liod-replay: runs the estimator on a recording, as fast as the CPU allows, deterministically.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "liod-replay/calibration_log.hpp"
#include "liod-replay/health_log.hpp"
#include "liod-replay/inputs.hpp"
#include "liod-replay/replay_stats.hpp"
#include "liod/config/config.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry.hpp"
#include "liod/dataset/map_file.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/publish/frames.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/setup/cli.hpp"
#include "liod/setup/prior_map.hpp"
#include "liod/setup/sensor_setup.hpp"
#include "liod/setup/version.hpp"

namespace {

using liod::setup::Cli;
using liod::setup::CliError;
using nlohmann::json;

constexpr const char* kHelp =
    R"(liod-replay: run liod's estimator on a recording

Usage: liod-replay --config FILE [--set-file FILE ...] [--set key.path=value ...] --input PATH
                   --trajectory OUT.tum
                   [--trajectory-frame imu|base] [--imu-input FILE] [--stats OUT.json]
                   [--save-map OUT.pcd] [--calibration OUT.csv] [--health OUT.csv] [--quiet]
                   [--lidar-topic T] [--imu-topic T] [--cloud-time-field F] [--cloud-time-unit U]

  --config FILE      the YAML configuration (e.g. config/liod.yaml)
  --set K=V          override a key after the file (repeatable), e.g.
                     --set mapping.extrinsic_T=[0,0,0.1] --set update.max_iteration=3
  --set-file FILE    --set overrides from a file, one key.path=value a line ('#' comments and
                     blank lines skipped), applied before the --set options (repeatable); e.g.
                     the extrinsic_hint.set that liod-sim --extrinsic-error writes
  --input PATH       a liod-sim recording directory (scans.csv, scans/*.pcd, imu.csv), or a
                     .pcap / .pcapng recording of the sensor's UDP packets, decoded with the
                     sensor of the config's lidar section (lidar.model, lidar.metadata or
                     lidar.calibration, lidar.port / imu_port); stamps are the sensor's clock;
                     or a ROS 1 bag FILE.bag: a LiDAR topic (sensor_msgs/PointCloud2, Livox
                     CustomMsg, or packets: ouster_ros/PacketMsg, velodyne_msgs/VelodyneScan,
                     pandar_msgs/PandarScan, nebula_msgs/NebulaPackets, decoded with the lidar
                     section) and an IMU topic (sensor_msgs/Imu or an Ouster's imu_packets), the
                     bag's log times as the receive times (tools/FORMATS.md)
  --lidar-topic T    the bag's LiDAR topic (default: the bag's only LiDAR topic; with several,
                     the error lists them with types and counts)
  --imu-topic T      the bag's IMU topic (default: the bag's only IMU topic)
  --cloud-time-field F  a PointCloud2's per-point time field (default: detected, t, time,
                     time_stamp, timestamp, offset_time; tools/FORMATS.md)
  --cloud-time-unit U   its unit: s, ms, us, ns or auto (default auto: floats s, integers ns)
  --imu-input FILE   an external IMU's log used instead of the input's IMU (imu.csv or the
                     LiDAR's built-in IMU), read as imu.source says: can = a candump -l log
                     (imu.can_protocol j1939 | xsens, imu.can_source_address), xsens_serial /
                     xsens_usb = an Xbus byte log FILE.xbus with its receive times in
                     <stem>_xbus_times.csv beside it; device time is placed on the LiDAR's clock
                     (samples that cannot be placed are dropped and counted in the stats)
  --trajectory FILE  output: pose of the IMU frame in the odometry frame at each scan's end,
                     TUM format, on the input's LiDAR clock
  --trajectory-frame imu (default): the IMU's pose in the estimator's world frame (what
                     liod-sim's groundtruth.tum and liod-eval compare); base: the base's pose
                     (frames.imu_in_base) in the odom frame, as the daemon publishes it
  --stats FILE       output: per-scan timing (mean, p50, p95, p99, max, per stage), scans
                     processed and skipped, map size, peak RSS, and the live policy's counters
                     (resets and their last reason, LiDAR and IMU gaps, clock jumps, implausible
                     IMU samples), and the calibration estimate (time offset and extrinsic
                     with their std: once a second and final), as JSON
  --calibration FILE output: per scan the time offset mapping.time_offset (LiDAR minus IMU
                     clock) and the extrinsic T_imu_lidar of the state with their std, CSV
                     (tools/FORMATS.md): how the online estimates converge
  --health FILE      output: per scan what /diagnostics reports of it, CSV (tools/FORMATS.md):
                     status (tracking, degenerate, skipped and why), IMU mode (tight,
                     lidar_only, imu_saturated), the weakest position direction and whether
                     the update left it to the IMU, correspondences, residual, map size, time
  --save-map FILE    output: the final map (x y z in the estimator's world frame, the frame of
                     --trajectory's imu poses) as liod's map file at the end of the input: a
                     binary PCD that PCL, CloudCompare and Open3D read, ordered in tiles
                     (tools/FORMATS.md), written atomically; --map FILE is the same
  --quiet            print only the summary JSON line

The input runs through the daemon's own estimator front end (liod/core/live_odometry.hpp):
continuity checks, LiDAR-gap bridging and re-initialisation as live, with a pcap's capture times
as the receive times (a recording directory has none). The same input and config always give the
same trajectory.
)";

liod::StampNs steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// LiveOdometry's outputs: every processed scan into the stats and (with a pose) the trajectory;
/// the resets logged as the daemon does.
class ReplaySink final : public liod::LiveOdometrySink {
 public:
  ReplaySink(liod::dataset::TumWriter& trajectory, liod::tools::ReplayStats& stats,
             liod::tools::CalibrationLog& calibration, liod::tools::HealthLog& health,
             bool log_resets)
      : trajectory_(trajectory),
        stats_(stats),
        calibration_(calibration),
        health_(health),
        log_resets_(log_resets) {}

  /// --trajectory-frame base: the base's pose in odom (the daemon's odometry) instead.
  void write_base(const liod::Odometry& odometry, const liod::publish::BaseExtrinsic& base) {
    odometry_ = &odometry;
    base_ = base;
  }

  /// mapping.mode localization / mapping_on_prior: the prior map's tiles follow the pose.
  void keep_prior_map(liod::setup::PriorMapKeeper& keeper, liod::Odometry& odometry) {
    prior_ = &keeper;
    live_odometry_ = &odometry;
  }
  /// The first error of the prior map's upkeep ("" without).
  const std::string& prior_error() const { return prior_error_; }

  void on_pose(const liod::OdometryResult& /*early*/, liod::StampNs /*received_ns*/) override {}

  void on_scan(const liod::OdometryResult& r) override {
    if (prior_ != nullptr && r.has_pose && prior_error_.empty()) {
      if (auto ok = prior_->update(*live_odometry_, r.state.p_world_imu); !ok) {
        prior_error_ = ok.error();
      }
    }
    stats_.add(r);
    calibration_.add(r);
    health_.add(r);
    if (r.has_pose && r.health.status != liod::OdometryStatus::kSkipped) {
      liod::StampedPose p;
      p.stamp_ns = r.stamp_ns;
      p.q = Eigen::Quaterniond(r.state.R_world_imu).normalized();
      p.p = r.state.p_world_imu;
      if (odometry_ != nullptr) {
        const liod::NavState& x0 = odometry_->initial_state();
        const auto m = liod::publish::make_odometry_message(
            r.stamp_ns, r.state, r.covariance, r.state.bg, base_,
            liod::publish::odom_origin(x0.R_world_imu, x0.p_world_imu, base_));
        p.q = m.q_odom_base;
        p.p = m.p_odom_base_m;
      }
      trajectory_.write(p);
    }
  }

  void on_reset(std::string_view reason) override {
    ++resets_;
    if (!log_resets_) return;
    std::fprintf(stderr, "liod-replay: estimator re-initialised: %.*s (%zu so far)\n",
                 static_cast<int>(reason.size()), reason.data(), resets_);
  }

 private:
  liod::dataset::TumWriter& trajectory_;
  const liod::Odometry* odometry_ = nullptr;  // with --trajectory-frame base
  liod::setup::PriorMapKeeper* prior_ = nullptr;
  liod::Odometry* live_odometry_ = nullptr;
  std::string prior_error_;
  liod::publish::BaseExtrinsic base_;
  liod::tools::ReplayStats& stats_;
  liod::tools::CalibrationLog& calibration_;
  liod::tools::HealthLog& health_;
  bool log_resets_;
  std::size_t resets_ = 0;
};

/// Feeds every event of `source` to `live` in arrival order; IMU samples through the daemon's
/// IMU thread's ImuConditioner (corrupt readings dropped, then imu.rotation). Returns the dropped
/// readings.
std::size_t replay(liod::tools::InputSource& source, const liod::config::ImuInputConfig& imu_cfg,
                   liod::LiveOdometry& live, ReplaySink& sink, bool quiet) {
  liod::tools::InputEvent event;
  std::size_t scans_seen = 0;
  liod::ImuConditioner conditioner(imu_cfg.rotation);
  while (source.next(event)) {
    if (event.kind == liod::tools::InputEvent::Kind::kImu) {
      if (conditioner.condition(event.imu)) live.push_imu(event.imu, event.received_ns, sink);
      continue;
    }
    live.push_scan(event.scan, event.received_ns, sink);  // processes what it completes
    ++scans_seen;
    if (!quiet && ::isatty(STDERR_FILENO) == 1 && scans_seen % 50 == 0) {
      std::fprintf(stderr, "\rliod-replay: %zu scans", scans_seen);
    }
  }
  if (!quiet && ::isatty(STDERR_FILENO) == 1) std::fputs("\n", stderr);
  return conditioner.implausible();
}

/// The human-readable summary line (not with --quiet).
void print_summary(const json& stats, const liod::tools::ReplayStats& series,
                   const liod::tools::ReplayStats::Run& outcome) {
  const json& st = stats["scan_time_ms"];
  std::printf(
      "%zu scans: %zu updated (%zu degenerate), %zu poses; per scan "
      "%.2f ms mean, "
      "%.2f p50, %.2f p99, %.2f max; map %zu points; peak RSS %.0f MB; "
      "%.1f s\n",
      outcome.scans_in_input, series.updated(), series.degenerate(), outcome.poses_written,
      st.value("mean", 0.0), st.value("p50", 0.0), st.value("p99", 0.0), st.value("max", 0.0),
      outcome.map_points_final, outcome.peak_rss_mb, outcome.wall_s);
}

/// The overrides of every --set-file, in order, then the --set options.
std::vector<std::string> collect_overrides(const Cli& cli) {
  std::vector<std::string> out;
  for (const std::string& path : cli.all("set-file")) {
    std::ifstream f(path);
    if (!f) throw CliError("--set-file " + path + ": cannot read");
    std::string line;
    for (int n = 1; std::getline(f, line); ++n) {
      const auto first = line.find_first_not_of(" \t\r");
      if (first == std::string::npos || line[first] == '#') continue;
      const auto last = line.find_last_not_of(" \t\r");
      std::string item = line.substr(first, last - first + 1);
      if (item.find('=') == std::string::npos) {
        throw CliError("--set-file " + path + ":" + std::to_string(n) + ": '" + item +
                       "' is not key.path=value");
      }
      out.push_back(std::move(item));
    }
  }
  for (std::string& s : cli.all("set")) out.push_back(std::move(s));
  return out;
}

/// --save-map: the final map as liod's map file; false (said on stderr) when it cannot be written.
bool save_map(const std::string& path, const liod::Odometry& odometry) {
  std::vector<Eigen::Vector3f> points;
  odometry.map_points(points);
  liod::dataset::MapFileInfo info;
  info.liod_version = liod::setup::version();
  if (auto w = liod::dataset::write_map(path, points, info); !w) {
    std::fprintf(stderr, "liod-replay: %s\n", w.error().c_str());
    return false;
  }
  return true;
}

/// A prior map (mapping.mode localization / mapping_on_prior): opened, and its tiles around the
/// start loaded into the estimator (then the sink keeps them around each pose); nullopt in
/// odometry mode; the exit code when it cannot be used (said on stderr).
std::expected<std::optional<liod::setup::PriorMapKeeper>, int> start_prior_map(
    const liod::OdometryConfig& oc, liod::LiveOdometry& live) {
  auto prior = liod::setup::PriorMapKeeper::open(oc.map);
  if (!prior) {
    std::fprintf(stderr, "liod-replay: %s\n", prior.error().c_str());
    return std::unexpected(2);
  }
  if (prior->has_value()) {
    if (auto ok = (*prior)->update(live.odometry(), oc.map.initial_position); !ok) {
      std::fprintf(stderr, "liod-replay: mapping.prior_map: %s\n", ok.error().c_str());
      return std::unexpected(1);
    }
  }
  return std::move(*prior);
}

/// The stats' "prior_map": the file, its size and the most of it held at once.
json prior_map_json(const std::string& file, const liod::setup::PriorMapKeeper& k) {
  return {{"file", file},
          {"tiles", k.tiles()},
          {"points", k.points()},
          {"tiles_loaded_max", k.max_loaded_tiles()},
          {"points_loaded_max", k.max_loaded_points()}};
}

/// The stats JSON (--stats), the summary (without --quiet) and the JSON line; the exit code.
int report(const Cli& cli, const json& stats, const liod::tools::ReplayStats& series,
           const liod::tools::ReplayStats::Run& outcome, bool quiet) {
  if (cli.has("stats")) {
    std::ofstream f(cli.str("stats", ""));
    f << stats.dump(2) << '\n';
    if (!f) {
      std::fprintf(stderr, "liod-replay: %s: write failed\n", cli.str("stats", "").c_str());
      return 1;
    }
  }
  if (!quiet) print_summary(stats, series, outcome);
  json line = {{"scans", outcome.scans_in_input},
               {"updated", series.updated()},
               {"poses", outcome.poses_written},
               {"scan_ms_mean", stats["scan_time_ms"].value("mean", 0.0)},
               {"scan_ms_p99", stats["scan_time_ms"].value("p99", 0.0)},
               {"map_points", outcome.map_points_final},
               {"peak_rss_mb", outcome.peak_rss_mb},
               {"wall_s", outcome.wall_s}};
  std::printf("%s\n", line.dump().c_str());
  return outcome.poses_written == 0 ? 1 : 0;
}

/// A bag's topics and cloud time convention from --lidar-topic, --imu-topic, --cloud-time-field,
/// --cloud-time-unit.
liod::tools::BagInputOptions bag_options(const Cli& cli) {
  liod::tools::BagInputOptions o;
  o.lidar_topic = cli.str("lidar-topic", "");
  o.imu_topic = cli.str("imu-topic", "");
  o.cloud.time_field = cli.str("cloud-time-field", "");
  auto unit = liod::bag::parse_time_unit(cli.str("cloud-time-unit", "auto"));
  if (!unit) throw CliError("--cloud-time-unit: " + unit.error());
  o.cloud.time_unit = *unit;
  return o;
}

int run(int argc, char** argv) {
  const Cli cli(argc, argv,
                {"config", "set", "set-file", "input", "trajectory", "trajectory-frame", "stats",
                 "imu-input", "map", "save-map", "calibration", "health", "lidar-topic",
                 "imu-topic", "cloud-time-field", "cloud-time-unit"},
                {"help", "quiet"});
  if (cli.flag("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  const std::filesystem::path input = cli.required("input");
  const std::filesystem::path traj_path = cli.required("trajectory");
  const bool quiet = cli.flag("quiet");
  const std::string frame = cli.str("trajectory-frame", "imu");
  if (frame != "imu" && frame != "base") {
    std::fprintf(stderr, "liod-replay: --trajectory-frame '%s': allowed imu or base\n",
                 frame.c_str());
    return 2;
  }
  const bool base_frame = frame == "base";
  const std::vector<std::string> overrides = collect_overrides(cli);
  auto loaded = liod::config::load_config_file_with_warnings(cli.required("config"), overrides);
  if (!loaded) {
    std::fprintf(stderr, "liod-replay: %s\n", loaded.error().to_string().c_str());
    return 2;
  }
  // A FAST-LIO2 file's keys that liod ignores (config/FASTLIO.md), once each.
  for (const std::string& warning : loaded->warnings) {
    std::fprintf(stderr, "liod-replay: warning: %s\n", warning.c_str());
  }
  auto* cfg = &loaded->config;
  std::string input_note;
  const std::filesystem::path imu_input = cli.str("imu-input", "");
  auto source_or = liod::tools::open_input(input, *cfg, input_note, imu_input, bag_options(cli));
  if (!source_or) {
    std::fprintf(stderr, "liod-replay: %s\n", source_or.error().c_str());
    return 1;
  }
  liod::tools::InputSource& source = **source_or;
  if (!input_note.empty() && !quiet) std::fprintf(stderr, "liod-replay: %s\n", input_note.c_str());
  // Offline the map's background rebuilds are swapped in at fixed points (the start of a scan's
  // map insert), so the same input and config give the same trajectory whatever the timing.
  liod::OdometryConfig oc = cfg->odometry;
  oc.map.deterministic_rebuild = true;

  // The estimator's threads, as the daemon gives them: a pool thread per residual chunk beyond
  // this one, a lane for the map's rebuilds (the trajectory is the same on any executor).
  liod::runtime::ThreadExecutor executor(liod::runtime::ThreadExecutorConfig::for_estimator(
      oc.update.num_threads, oc.map.background_rebuild));
  auto odo_or = liod::Odometry::create(oc, &steady_now_ns, executor);
  if (!odo_or) {
    std::fprintf(stderr, "liod-replay: %s\n", odo_or.error().c_str());
    return 2;
  }
  // The daemon's estimator front end, fed in the recording's arrival order.
  liod::LiveOdometry live(liod::config::live_odometry_config(*cfg), std::move(*odo_or));

  // Bookkeeping of fixed size, so that peak RSS over a long recording is the estimator's: the
  // trajectory goes straight to its file, the series into constant-memory summaries.
  auto writer = liod::dataset::TumWriter::open(traj_path);
  if (!writer) {
    std::fprintf(stderr, "liod-replay: %s\n", writer.error().c_str());
    return 1;
  }
  liod::tools::ReplayStats series;
  auto calibration = liod::tools::CalibrationLog::open(cli.str("calibration", ""));
  if (!calibration) {
    std::fprintf(stderr, "liod-replay: %s\n", calibration.error().c_str());
    return 1;
  }
  auto health = liod::tools::HealthLog::open(cli.str("health", ""));
  if (!health) {
    std::fprintf(stderr, "liod-replay: %s\n", health.error().c_str());
    return 1;
  }
  ReplaySink sink(*writer, series, *calibration, *health, !quiet);
  auto prior = start_prior_map(oc, live);
  if (!prior) return prior.error();
  if (prior->has_value()) sink.keep_prior_map(**prior, live.odometry());
  if (base_frame) {
    sink.write_base(live.odometry(),
                    liod::publish::base_extrinsic(
                        {cfg->frames.imu_in_base_rotation, cfg->frames.imu_in_base_translation}));
  }
  const auto wall0 = std::chrono::steady_clock::now();
  liod::tools::ReplayStats::Run outcome;
  outcome.imu_implausible = replay(source, cfg->imu, live, sink, quiet);
  outcome.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  outcome.poses_written = writer->count();
  if (!sink.prior_error().empty()) {
    std::fprintf(stderr, "liod-replay: mapping.prior_map: %s\n", sink.prior_error().c_str());
    return 1;
  }
  if (auto w = writer->close(); !w) {
    std::fprintf(stderr, "liod-replay: %s\n", w.error().c_str());
    return 1;
  }
  for (auto w : {calibration->close(), health->close()}) {
    if (!w) {
      std::fprintf(stderr, "liod-replay: %s\n", w.error().c_str());
      return 1;
    }
  }
  outcome.peak_rss_mb = liod::tools::peak_rss_mb();
  outcome.input = input.string();
  outcome.scans_in_input = source.scans();
  outcome.input_reader = source.stats();
  outcome.map_points_final = live.odometry().map_size();
  for (const char* option : {"save-map", "map"}) {
    if (cli.has(option) && !save_map(cli.str(option, ""), live.odometry())) return 1;
  }
  json stats = series.to_json(outcome, live);
  if (prior->has_value()) stats["prior_map"] = prior_map_json(oc.map.prior_map, **prior);
  stats["calibration"] =
      calibration->to_json(oc.extrinsic.time_offset_est_en, oc.extrinsic.extrinsic_est_en);
  return report(cli, stats, series, outcome, quiet);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const CliError& e) {
    std::fprintf(stderr, "liod-replay: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "liod-replay: %s\n", e.what());
    return 1;
  }
}
