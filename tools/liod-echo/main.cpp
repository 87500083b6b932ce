// liod-echo: subscribes to liod's nav_msgs/Odometry over DDS (as a ROS 2 node would) and prints
// each sample or records it as a TUM trajectory.
#include <dds/dds.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <numbers>
#include <string>

#include "liod/dataset/trajectory_io.hpp"
#include "liod/publish/odometry_message.hpp"
#include "liod/setup/cli.hpp"
#include "nav_msgs.h"

namespace {

constexpr const char* kUsage =
    "liod-echo: print or record liod's odometry from DDS\n\n"
    "usage: liod-echo [--topic /liod/odometry] [--domain N] [--count N] [--timeout S]\n"
    "                 [--tum OUT.tum] [--quiet]\n"
    "Subscribes to nav_msgs/Odometry on a ROS 2 topic (DDS topic rt/<topic>, reliable, volatile)\n"
    "and prints one line per sample: stamp [s], position x y z [m], yaw [deg], frames.\n"
    "  --topic    ROS topic (default /liod/odometry)\n"
    "  --domain   DDS domain id = ROS_DOMAIN_ID, 0..232 (default 0)\n"
    "  --count    stop after N samples (default 0: no limit)\n"
    "  --timeout  give up after S seconds (default 0: wait forever); with --count the run fails\n"
    "             when fewer than N samples arrived in time\n"
    "  --tum      also write the poses as TUM lines (t tx ty tz qx qy qz qw) to this file\n"
    "  --quiet    do not print samples\n"
    "SIGINT/SIGTERM: the samples that already arrived are still printed/recorded, then it exits.\n"
    "Exit status: 0 when --count samples arrived (or without --count at timeout/SIGINT), 1 on\n"
    "timeout before --count samples, 2 on bad usage, 3 on DDS or file errors.\n";

constexpr int kExitTimeout = 1;
constexpr int kExitUsage = 2;
constexpr int kExitError = 3;
/// Wake-up interval to notice SIGINT/SIGTERM while waiting for data.
constexpr std::chrono::milliseconds kSignalPoll{100};

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) {
  g_stop = 1;
}

