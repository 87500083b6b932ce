// liod: the LiDAR-inertial odometry daemon. Reads the sensors, estimates, publishes over DDS.
#include <signal.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "imu_source.hpp"
#include "liod/config/config.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/setup/cli.hpp"
#include "liod/setup/prior_map.hpp"
#include "liod/setup/sensor_setup.hpp"
#include "liod/setup/version.hpp"
#include "pipeline.hpp"
#include "unit_drop_in.hpp"

namespace {

using liod::app::LogLevel;
using liod::setup::Cli;
using liod::setup::CliError;

constexpr const char* kDefaultConfig = "/etc/liod/liod.yaml";

constexpr const char* kHelp = R"(liod: LiDAR-inertial odometry daemon

Usage: liod [--config FILE] [--set key.path=value ...]
       liod --check-config FILE [--set ...]   validate FILE (and the sensor files it names), exit 0 / 2
       liod --print-config [--config FILE] [--set ...]   print the effective configuration
       liod --print-unit-drop-in [--config FILE] [--set ...]   the systemd drop-in for it
       liod --version | --help

  --config FILE   the YAML configuration                         [/etc/liod/liod.yaml]
  --set K=V       override a key after the file (repeatable), e.g. --set lidar.port=7502
  --print-unit-drop-in   print the liod.service drop-in this configuration needs: the serial /
                  USB device it opens (the unit has PrivateDevices=yes) and RestrictRealtime=no
                  for runtime.realtime_priority > 0; install it as
                  /etc/systemd/system/liod.service.d/liod.conf, then systemctl daemon-reload

Exit status: 0 stopped cleanly; 2 the configuration (or a sensor file it names) is invalid, the
same for --config and --check-config; 1 a failure at start (a device, a UDP port another process
holds, DDS).

Reads the LiDAR over UDP and the IMU imu.source names (the LiDAR's built-in IMU over UDP, an
Xsens MTi on a serial port or USB, or a CAN IMU on SocketCAN; an external IMU's device time is
mapped to the host clock), runs the estimator, publishes nav_msgs/Odometry,
tf2_msgs/TFMessage (/tf and /tf_static), diagnostic_msgs/DiagnosticArray and optionally
nav_msgs/Path and sensor_msgs/PointCloud2 over DDS (ROS 2 compatible), for the base frame. Under
systemd (Type=notify) it reports READY=1 once the devices deliver data, WATCHDOG=1 while the
estimator makes progress and readable STATUS= lines; log lines carry journald priorities.
SIGINT / SIGTERM stop it cleanly. SIGUSR1 logs the counters summary line and continues; SIGUSR2
saves the map (mapping.save_map, else map.pcd in $STATE_DIRECTORY) while it runs; SIGHUP
logs that a reload is not supported; SIGPIPE is ignored.
)";

bool g_journal = false;  // stderr goes to the journal: prefix priorities, no time stamps
std::mutex g_log_mutex;

void log_line(LogLevel level, const std::string& text) {
  const std::lock_guard lock(g_log_mutex);
  if (g_journal) {
    std::fprintf(stderr, "<%d>%s\n", static_cast<int>(level), text.c_str());
  } else {
    const char* tag = level == LogLevel::kError     ? "error: "
                      : level == LogLevel::kWarning ? "warning: "
                                                    : "";
    std::fprintf(stderr, "liod: %s%s\n", tag, text.c_str());
  }
  std::fflush(stderr);
}

/// The configuration file (liod's or FAST-LIO2's); its warnings go to stderr, each once.
std::expected<liod::config::LiodConfig, std::string> load(const std::string& path,
                                                          const std::vector<std::string>& sets) {
  auto cfg = liod::config::load_config_file_with_warnings(path, sets);
  if (!cfg) return std::unexpected(cfg.error().to_string());
  if (cfg->format == liod::config::ConfigFormat::kFastLio2) {
    std::fprintf(stderr,
                 "liod: %s: read as a FAST-LIO2 configuration (liod-config import writes the liod "
                 "equivalent)\n",
                 path.c_str());
  }
  for (const std::string& warning : cfg->warnings) {
    std::fprintf(stderr, "liod: warning: %s\n", warning.c_str());
  }
  return std::move(cfg->config);
}

