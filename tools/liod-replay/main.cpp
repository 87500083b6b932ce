// liod-replay: runs the estimator on a recording, as fast as the CPU allows, deterministically.
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "liod-replay/inputs.hpp"
#include "liod/config/config.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/core/odometry.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/eval/streaming_summary.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/setup/cli.hpp"
#include "liod/setup/sensor_setup.hpp"

namespace {

using liod::setup::Cli;
using liod::setup::CliError;
using nlohmann::json;

constexpr const char* kHelp = R"(liod-replay: run liod's estimator on a recording

Usage: liod-replay --config FILE [--set key.path=value ...] --input PATH --trajectory OUT.tum
                   [--imu-input FILE] [--stats OUT.json] [--quiet]

  --config FILE      the YAML configuration (e.g. config/liod.yaml)
  --set K=V          override a key after the file (repeatable), e.g.
                     --set mapping.extrinsic_T=[0,0,0.1] --set update.max_iteration=3
  --input PATH       a liod-sim recording directory (scans.csv, scans/*.pcd, imu.csv), or a
                     .pcap / .pcapng recording of the sensor's UDP packets, decoded with the
                     sensor of the config's lidar section (lidar.model, lidar.metadata or
                     lidar.calibration, lidar.port / imu_port); stamps are the sensor's clock
  --imu-input FILE   an external IMU's log used instead of the input's IMU (imu.csv or the
                     LiDAR's built-in IMU), read as imu.source says: can = a candump -l log
                     (imu.can_protocol j1939 | xsens, imu.can_source_address), xsens_serial /
                     xsens_usb = an Xbus byte log FILE.xbus with its receive times in
                     <stem>_xbus_times.csv beside it; device time is placed on the LiDAR's clock
                     (samples that cannot be placed are dropped and counted in the stats)
  --trajectory FILE  output: pose of the IMU frame in the odometry frame at each scan's end,
                     TUM format, on the input's LiDAR clock
  --stats FILE       output: per-scan timing (mean, p50, p95, p99, max, per stage), scans
                     processed and skipped, map size, peak RSS, and the live policy's counters
                     (resets and their last reason, LiDAR and IMU gaps, clock jumps, implausible
                     IMU samples), as JSON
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

json percentiles(const liod::eval::StreamingSummary& s) {
  if (s.count() == 0) return json{{"count", 0}};
  return json{{"count", s.count()},        {"mean", s.mean()},          {"p50", s.percentile(0.50)},
              {"p95", s.percentile(0.95)}, {"p99", s.percentile(0.99)}, {"max", s.max()},
              {"exact", s.exact()}};
}

/// The per-scan series of the stats JSON's "stages".
constexpr std::array<const char*, 9> kStageNames = {
    "propagate_ms", "preprocess_ms",      "deskew_ms",    "downsample_ms", "update_ms",
    "map_ms",       "points_downsampled", "min_info_pos", "min_info_rot"};

/// Minutes of input the RSS-by-minute list is reserved for (it grows by one entry a minute).
constexpr std::size_t kReservedMinutes = 240;

int run(int argc, char** argv) {
  const Cli cli(argc, argv, {"config", "set", "input", "trajectory", "stats", "imu-input"},
                {"help", "quiet"});
  if (cli.flag("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  const std::filesystem::path input = cli.required("input");
  const std::filesystem::path traj_path = cli.required("trajectory");
  const bool quiet = cli.flag("quiet");
  const std::vector<std::string> overrides = cli.all("set");
  auto cfg = liod::config::load_config_file(cli.required("config"), overrides);
  if (!cfg) {
    std::fprintf(stderr, "liod-replay: %s\n", cfg.error().to_string().c_str());
    return 2;
  }
  std::string input_note;
  const std::filesystem::path imu_input = cli.str("imu-input", "");
  auto source_or = liod::tools::open_input(input, *cfg, input_note, imu_input);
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
  const liod::Odometry& odometry = live.odometry();

  // Bookkeeping of fixed size, so that peak RSS over a long recording is the estimator's: the
  // trajectory goes straight to its file, the series into constant-memory summaries.
  auto writer = liod::dataset::TumWriter::open(traj_path);
  if (!writer) {
    std::fprintf(stderr, "liod-replay: %s\n", writer.error().c_str());
    return 1;
  }
  liod::eval::StreamingSummary t_total;
  std::array<liod::eval::StreamingSummary, kStageNames.size()> t_stage;
  std::map<std::string, std::size_t> status_count;
  std::map<std::string, std::size_t> skip_count;
  std::size_t max_map = 0;
  std::size_t degenerate = 0;
  double sum_iter = 0.0;
  double sum_corr = 0.0;
  std::size_t n_updates = 0;
  const auto wall0 = std::chrono::steady_clock::now();

  // Peak RSS after every minute of input (LiDAR clock): shows whether memory stays bounded.
  std::vector<std::pair<double, double>> rss_by_minute;
  rss_by_minute.reserve(kReservedMinutes);
  liod::StampNs first_stamp = 0;
  auto peak_rss_now_mb = [] {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return static_cast<double>(ru.ru_maxrss) / 1024.0;
  };
  auto consume = [&](const liod::OdometryResult& r) {
    if (first_stamp == 0) first_stamp = r.stamp_ns;
    const double minutes = liod::to_seconds(r.stamp_ns - first_stamp) / 60.0;
    if (minutes >= static_cast<double>(rss_by_minute.size() + 1)) {
      rss_by_minute.emplace_back(minutes, peak_rss_now_mb());
    }
    ++status_count[liod::to_string(r.health.status)];
    if (r.health.status == liod::OdometryStatus::kSkipped) ++skip_count[r.health.skip_reason];
    max_map = std::max(max_map, r.health.map_points);
    if (r.health.status == liod::OdometryStatus::kTracking ||
        r.health.status == liod::OdometryStatus::kDegenerate) {
      t_total.add(r.timing.total_ms);
      const std::array<double, kStageNames.size()> values = {
          r.timing.propagate_ms,
          r.timing.preprocess_ms,
          r.timing.deskew_ms,
          r.timing.downsample_ms,
          r.timing.update_ms,
          r.timing.map_ms,
          static_cast<double>(r.health.points_downsampled),
          r.health.min_info_pos,
          r.health.min_info_rot};
      for (std::size_t i = 0; i < values.size(); ++i) t_stage[i].add(values[i]);
      sum_iter += r.health.iterations;
      sum_corr += r.health.valid_correspondences;
      ++n_updates;
      if (r.health.status == liod::OdometryStatus::kDegenerate) ++degenerate;
    }
    if (r.has_pose && r.health.status != liod::OdometryStatus::kSkipped) {
      liod::StampedPose p;
      p.stamp_ns = r.stamp_ns;
      p.q = Eigen::Quaterniond(r.state.R_world_imu).normalized();
      p.p = r.state.p_world_imu;
      writer->write(p);
    }
  };

  /// LiveOdometry's outputs: every processed scan to consume; the resets logged as the daemon does.
  class Sink final : public liod::LiveOdometrySink {
   public:
    Sink(decltype(consume)& consume_fn, bool log_resets)
        : consume_(consume_fn), log_resets_(log_resets) {}
    void on_pose(const liod::OdometryResult& /*early*/, liod::StampNs /*received_ns*/) override {}
    void on_scan(const liod::OdometryResult& result) override { consume_(result); }
    void on_reset(std::string_view reason) override {
      ++resets_;
      if (!log_resets_) return;
      std::fprintf(stderr, "liod-replay: estimator re-initialised: %.*s (%zu so far)\n",
                   static_cast<int>(reason.size()), reason.data(), resets_);
    }