double yaw_rad(const geometry_msgs_msg_dds__Quaternion_& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

struct Participant {
  dds_entity_t id = 0;
  ~Participant() {
    if (id > 0) dds_delete(id);
  }
};

/// One received odometry sample: a line on stdout (unless `quiet`) and a TUM row (when `tum`).
void echo(const nav_msgs_msg_dds__Odometry_& o, bool quiet, std::FILE* tum) {
  const liod::StampNs stamp =
      liod::publish::from_ros_time(o.header.stamp.sec, o.header.stamp.nanosec);
  const auto& p = o.pose.pose.position;
  const auto& q = o.pose.pose.orientation;
  const std::string stamp_s = liod::dataset::format_ns_as_seconds(stamp);
  if (!quiet) {
    std::printf("%s  x %.3f  y %.3f  z %.3f  yaw %.2f deg  (%s -> %s)\n", stamp_s.c_str(), p.x, p.y,
                p.z, yaw_rad(q) * 180.0 / std::numbers::pi, o.header.frame_id, o.child_frame_id);
    std::fflush(stdout);
  }
  if (tum != nullptr) {
    std::fprintf(tum, "%s %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n", stamp_s.c_str(), p.x, p.y, p.z,
                 q.x, q.y, q.z, q.w);
    std::fflush(tum);
  }
}

int run(int argc, char** argv) {
  const liod::setup::Cli cli(argc, argv, {"topic", "domain", "count", "timeout", "tum"},
                             {"help", "quiet"});
  if (cli.flag("help")) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (!cli.positional().empty()) {
    throw liod::setup::CliError("unexpected argument '" + cli.positional().front() + "'");
  }
  const std::string topic = cli.str("topic", "/liod/odometry");
  const auto domain = static_cast<dds_domainid_t>(cli.integer("domain", 0, 0, 232));
  const std::int64_t count = cli.integer("count", 0, 0, 1'000'000'000);
  const double timeout_s = cli.real("timeout", 0.0, 0.0, 1e6);
  const bool quiet = cli.flag("quiet");
  const auto dds_topic = liod::publish::to_dds_topic_name(topic);
  if (!dds_topic) throw liod::setup::CliError("--topic: " + dds_topic.error());

  std::FILE* tum = nullptr;
  if (cli.has("tum")) {
    const std::string path = cli.str("tum", "");
    tum = std::fopen(path.c_str(), "w");
    if (tum == nullptr) {
      std::fprintf(stderr, "liod-echo: cannot open --tum %s for writing\n", path.c_str());
      return kExitError;
    }
    std::fputs("# timestamp[s] tx ty tz qx qy qz qw\n", tum);
  }

  Participant pp;
  pp.id = dds_create_participant(domain, nullptr, nullptr);
  if (pp.id < 0) {
    std::fprintf(stderr, "liod-echo: creating a DDS participant in domain %u failed: %s\n",
                 static_cast<unsigned>(domain), dds_strretcode(pp.id));
    return kExitError;
  }
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, 100'000'000);
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1000);
  const dds_entity_t t = dds_create_topic(pp.id, &nav_msgs_msg_dds__Odometry__desc,
                                          dds_topic->c_str(), nullptr, nullptr);
  const dds_entity_t reader = t < 0 ? t : dds_create_reader(pp.id, t, qos, nullptr);
  dds_delete_qos(qos);
  if (reader < 0) {
    std::fprintf(stderr, "liod-echo: creating a reader on %s failed: %s\n", dds_topic->c_str(),
                 dds_strretcode(reader));
    return kExitError;
  }
  const dds_entity_t waitset = dds_create_waitset(pp.id);
  const dds_entity_t condition = dds_create_readcondition(reader, DDS_ANY_STATE);
  dds_waitset_attach(waitset, condition, reader);

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const auto start = std::chrono::steady_clock::now();
  const auto deadline = start + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                    std::chrono::duration<double>(timeout_s));
  std::int64_t received = 0;
  bool timed_out = false;
  // On SIGINT/SIGTERM the samples that already arrived are still taken, then the loop ends.
  while (count == 0 || received < count) {
    if (timeout_s > 0.0 && std::chrono::steady_clock::now() >= deadline) {
      timed_out = true;
      break;
    }
    void* samples[1] = {nullptr};
    dds_sample_info_t info[1];
    const dds_return_t n = dds_take(reader, samples, info, 1, 1);
    if (n > 0) {
      if (info[0].valid_data) {
        echo(*static_cast<const nav_msgs_msg_dds__Odometry_*>(samples[0]), quiet, tum);
        ++received;
      }
      dds_return_loan(reader, samples, n);
      continue;
    }
    if (g_stop != 0) {
      break;
    }
    auto wait = std::chrono::duration_cast<std::chrono::nanoseconds>(kSignalPoll);
    if (timeout_s > 0.0) {
      const auto left = deadline - std::chrono::steady_clock::now();
      if (left <= std::chrono::nanoseconds::zero()) {
        timed_out = true;
        break;
      }
      wait = std::min(wait, std::chrono::duration_cast<std::chrono::nanoseconds>(left));
    }
    dds_waitset_wait(waitset, nullptr, 0, wait.count());
  }
  if (tum != nullptr && std::fclose(tum) != 0) {
    std::fprintf(stderr, "liod-echo: writing --tum %s failed\n", cli.str("tum", "").c_str());
    return kExitError;
  }
  if (count > 0 && received < count) {
    const std::string why =
        timed_out ? "timeout after " + cli.str("timeout", "") + " s" : std::string("interrupted");
    std::fprintf(stderr,
                 "liod-echo: %s: received %lld of %lld samples on %s (DDS topic %s, domain %u)\n",
                 why.c_str(), static_cast<long long>(received), static_cast<long long>(count),
                 topic.c_str(), dds_topic->c_str(), static_cast<unsigned>(domain));
    return kExitTimeout;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const liod::setup::CliError& e) {
    std::fprintf(stderr, "liod-echo: %s\n", e.what());
    return kExitUsage;
  }
}