/// The configuration, with the sensor files it names loaded and the IMU source checked against
/// the LiDAR (what --check-config validates, and the daemon before it opens anything).
std::expected<liod::config::LiodConfig, std::string> load_checked(
    const std::string& path, const std::vector<std::string>& sets) {
  auto cfg = load(path, sets);
  if (!cfg) return cfg;
  auto stream = liod::drivers::sensor::make_lidar_stream(liod::setup::sensor_spec_from(cfg->lidar));
  if (!stream) {
    return std::unexpected(path +
                           ": lidar.model / lidar.metadata / lidar.calibration: " + stream.error());
  }
  if (auto imu = liod::app::check_imu_config(*cfg, **stream); !imu) {
    return std::unexpected(path + ": " + imu.error());
  }
  // A prior map (mapping.mode localization / mapping_on_prior): named and readable.
  if (auto prior = liod::setup::PriorMapKeeper::open(cfg->odometry.map); !prior) {
    return std::unexpected(path + ": " + prior.error());
  }
  return cfg;
}

/// The counters line of the exit summary (and of SIGUSR1).
std::string summary_line(const liod::app::PipelineSnapshot& s) {
  return std::to_string(s.scans_processed) + " scans processed, " +
         std::to_string(s.odometry_published) + " odometry published, " +
         std::to_string(s.scans_dropped) + " scans dropped; IMU samples " +
         std::to_string(s.imu_samples) + " (" + std::to_string(s.clock_placed) +
         " placed on the host clock, " + std::to_string(s.clock_unplaced) + " not), " +
         std::to_string(s.stamps_unmapped) +
         " outputs without a host stamp withheld; scans initializing " +
         std::to_string(s.status_counts[0]) + ", tracking " + std::to_string(s.status_counts[2]) +
         ", degenerate " + std::to_string(s.status_counts[3]) + ", skipped " +
         std::to_string(s.status_counts[4]) +
         (s.status_counts[4] > 0 ? std::string(" (last: ") + s.last_skip_reason + ")"
                                 : std::string()) +
         "; datagrams filtered (source_address): LiDAR " + std::to_string(s.lidar_filtered_source) +
         ", IMU " + std::to_string(s.imu_filtered_source) + "; LiDAR receive errors " +
         std::to_string(s.lidar_receive_errors) +
         "; lidar drops: " + liod::drivers::sensor::to_string(s.lidar_drops) +
         "; scans given up: " + std::to_string(s.scans_given_up_imu_late) +
         " IMU late (runtime.imu_wait), " + std::to_string(s.scans_given_up_no_imu) +
         " no IMU before their start, " + std::to_string(s.scans_given_up_out_of_order) +
         " out of order, " + std::to_string(s.scans_given_up_queue) + " queue full";
}

/// What a signal asks of the running daemon (taken by the main thread with sigtimedwait). One
/// entry per signal: a new use of a signal (e.g. SIGUSR1 "save the map") is a new action here.
/// SIGUSR2 saves the map: a signal reaches the daemon from a shell, `systemctl kill -s USR2 liod`
/// or a systemd timer with nothing else installed, and it cannot be spoofed from the network (a
/// DDS request topic could, from any host on the domain).
enum class SignalAction { kStop, kRefuseReload, kLogSummary, kSaveMap };

constexpr std::array<std::pair<int, SignalAction>, 5> kSignalActions = {{
    {SIGINT, SignalAction::kStop},
    {SIGTERM, SignalAction::kStop},
    {SIGHUP, SignalAction::kRefuseReload},
    {SIGUSR1, SignalAction::kLogSummary},
    {SIGUSR2, SignalAction::kSaveMap},
}};

std::optional<SignalAction> action_of(int sig) {
  for (const auto& [s, action] : kSignalActions) {
    if (s == sig) return action;
  }
  return std::nullopt;
}

std::string ms(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3f", v);
  return std::string(buf);
}

/// The exit line of the receive -> publish latencies and what was published.
std::string latency_line(const liod::app::PipelineSnapshot& s) {
  return "latency (received -> published): scan p50 " + ms(s.scan_latency.p50_ms) + " ms, p99 " +
         ms(s.scan_latency.p99_ms) + " ms, max " + ms(s.scan_latency.max_ms) + " ms over " +
         std::to_string(s.scan_latency.count) + " scans; IMU-rate pose p50 " +
         ms(s.imu_latency.p50_ms) + " ms, p99 " + ms(s.imu_latency.p99_ms) + " ms, max " +
         ms(s.imu_latency.max_ms) + " ms over " + std::to_string(s.imu_latency.count) +
         " samples; " + std::to_string(s.imu_rate_published) + " IMU-rate poses, " +
         std::to_string(s.clouds_published) + " clouds published (" +
         std::to_string(s.clouds_dropped) + " dropped), " + std::to_string(s.outputs_dropped) +
         " outputs dropped";
}