   private:
    decltype(consume)& consume_;
    bool log_resets_;
    std::size_t resets_ = 0;
  };
  Sink sink(consume, !quiet);

  liod::tools::InputEvent event;
  std::size_t scans_seen = 0;
  std::size_t imu_implausible = 0;
  while (source.next(event)) {
    if (event.kind == liod::tools::InputEvent::Kind::kImu) {
      // As the daemon's IMU thread: corrupt readings dropped, then the axes remapped.
      if (!liod::plausible_imu(event.imu)) {
        ++imu_implausible;
        continue;
      }
      liod::setup::remap_imu_axes(cfg->imu, event.imu);
      live.push_imu(event.imu, event.received_ns, sink);
      continue;
    }
    live.push_scan(event.scan, event.received_ns, sink);
    live.process_ready(sink);
    ++scans_seen;
    if (!quiet && ::isatty(STDERR_FILENO) == 1 && scans_seen % 50 == 0) {
      std::fprintf(stderr, "\rliod-replay: %zu scans", scans_seen);
    }
  }
  live.process_ready(sink);
  if (!quiet && ::isatty(STDERR_FILENO) == 1) std::fputs("\n", stderr);
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();

  const std::size_t poses_written = writer->count();
  if (auto w = writer->close(); !w) {
    std::fprintf(stderr, "liod-replay: %s\n", w.error().c_str());
    return 1;
  }
  const double peak_rss_mb = peak_rss_now_mb();

  json stats;
  stats["input"] = input.string();
  stats["scans_in_input"] = source.scans();
  stats["input_reader"] = source.stats();
  stats["scans_processed"] = n_updates;
  stats["status"] = status_count;
  stats["skipped"] = skip_count;
  stats["degenerate_scans"] = degenerate;
  stats["poses_written"] = poses_written;
  stats["scan_time_ms"] = percentiles(t_total);
  json stages;
  for (std::size_t i = 0; i < kStageNames.size(); ++i) {
    stages[kStageNames[i]] = percentiles(t_stage[i]);
  }
  stats["stages"] = stages;
  stats["mean_iterations"] = n_updates > 0 ? sum_iter / static_cast<double>(n_updates) : 0.0;
  stats["mean_correspondences"] = n_updates > 0 ? sum_corr / static_cast<double>(n_updates) : 0.0;
  stats["map_points_final"] = odometry.map_size();
  stats["map_points_max"] = max_map;
  stats["peak_rss_mb"] = peak_rss_mb;
  json by_minute = json::array();
  for (const auto& [minute, rss] : rss_by_minute) {
    by_minute.push_back({{"minute", minute}, {"peak_rss_mb", rss}});
  }
  stats["peak_rss_by_minute"] = by_minute;
  stats["wall_s"] = wall_s;
  const liod::LiveCounters& lc = live.counters();
  const liod::SyncCounters& c = lc.sync;
  stats["sync"] = {{"imu_received", c.imu_received},
                   {"imu_out_of_order", c.imu_out_of_order},
                   {"imu_gaps", c.imu_gaps},
                   {"scans_received", c.scans_received},
                   {"scans_out_of_order", c.scans_out_of_order},
                   {"scans_dropped_waiting", c.scans_dropped_waiting},
                   {"scans_without_imu", c.scans_without_imu}};
  // The daemon's /diagnostics names for the same counters.
  stats["live"] = {{"resets", lc.resets},
                   {"last_reset", std::string(live.last_reset_reason())},
                   {"lidar_gaps", lc.lidar_gaps},
                   {"last_lidar_gap_s", liod::to_seconds(lc.last_lidar_gap_ns)},
                   {"lidar_gaps_bridged", lc.lidar_gaps_bridged},
                   {"imu_gaps", lc.imu_gaps},
                   {"last_imu_gap_s", liod::to_seconds(lc.last_imu_gap_ns)},
                   {"clock_jumps", lc.clock_jumps},
                   {"imu_implausible", imu_implausible},
                   {"scans_given_up_imu_late", c.scans_given_up_imu_late},
                   {"scans_given_up_no_imu", c.scans_without_imu},
                   {"scans_given_up_out_of_order", c.scans_out_of_order},
                   {"scans_given_up_queue", c.scans_dropped_waiting}};
  if (cli.has("stats")) {
    std::ofstream f(cli.str("stats", ""));
    f << stats.dump(2) << '\n';
    if (!f) {
      std::fprintf(stderr, "liod-replay: %s: write failed\n", cli.str("stats", "").c_str());
      return 1;
    }
  }
  if (!quiet) {
    const json& st = stats["scan_time_ms"];
    std::printf(
        "%zu scans: %zu updated (%zu degenerate), %zu poses; per scan %.2f ms mean, "
        "%.2f p50, %.2f p99, %.2f max; map %zu points; peak RSS %.0f MB; %.1f s\n",
        source.scans(), n_updates, degenerate, poses_written, st.value("mean", 0.0),
        st.value("p50", 0.0), st.value("p99", 0.0), st.value("max", 0.0), odometry.map_size(),
        peak_rss_mb, wall_s);
  }
  json line = {{"scans", source.scans()},
               {"updated", n_updates},
               {"poses", poses_written},
               {"scan_ms_mean", stats["scan_time_ms"].value("mean", 0.0)},
               {"scan_ms_p99", stats["scan_time_ms"].value("p99", 0.0)},
               {"map_points", odometry.map_size()},
               {"peak_rss_mb", peak_rss_mb},
               {"wall_s", wall_s}};
  std::printf("%s\n", line.dump().c_str());
  return poses_written == 0 ? 1 : 0;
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