/// The exit line of where that time goes, stage by stage (LatencyBreakdown, pipeline.hpp).
std::string breakdown_line(const liod::app::LatencyBreakdown& b) {
  const auto stage = [](const char* name, const liod::app::LatencySummary& l) {
    return std::string(name) + " " + ms(l.p50_ms) + "/" + ms(l.p99_ms) + "/" + ms(l.max_ms);
  };
  return "latency breakdown (p50/p99/max ms): scan " + stage("received->queued", b.scan[0]) + ", " +
         stage("queued->taken", b.scan[1]) + ", " + stage("taken->update start", b.scan[2]) +
         " (IMU cover received " + ms(b.imu_cover.p50_ms) + "/" + ms(b.imu_cover.p99_ms) +
         " after the scan), " + stage("update->pose", b.scan[3]) + ", " +
         stage("pose->written", b.scan[4]) + "; IMU " + stage("received->queued", b.imu[0]) + ", " +
         stage("queued->written", b.imu[1]) + "; publisher " +
         stage("supervision pass", b.housekeeping);
}

/// Where the map is saved: mapping.save_map, or map.pcd in the service's state directory
/// ($STATE_DIRECTORY, set by systemd's StateDirectory=); "" for nowhere.
std::string map_save_path(const liod::MapConfig& m) {
  if (!m.save_map.empty()) return m.save_map;
  const char* state = std::getenv("STATE_DIRECTORY");
  if (state == nullptr || *state == '\0') return {};
  // The first of a colon-separated list (several StateDirectory= entries).
  const std::string dir(state, std::strcspn(state, ":"));
  return dir + "/map.pcd";
}

/// mapping.save_on_exit after a clean stop (the estimator has ended): false when the save
/// failed (logged; the previous map file, if any, is intact).
bool save_map_on_exit(const liod::MapConfig& m, liod::app::Pipeline& pipeline) {
  const std::string path = map_save_path(m);
  if (!m.save_on_exit || path.empty()) return true;
  if (m.mode == liod::MapMode::kLocalization) {
    log_line(LogLevel::kInfo, "localization: the prior map is unchanged, not saved");
    return true;
  }
  const auto t0 = std::chrono::steady_clock::now();
  auto saved = pipeline.save_map(path);
  if (!saved) {
    log_line(LogLevel::kError, "map not saved: " + saved.error());
    return false;
  }
  const double ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  log_line(LogLevel::kInfo, "map saved to " + path + ": " + std::to_string(*saved) + " points (" +
                                std::to_string(static_cast<int>(ms)) + " ms)");
  return true;
}

/// A save while running (SIGUSR2, mapping.save_interval): asked of the estimator; `why` names the
/// trigger in the log.
void request_map_save(const liod::MapConfig& m, liod::app::Pipeline& pipeline, const char* why) {
  const std::string path = map_save_path(m);
  if (path.empty()) {
    log_line(LogLevel::kWarning, std::string(why) +
                                     ": no map path (mapping.save_map empty and no "
                                     "$STATE_DIRECTORY): not saved");
    return;
  }
  if (m.mode == liod::MapMode::kLocalization) {
    log_line(LogLevel::kInfo, std::string(why) +
                                  ": localization: the prior map is unchanged, "
                                  "not saved");
    return;
  }
  if (!pipeline.request_map_save(path)) {
    log_line(LogLevel::kWarning, std::string(why) + ": a map save is still in progress");
    return;
  }
  log_line(LogLevel::kInfo, std::string(why) + ": saving the map to " + path);
}

/// The outcome of a save while running, logged once it is done.
void log_map_save(liod::app::Pipeline& pipeline) {
  const auto o = pipeline.take_map_save_outcome();
  if (!o) return;
  if (!o->points) {
    log_line(LogLevel::kError, "map not saved to " + o->path + ": " + o->points.error());
    return;
  }
  log_line(LogLevel::kInfo, "map saved to " + o->path + ": " + std::to_string(*o->points) +
                                " points (copy " + std::to_string(static_cast<int>(o->copy_ms)) +
                                " ms, write " + std::to_string(static_cast<int>(o->write_ms)) +
                                " ms)");
}

int run(int argc, char** argv) {
  const Cli cli(argc, argv, {"config", "set", "check-config"},
                {"help", "version", "print-config", "print-unit-drop-in"});
  if (cli.flag("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  if (cli.flag("version")) {
    std::printf("liod %s\n", liod::setup::version());
    return 0;
  }
  const std::vector<std::string> sets = cli.all("set");
  if (cli.has("check-config")) {
    const std::string path = cli.str("check-config", "");
    if (auto cfg = load_checked(path, sets); !cfg) {
      std::fprintf(stderr, "liod: %s\n", cfg.error().c_str());
      return 2;
    }
    std::printf("%s: ok\n", path.c_str());
    return 0;
  }
  const std::string path = cli.str("config", kDefaultConfig);
  const bool print = cli.flag("print-config");
  const bool drop_in = cli.flag("print-unit-drop-in");
  auto cfg = print || drop_in ? load(path, sets) : load_checked(path, sets);
  if (!cfg) {
    std::fprintf(stderr, "liod: %s\n", cfg.error().c_str());
    return 2;
  }
  if (print) {
    std::fputs(liod::config::print_config(*cfg).c_str(), stdout);
    return 0;
  }
  if (drop_in) {
    std::fputs(liod::app::unit_drop_in(*cfg, path).c_str(), stdout);
    return 0;
  }

  g_journal = std::getenv("JOURNAL_STREAM") != nullptr;
  // Signals are taken synchronously by this thread; every other thread inherits the mask.
  sigset_t signals;
  sigemptyset(&signals);
  for (const auto& [sig, action] : kSignalActions) sigaddset(&signals, sig);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  // A write to a peer that went away is an error return (EPIPE), not the end of the daemon.
  (void)::signal(SIGPIPE, SIG_IGN);

  liod::app::PipelineHooks hooks;
  hooks.log = log_line;
  hooks.notify = [](const std::string& s) { (void)sd_notify(0, s.c_str()); };
  if (std::uint64_t usec = 0; sd_watchdog_enabled(0, &usec) > 0) {
    hooks.watchdog_interval_ns = static_cast<std::int64_t>(usec) * 1000 / 2;
  }
  log_line(LogLevel::kInfo,
           std::string("liod ") + liod::setup::version() + " starting with " + path);
  auto pipeline = liod::app::Pipeline::create(*cfg, hooks);
  if (!pipeline) {
    log_line(LogLevel::kError, pipeline.error());
    (void)sd_notifyf(0, "STATUS=failed: %s", pipeline.error().c_str());
    return 1;
  }
  if (auto r = (*pipeline)->start(); !r) {
    log_line(LogLevel::kError, r.error());
    return 1;
  }
  (void)sd_notify(0, "STATUS=waiting for LiDAR and IMU data");
  const liod::MapConfig& map = cfg->odometry.map;
  auto next_save = std::chrono::steady_clock::now() +
                   std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                       std::chrono::duration<double>(map.save_interval));
  for (bool running = true; running;) {
    timespec timeout{1, 0};
    const int sig = sigtimedwait(&signals, nullptr, &timeout);
    log_map_save(**pipeline);
    if (map.save_interval > 0.0 && std::chrono::steady_clock::now() >= next_save) {
      next_save += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(map.save_interval));
      request_map_save(map, **pipeline, "mapping.save_interval");
    }
    const std::optional<SignalAction> action = action_of(sig);
    if (!action) continue;  // the time-out
    switch (*action) {
      case SignalAction::kStop:
        log_line(LogLevel::kNotice, std::string("stopping on SIG") + sigabbrev_np(sig));
        running = false;
        break;
      case SignalAction::kRefuseReload:
        log_line(LogLevel::kNotice,
                 "SIGHUP: configuration reload is not supported; restart the "
                 "service to apply a new configuration");
        break;
      case SignalAction::kSaveMap:
        request_map_save(map, **pipeline, "SIGUSR2");
        break;
      case SignalAction::kLogSummary:
        log_line(LogLevel::kInfo, std::string("SIG") + sigabbrev_np(sig) + ": " +
                                      summary_line((*pipeline)->snapshot()));
        break;
    }
  }
  (void)sd_notify(0, "STOPPING=1");
  (*pipeline)->stop();
  log_map_save(**pipeline);
  const liod::app::PipelineSnapshot s = (*pipeline)->snapshot();
  log_line(LogLevel::kInfo, "stopped: " + summary_line(s));
  log_line(LogLevel::kInfo, latency_line(s));
  log_line(LogLevel::kInfo, breakdown_line((*pipeline)->latency_breakdown()));
  return save_map_on_exit(cfg->odometry.map, **pipeline) ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const CliError& e) {
    std::fprintf(stderr, "liod: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "liod: %s\n", e.what());
    return 1;
  }
}
