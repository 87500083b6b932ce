// liod-sim: writes a simulated LiDAR-inertial recording with exact ground truth.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <numbers>
#include <optional>
#include <random>
#include <set>
#include <thread>

#include "liod-sim/faults.hpp"
#include "liod-sim/ros_bag.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/setup/cli.hpp"
#include "liod/sim/simulation.hpp"
#include "liod/simwire/hesai_wire.hpp"
#include "liod/simwire/imu_logs.hpp"
#include "liod/simwire/wire_recording.hpp"

namespace {

using liod::setup::Cli;
using liod::setup::CliError;
using liod::setup::ToolFailure;
using nlohmann::json;

constexpr const char* kHelp =
    R"(liod-sim: simulate a LiDAR-inertial recording with exact ground truth

Usage: liod-sim --out DIR [options]

Scene and motion
  --scene KIND            street | room | corridor | field | tunnel | highway [street]
  --motion KIND           drive | walk | handheld | highway  [street,field: drive; room:
                                                     handheld; corridor: walk; tunnel,highway:
                                                     highway]
  --duration S            length of the procedural motion, after the rest   [30]
  --speed MPS             cruise speed: drive's top speed on the straights (slower in short
                          runs and turns), highway's cruise speed, walk's mean speed
                          [drive 9-12, highway 27 (tunnel scene 20), walk 1.3-1.5]
  --trajectory FILE       real motion instead: a TUM, KITTI or EuRoC ground-truth file
  --trajectory-format F   tum | kitti | euroc | auto                        [auto]
  --kitti-times FILE      KITTI times file (default: <stem>_times.txt beside the poses, or 10 Hz)
  --max-duration S        use only the first S seconds of --trajectory      [all]
  --rest S                at rest before the motion starts                  [2]
  --clearance M           free space kept around the path                   [per scene]
  --seed N                seed of everything random                         [1]
  --start-offset S        a second pass through the same scene: the scene is the one the same
                          options without --start-offset give (pass A), and the sensors start
                          S seconds into pass A's motion (which starts after the rest plus
                          two spline knots, 0.1 s for drive and walk), at rest there for
                          --rest, then move off along pass A's path to its end, reaching its
                          pace over --pass-ramp. Ground truth (groundtruth.tum) is in the one
                          scene frame of both passes (pass A starts at the identity); sim.json
                          "pass" gives this pass's start pose in it            [0: pass A]
  --reverse               with --start-offset: drive pass A's path backwards from there (the
                          body turned 180 degrees about z), back to pass A's start
  --pass-ramp S           with --start-offset: seconds from rest to the path's own pace
                                                         [|v| / (1 m/s^2) there, 1 - 15]
  --start-time S          the LiDAR clock at the start [s]                  [1700000000]

World effects (each off by default; each draws from its own seeded stream, so the static layout
stays the same with and without them)
  --agents N              moving agents, 0 - 10000: street/field 60 % cars in the lanes beside
                          the path in both directions (5-15 m/s), 15 % parked cars that pull
                          out (street), 25 % pedestrians on the sidewalks; highway (22-33 m/s)
                          and tunnel (12-22 m/s): cars. Never within 1 m of the path   [0]
  --foliage D             foliage density 0 - 1: tree canopies become volumes returning at a
                          random depth per ray (or letting it through), bushes and grass
                          patches are added in proportion to D                  [0]
  --rough-ground M        ground height field 0 .. 2M above the flat ground, wavelengths
                          0.4 - 5 m, M in 0 - 0.5 m                             [0]
  --facade-relief         street facades get floor bands and piers (window recesses),
                          balconies and ground-floor pillars

LiDAR
  --lidar MODEL           OS1-64 | OS1-128 | VLP-16 | VLP-32C | HDL-32E | PandarXT32 |
                          Mid-360                                           [OS1-64]
  --lidar-mode MODE       Ouster: 512x10 1024x10 2048x10 512x20 1024x20; Velodyne: 5-20 (Hz);
                          PandarXT32: 5, 10, 20 (Hz)
  --range-noise M         1-sigma range noise [m]                           [model's]
  --dropout P             probability that a return is lost                 [0.005]
  --min-range M, --max-range M                                              [model's]
  --extrinsic X,Y,Z,R,P,Y pose of the LiDAR in the IMU frame: metres, then roll, pitch,
                          yaw in degrees (T_imu_lidar)                      [0,0,0.1,0,0,0]

IMU
  --imu-rate HZ           100 - 1000                                        [200]
  --gyro-noise D          white noise density [rad/s/sqrt(Hz)]             [1.7e-4]
  --accel-noise D         white noise density [m/s^2/sqrt(Hz)]             [2.0e-3]
  --gyro-bias-rw D        bias random walk [rad/s^2/sqrt(Hz)]               [2.0e-5]
  --accel-bias-rw D       bias random walk [m/s^3/sqrt(Hz)]                 [3.0e-4]
  --gyro-bias X,Y,Z       constant initial bias [rad/s]                     [random, ~0.002]
  --accel-bias X,Y,Z      constant initial bias [m/s^2]                     [random, ~0.05]
  --gyro-range R          saturation per axis [rad/s], 0 = none             [0]
  --accel-range R         saturation per axis [m/s^2], 0 = none             [0]
  --clock-offset S        IMU clock minus LiDAR clock [s]                   [0]

Recording faults (seeded; what was done goes to sim.json "faults"; see tools/FORMATS.md)
  --packet-loss P         fraction of LiDAR packets lost (0 - 0.9), per packet of the sensor's
                          wire layout: their points leave scans/*.pcd and the packets the pcap
  --packet-loss-burst L   lose them in runs of mean length L packets (Gilbert model, L >= 1)
                                                                [independent losses]
  --lidar-outage S,D      no LiDAR packet meets [S, S + D) s after the start; pairs S,D,S,D..
                          or repeated; ground truth in DIR/lidar_lost_packets.csv
  --imu-dropout S,D       no IMU sample in [S, S + D) s after the start, in imu.csv and in every
                          IMU log and packet stream; pairs or repeated
  --imu-delay S           the host receives each IMU sample S later (0 - 1 s): in the host
                          receive stamps of imu.candump and imu_xbus_times.csv [0]
  --imu-jitter S          plus a Gaussian of this sigma per sample (0 - 0.1 s); per-sample truth
                          in DIR/imu_delay.csv                                  [0]
  --extrinsic-error D,M   write DIR/extrinsic_hint.set: the extrinsic rotated by D degrees and
                          moved by M metres (seeded directions), for liod-replay --set-file

Output
  --wire FORMAT           also write the sensor's own wire format: ouster (OS1-* only):
                          DIR/ouster.pcap (lidar packets RNG19_RFL8_SIG16_NIR16 on UDP 7502,
                          LEGACY IMU packets on 7503, IPv4-fragmented at MTU 1500) and
                          DIR/ouster_metadata.json (the simulated unit's calibration);
                          velodyne (VLP-16, VLP-32C, HDL-32E): DIR/velodyne.pcap (1206-byte data
                          packets, strongest return, on UDP 2368; position packets with PPS
                          locked and GPRMC on 8308) and DIR/velodyne_calibration.yaml when the
                          simulated unit differs from the decoder's built-in table;
                          livox (Mid-360): DIR/livox.pcap (SDK2 cartesian point packets on 56301,
                          IMU packets of the simulated IMU on 56401);
                          hesai (PandarXT32): DIR/hesai.pcap (1080-byte data packets, strongest
                          return, 4 mm unit, UTC stamps and UDP sequence, on UDP 2368) and the
                          unit's DIR/hesai_angle_correction.csv, DIR/hesai_firetime_correction.csv
                          (the decoder's built-in XT32 tables). No IMU in the pcap: add --imu-log.
  --imu-log LIST          external IMU logs of the simulated IMU, comma-separated:
                          candump: DIR/imu.candump (candump -l, J1939 ARI + ACCS from source
                          address 0x80 on can0, stamped on the LiDAR clock + 0.5 ms);
                          xbus: DIR/imu.xbus (Xsens MTData2 byte stream) and
                          DIR/imu_xbus_times.csv (each message's host receive time)
  --bag PATH              also write the recording as a ROS 2 bag of sensor_msgs/msg/PointCloud2
                          on /ouster/points (ouster-ros's point layout, one row per sweep,
                          frame os_lidar, stamped at the sweep's start, logged at its end) and
                          sensor_msgs/msg/Imu on /ouster/imu (frame os_imu, no orientation,
                          logged at the sample time): PATH.mcap -> one MCAP file; otherwise a
                          rosbag2 sqlite3 directory PATH (must not exist); see tools/FORMATS.md
  --bag-compression C     MCAP chunk compression: none | zstd | lz4          [zstd]
  --threads N             sweeps simulated in parallel                      [cores]
  --perturbed             also write perturbed.tum: the ground truth at 10 Hz with a known
                          drift and noise (a stand-in estimate to exercise liod-eval)
  --quiet                 print only the summary line
  --help

Writes DIR/sim.json, DIR/scans.csv, DIR/scans/NNNNNN.pcd, DIR/imu.csv, DIR/groundtruth.tum,
DIR/imu_bias.csv; with agents, foliage or rough ground also DIR/labels/NNNNNN.bin (a label per
point) and with agents DIR/agents.csv; see tools/FORMATS.md.
)";

liod::sim::MotionKind default_motion(liod::sim::SceneKind s) {
  using liod::sim::MotionKind;
  using liod::sim::SceneKind;
  switch (s) {
    case SceneKind::kRoom:
      return MotionKind::kHandheld;
    case SceneKind::kCorridor:
      return MotionKind::kWalk;
    case SceneKind::kTunnel:
    case SceneKind::kHighway:
      return MotionKind::kHighway;
    default:
      return MotionKind::kDrive;
  }
}

json vec_json(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

Eigen::Isometry3d pose_from_xyzrpy(const std::vector<double>& v) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  T.linear() = (Eigen::AngleAxisd(v[5] * kDeg, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(v[4] * kDeg, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(v[3] * kDeg, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  return T;
}

// A stand-in estimate for exercising the evaluation: the ground truth at 10 Hz with a yaw drift of
// 0.5 deg per 100 m, a 0.4 % scale error in the travelled distance and 2 cm white noise.
std::vector<liod::StampedPose> perturbed_copy(const std::vector<liod::StampedPose>& gt,
                                              std::uint64_t seed) {
  std::vector<liod::StampedPose> out;
  std::mt19937_64 rng(seed ^ 0x5045525455ULL);
  std::normal_distribution<double> noise(0.0, 0.02);
  double dist = 0.0;
  Eigen::Vector3d est = gt.empty() ? Eigen::Vector3d::Zero() : gt.front().p;
  Eigen::Vector3d prev = est;
  liod::StampNs next = gt.empty() ? 0 : gt.front().stamp_ns;
  for (const liod::StampedPose& g : gt) {
    const Eigen::Vector3d step = g.p - prev;
    prev = g.p;
    dist += step.norm();
    const double yaw = 0.5 * std::numbers::pi / 180.0 * dist / 100.0;
    const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    est += 1.004 * (Rz * step);
    if (g.stamp_ns < next) continue;
    next += liod::kNsPerSecond / 10;
    liod::StampedPose p = g;
    p.p = est + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    p.q = (Eigen::Quaterniond(Rz) * g.q).normalized();
    out.push_back(p);
  }
  return out;
}

/// The scene, the motion (procedural or from --trajectory) and the clock of `cfg`.
void parse_scene_and_motion(const Cli& cli, liod::sim::SimulationConfig& cfg) {
  cfg.seed = static_cast<std::uint64_t>(cli.integer("seed", 1, 0, INT64_MAX));
  const std::string scene_name = cli.str("scene", "street");
  if (!liod::sim::parse_scene_kind(scene_name, cfg.scene)) {
    throw CliError("--scene '" + scene_name +
                   "': allowed street, room, corridor, field, tunnel, highway");
  }
  cfg.motion.kind = default_motion(cfg.scene);
  if (cli.has("motion")) {
    const std::string m = cli.str("motion", "");
    if (!liod::sim::parse_motion_kind(m, cfg.motion.kind)) {
      throw CliError("--motion '" + m + "': allowed drive, walk, handheld, highway");
    }
  }
  if (cli.has("speed") && cfg.motion.kind == liod::sim::MotionKind::kHandheld) {
    throw CliError("--speed: the handheld motion has no cruise speed (drive, walk, highway)");
  }
  const double default_speed = cfg.scene == liod::sim::SceneKind::kTunnel &&
                                       cfg.motion.kind == liod::sim::MotionKind::kHighway
                                   ? 20.0
                                   : 0.0;
  cfg.motion.speed_mps = cli.real("speed", default_speed, 0.3, 60.0);
  cfg.motion.seed = cfg.seed;
  cfg.motion.duration_s = cli.real("duration", 30.0, 0.5, 36000.0);
  cfg.rest_s = cli.real("rest", 2.0, 0.0, 600.0);
  cfg.pass.start_offset_s = cli.real("start-offset", 0.0, 0.0, 36000.0);
  cfg.pass.reverse = cli.flag("reverse");
  cfg.pass.ramp_s = cli.real("pass-ramp", 0.0, 0.0, 60.0);
  if ((cfg.pass.reverse || cli.has("pass-ramp")) && !cfg.pass.active()) {
    throw CliError("--reverse and --pass-ramp need --start-offset S > 0");
  }
  cfg.clearance_m = cli.real("clearance", -1.0, 0.0, 50.0);
  cfg.start_ns = liod::from_seconds(cli.real("start-time", 1.7e9, 0.0, 4.0e9));
  if (cli.has("trajectory")) {
    liod::dataset::TrajectoryReadOptions opt;
    opt.kitti_frame = liod::dataset::KittiFrame::kBodyZUp;
    opt.kitti_times_path = cli.str("kitti-times", "");
    auto traj = liod::dataset::read_trajectory(cli.str("trajectory", ""),
                                               cli.str("trajectory-format", "auto"), opt);
    if (!traj) throw ToolFailure(1, traj.error());
    cfg.ground_truth_samples = std::move(*traj);
    cfg.max_duration_s = cli.real("max-duration", 0.0, 0.0, 1e6);
  }
}

/// The world's effects: agents, foliage, rough ground, facade relief.
void parse_world(const Cli& cli, liod::sim::SimulationConfig& cfg) {
  using liod::sim::SceneKind;
  liod::sim::WorldConfig& w = cfg.world;
  w.agents = static_cast<int>(cli.integer("agents", 0, 0, 10000));
  if (w.agents > 0 && (cfg.scene == SceneKind::kRoom || cfg.scene == SceneKind::kCorridor)) {
    throw CliError("--agents: the " + std::string(liod::sim::scene_kind_name(cfg.scene)) +
                   " scene has no lanes or sidewalks (street, field, tunnel, highway)");
  }
  w.foliage = cli.real("foliage", 0.0, 0.0, 1.0);
  w.rough_ground_m = cli.real("rough-ground", 0.0, 0.0, 0.5);
  w.facade_relief = cli.flag("facade-relief");
  if (w.facade_relief && cfg.scene != SceneKind::kStreet) {
    throw CliError("--facade-relief: only the street scene has facades");
  }
}

/// The LiDAR, its noise and its extrinsic.
void parse_lidar(const Cli& cli, liod::sim::SimulationConfig& cfg) {
  cfg.lidar = cli.str("lidar", "OS1-64");
  cfg.lidar_mode = cli.str("lidar-mode", "");
  cfg.noise.range_sigma_m = cli.real("range-noise", -1.0, 0.0, 1.0);
  cfg.noise.dropout_probability = cli.real("dropout", 0.005, 0.0, 1.0);
  cfg.noise.min_range_m = cli.real("min-range", -1.0, 0.0, 1000.0);
  cfg.noise.max_range_m = cli.real("max-range", -1.0, 0.0, 1000.0);
  cfg.T_imu_lidar = pose_from_xyzrpy(cli.reals("extrinsic", 6, {0.0, 0.0, 0.1, 0.0, 0.0, 0.0}));
}

/// The IMU model: rate, noise, initial biases (seeded defaults), saturation and clock offset.
void parse_imu(const Cli& cli, std::uint64_t seed, liod::sim::ImuModel& imu) {
  imu.rate_hz = cli.real("imu-rate", 200.0, 100.0, 1000.0);
  imu.gyro_noise_density = cli.real("gyro-noise", imu.gyro_noise_density, 0.0, 1.0);
  imu.accel_noise_density = cli.real("accel-noise", imu.accel_noise_density, 0.0, 10.0);
  imu.gyro_bias_random_walk = cli.real("gyro-bias-rw", imu.gyro_bias_random_walk, 0.0, 1.0);
  imu.accel_bias_random_walk = cli.real("accel-bias-rw", imu.accel_bias_random_walk, 0.0, 10.0);
  // Default initial biases: seeded, of typical MEMS magnitude.
  std::mt19937_64 rng(seed ^ 0x42494153ULL);
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Vector3d bg(0.002 * n(rng), 0.002 * n(rng), 0.002 * n(rng));
  const Eigen::Vector3d ba(0.05 * n(rng), 0.05 * n(rng), 0.05 * n(rng));
  const auto g = cli.reals("gyro-bias", 3, {bg.x(), bg.y(), bg.z()});
  const auto a = cli.reals("accel-bias", 3, {ba.x(), ba.y(), ba.z()});
  imu.gyro_bias_initial = Eigen::Vector3d(g[0], g[1], g[2]);
  imu.accel_bias_initial = Eigen::Vector3d(a[0], a[1], a[2]);
  imu.gyro_range_radps = cli.real("gyro-range", 0.0, 0.0, 1000.0);
  imu.accel_range_mps2 = cli.real("accel-range", 0.0, 0.0, 10000.0);
  imu.clock_offset_s = cli.real("clock-offset", 0.0, -10.0, 10.0);
}

/// The PandarXT32 is simulated by liod_simwire (hesai_wire.hpp), not by liod_sim's model table: for
/// it, `sim_cfg` gets a stand-in spinning model and the XT32's own model is returned.
std::optional<liod::sim::LidarModel> own_lidar_model(const liod::sim::SimulationConfig& cfg,
                                                     liod::sim::SimulationConfig& sim_cfg) {
  if (const auto names = liod::sim::lidar_model_names();
      cfg.lidar != liod::simwire::kXt32ModelName &&
      std::find(names.begin(), names.end(), cfg.lidar) == names.end()) {
    std::string allowed;
    for (const std::string& n : names) allowed += n + ", ";
    throw CliError("--lidar '" + cfg.lidar + "': allowed " + allowed +
                   std::string(liod::simwire::kXt32ModelName));
  }
  if (cfg.lidar != liod::simwire::kXt32ModelName) return std::nullopt;
  auto m = liod::simwire::xt32_lidar_model(cfg.lidar_mode);
  if (!m) throw ToolFailure(2, m.error());
  sim_cfg.lidar = "HDL-32E";
  sim_cfg.lidar_mode = "";
  return std::move(*m);
}

/// The external IMU logs asked for with --imu-log.
struct ImuLogs {
  bool candump = false;
  bool xbus = false;
};

ImuLogs parse_imu_logs(const Cli& cli) {
  ImuLogs logs;
  const std::string list = cli.str("imu-log", "");
  std::size_t begin = 0;
  while (begin <= list.size() && !list.empty()) {
    const std::size_t comma = std::min(list.find(',', begin), list.size());
    const std::string item = list.substr(begin, comma - begin);
    if (item == "candump") {
      logs.candump = true;
    } else if (item == "xbus") {
      logs.xbus = true;
    } else {
      throw CliError("--imu-log '" + list + "': item '" + item + "': allowed candump, xbus");
    }
    begin = comma + 1;
  }
  return logs;
}

/// The wire format --wire names.
liod::simwire::WireFormat parse_wire(const Cli& cli) {
  const std::string wire = cli.str("wire", "none");
  liod::simwire::WireFormat format = liod::simwire::WireFormat::kNone;
  if (!liod::simwire::parse_wire_format(wire, format)) {
    throw CliError("--wire '" + wire + "': allowed none, ouster, velodyne, livox, hesai");
  }
  return format;
}

/// The wire recording of `format` in `out_dir`, or null for none.
std::unique_ptr<liod::simwire::WireRecording> open_wire(liod::simwire::WireFormat format,
                                                        const std::filesystem::path& out_dir,
                                                        const liod::sim::ScanSimulator& lidar,
                                                        const liod::tools::AppliedFaults& faults,
                                                        const Eigen::Isometry3d& T_imu_lidar) {
  if (format == liod::simwire::WireFormat::kNone) return nullptr;
  auto recording =
      liod::simwire::WireRecording::create(format, out_dir, lidar, faults.imu(), T_imu_lidar);
  if (!recording) {
    if (recording.error().bad_argument) throw CliError(recording.error().message);
    throw ToolFailure(1, recording.error().message);
  }
  (*recording)->set_packet_loss(faults.packet_loss());
  return std::move(*recording);
}

/// Writes DIR/labels/NNNNNN.bin: one PointLabel byte per point, in the PCD's order. Returns an
/// error message, empty on success.
std::string write_labels(const std::filesystem::path& dir, std::size_t k,
                         const std::vector<std::uint8_t>& labels) {
  char name[32];
  std::snprintf(name, sizeof(name), "%06zu.bin", k);
  const std::filesystem::path p = dir / name;
  std::ofstream f(p, std::ios::binary);
  f.write(reinterpret_cast<const char*>(labels.data()),
          static_cast<std::streamsize>(labels.size()));
  f.close();
  return f ? std::string() : p.string() + ": write failed";
}

/// Writes DIR/agents.csv: every agent's pose every 0.1 s over the sequence.
std::expected<void, std::string> write_agents_csv(const std::filesystem::path& p,
                                                  const liod::sim::Simulation& sim) {
  std::FILE* f = std::fopen(p.c_str(), "w");
  bool ok = f != nullptr;
  if (ok) {
    std::fputs("stamp_ns,id,kind,active,x_m,y_m,z_m,yaw_rad,shape,half_x_m,half_y_m,half_z_m\n", f);
    const liod::StampNs t0 = sim.trajectory().start_ns();
    const liod::StampNs t1 = sim.trajectory().end_ns();
    for (liod::StampNs t = t0; t <= t1; t += liod::kNsPerSecond / 10) {
      for (const liod::sim::Agent& a : sim.effects().agents) {
        const liod::sim::Agent::State s = a.state(t);
        const Eigen::Vector3d c = s.T_world_agent.translation();
        const Eigen::Matrix3d R = s.T_world_agent.linear();
        std::fprintf(
            f, "%lld,%u,%s,%d,%.4f,%.4f,%.4f,%.6f,%s,%.3f,%.3f,%.3f\n", static_cast<long long>(t),
            a.id, std::string(liod::sim::agent_kind_name(a.kind)).c_str(), s.active ? 1 : 0, c.x(),
            c.y(), c.z(), std::atan2(R(1, 0), R(0, 0)), a.cylinder ? "cylinder" : "box",
            a.half_extents.x(), a.half_extents.y(), a.half_extents.z());
      }
    }
    ok = std::fclose(f) == 0;
  }
  if (!ok) return std::unexpected(p.string() + ": write failed");
  return {};
}

/// sim.json's "world" section: the effects, what they did, the scene's sparse features.
json world_json(const liod::sim::SimulationConfig& cfg, const liod::sim::Simulation& sim,
                const liod::sim::SweepStats& total) {
  const liod::sim::WorldEffects& fx = sim.effects();
  json agents = {{"requested", cfg.world.agents}, {"placed", fx.agents.size()}};
  for (const auto kind : {liod::sim::AgentKind::kCar, liod::sim::AgentKind::kParkedCar,
                          liod::sim::AgentKind::kPedestrian}) {
    agents[std::string(liod::sim::agent_kind_name(kind))] =
        std::count_if(fx.agents.begin(), fx.agents.end(),
                      [&](const liod::sim::Agent& a) { return a.kind == kind; });
  }
  json foliage = {{"density", cfg.world.foliage}, {"volumes", fx.foliage_volumes.size()}};
  const char* kinds[] = {"canopies", "bushes", "grass_patches"};
  for (int k = 0; k < 3; ++k) {
    foliage[kinds[k]] = std::count_if(
        fx.foliage_volumes.begin(), fx.foliage_volumes.end(),
        [&](const liod::sim::FoliageVolume& v) { return static_cast<int>(v.kind) == k; });
  }
  json features = json::array();
  for (const liod::sim::SceneFeature& f : sim.features()) {
    features.push_back({{"s_m", f.s_m}, {"x_m", f.xy.x()}, {"y_m", f.xy.y()}, {"kind", f.kind}});
  }
  return {{"agents", agents},
          {"foliage", foliage},
          {"rough_ground_m", cfg.world.rough_ground_m},
          {"facade_relief", cfg.world.facade_relief},
          {"features", features},
          {"returns",
           {{"static", total.returns - total.agent_returns - total.foliage_returns},
            {"agent", total.agent_returns},
            {"foliage", total.foliage_returns}}}};
}

/// Simulates every sweep on `threads` threads into `writer` (and `wire` when not null); each sweep
/// is deterministic on its own, so the output does not depend on the thread count. Wire packets
/// must leave in time order while sweeps finish in any order: the recording reorders. The points
/// of lost packets (`faults`) are not written; nor is a sweep left without points. The wire
/// recording gets the whole sweep and leaves out the lost packets itself.
liod::sim::SweepStats simulate_sweeps(const liod::sim::ScanSimulator& lidar,
                                      liod::dataset::ScanIndexWriter& writer,
                                      liod::simwire::WireRecording* wire,
                                      liod::tools::AppliedFaults& faults, unsigned threads,
                                      bool progress, const std::filesystem::path* labels_dir) {
  const std::size_t n_sweeps = lidar.num_sweeps();
  std::atomic<std::size_t> next{0};
  std::mutex mu;
  std::string first_error;
  liod::sim::SweepStats total;
  std::size_t done = 0;
  const bool need_rays = (wire != nullptr && wire->needs_rays()) || faults.packet_loss() != nullptr;
  auto worker = [&] {
    for (std::size_t k = next++; k < n_sweeps; k = next++) {
      liod::sim::SweepStats st;
      std::vector<liod::sim::RayReturn> rays;
      std::vector<std::uint8_t> labels;
      std::vector<std::uint8_t>* labels_out = labels_dir != nullptr ? &labels : nullptr;
      liod::LidarScan scan = lidar.sweep(k, &st, need_rays ? &rays : nullptr, labels_out);
      std::optional<liod::LidarScan> kept;
      std::size_t lost = 0;
      if (faults.packet_loss() != nullptr) {
        kept = scan;
        std::vector<liod::sim::RayReturn> kept_rays = rays;
        lost = faults.drop_lost_points(*kept, kept_rays, labels_out);
      }
      const liod::LidarScan& out = kept ? *kept : scan;
      const bool written = !out.points.empty() || !kept;
      std::string label_error;
      if (labels_dir != nullptr && written) label_error = write_labels(*labels_dir, k, labels);
      std::lock_guard lock(mu);
      if (kept) faults.count_sweep(lost, out.points.empty());
      if (written) {
        if (auto r = writer.write(k, out); !r && first_error.empty()) first_error = r.error();
      }
      if (!label_error.empty() && first_error.empty()) first_error = label_error;
      if (wire != nullptr) {
        auto r = wire->add_sweep(k, std::move(scan), std::move(rays));
        if (!r && first_error.empty()) first_error = r.error();
      }
      total.rays += st.rays;
      total.returns += st.returns;
      total.dropped_noise += st.dropped_noise;
      total.out_of_range += st.out_of_range;
      total.agent_returns += st.agent_returns;
      total.foliage_returns += st.foliage_returns;
      ++done;
      if (progress && (done % 50 == 0 || done == n_sweeps)) {
        std::fprintf(stderr, "\rliod-sim: %zu / %zu sweeps", done, n_sweeps);
      }
    }
  };
  std::vector<std::thread> pool;
  for (unsigned i = 0; i < threads; ++i) pool.emplace_back(worker);
  for (std::thread& t : pool) t.join();
  if (progress && n_sweeps > 0) std::fputs("\n", stderr);
  if (!first_error.empty()) throw ToolFailure(1, first_error);
  return total;
}

/// Writes imu_bias.csv: the simulated biases at every IMU sample.
std::expected<void, std::string> write_imu_bias_csv(const std::filesystem::path& p,
                                                    const liod::sim::ImuSimulation& s) {
  std::FILE* f = std::fopen(p.c_str(), "w");
  bool ok = f != nullptr;
  if (ok) {
    std::fputs(
        "stamp_ns,bg_x_radps,bg_y_radps,bg_z_radps,ba_x_mps2,ba_y_mps2,"
        "ba_z_mps2\n",
        f);
    for (std::size_t i = 0; i < s.samples.size(); ++i) {
      std::fprintf(f, "%lld,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g\n",
                   static_cast<long long>(s.samples[i].stamp_ns), s.gyro_bias[i].x(),
                   s.gyro_bias[i].y(), s.gyro_bias[i].z(), s.accel_bias[i].x(), s.accel_bias[i].y(),
                   s.accel_bias[i].z());
    }
    ok = std::fclose(f) == 0;
  }
  if (!ok) return std::unexpected(p.string() + ": write failed");
  return {};
}

/// What the external IMU logs wrote, for sim.json.
struct ImuLogSummaries {
  std::optional<liod::simwire::CandumpLogSummary> candump;
  std::optional<liod::simwire::XbusLogSummary> xbus;
  liod::simwire::CandumpLogOptions candump_options;
  liod::simwire::XbusLogFileOptions xbus_options;
};

/// Writes imu.csv, groundtruth.tum, perturbed.tum (--perturbed), imu_bias.csv and the external IMU
/// logs; the first error (in that order) ends the run.
ImuLogSummaries write_ground_truth_and_imu(const Cli& cli, const std::filesystem::path& out_dir,
                                           const liod::sim::Simulation& sim,
                                           const liod::sim::SimulationConfig& cfg,
                                           const ImuLogs& logs,
                                           const liod::tools::AppliedFaults& faults) {
  const std::vector<liod::StampedPose> gt = sim.ground_truth();
  std::vector<std::expected<void, std::string>> results;
  results.push_back(liod::dataset::write_imu_csv(out_dir / "imu.csv", faults.imu()));
  results.push_back(liod::dataset::write_tum(out_dir / "groundtruth.tum", gt));
  if (cli.flag("perturbed")) {
    results.push_back(
        liod::dataset::write_tum(out_dir / "perturbed.tum", perturbed_copy(gt, cfg.seed)));
  }
  results.push_back(write_imu_bias_csv(out_dir / "imu_bias.csv", sim.imu()));
  const auto clock_offset_ns = liod::from_seconds(cfg.imu.clock_offset_s);
  ImuLogSummaries out;
  out.candump_options.host_delay_ns = faults.host_delay_ns();
  out.xbus_options.host_delay_ns = faults.host_delay_ns();
  if (logs.candump) {
    auto r = liod::simwire::write_imu_candump(out_dir / "imu.candump", faults.imu(),
                                              clock_offset_ns, out.candump_options);
    if (r) {
      out.candump = *r;
    } else {
      results.emplace_back(std::unexpected(r.error()));
    }
  }
  if (logs.xbus) {
    auto r = liod::simwire::write_imu_xbus(out_dir / "imu.xbus", out_dir / "imu_xbus_times.csv",
                                           faults.imu(), cfg.start_ns, clock_offset_ns,
                                           out.xbus_options);
    if (r) {
      out.xbus = *r;
    } else {
      results.emplace_back(std::unexpected(r.error()));
    }
  }
  for (const auto& r : results) {
    if (!r) throw ToolFailure(1, r.error());
  }
  return out;
}

/// sim.json's "motion" section.
json motion_json(const Cli& cli, const liod::sim::SimulationConfig& cfg,
                 const liod::sim::Simulation& sim) {
  json m;
  if (cfg.ground_truth_samples.empty()) {
    m = {{"source", "procedural"},
         {"kind", std::string(liod::sim::motion_kind_name(cfg.motion.kind))},
         {"duration_s", cfg.motion.duration_s}};
  } else {
    m = {{"source", "file"},
         {"file", cli.str("trajectory", "")},
         {"format", cli.str("trajectory-format", "auto")},
         {"poses", cfg.ground_truth_samples.size()},
         {"max_duration_s", cfg.max_duration_s},
         {"knot_dt_s", cfg.knot_dt_s}};
  }
  m["rest_s"] = sim.applied_rest_s();
  if (!sim.rest_note().empty()) m["rest_note"] = sim.rest_note();
  return m;
}

/// sim.json's "pass" section: which pass through the scene this is and where it starts.
json pass_json(const liod::sim::SimulationConfig& cfg, const liod::sim::Simulation& sim) {
  const liod::StampedPose p0 = sim.start_pose();
  json j = {{"name", cfg.pass.active() ? "B" : "A"},
            {"start_offset_s", cfg.pass.start_offset_s},
            {"reverse", cfg.pass.reverse},
            {"frame", "scene"},
            {"start_pose_world",
             {{"translation_m", vec_json(p0.p)},
              {"rotation_wxyz", json::array({p0.q.w(), p0.q.x(), p0.q.y(), p0.q.z()})}}}};
  if (cfg.pass.active()) j["ramp_s"] = cfg.pass.ramp_s;
  return j;
}

/// sim.json's "lidar", "extrinsic" and "imu" sections.
void sensors_json(const liod::sim::SimulationConfig& cfg, const liod::sim::LidarModel& lm,
                  json& j) {
  const Eigen::Quaterniond q_il(cfg.T_imu_lidar.linear());
  const liod::sim::ImuModel& imu = cfg.imu;
  j["lidar"] = {
      {"model", lm.name},
      {"mode", cfg.lidar_mode},
      {"frame_rate_hz", lm.frame_rate_hz},
      {"beams", lm.pattern == liod::sim::LidarPattern::kSpinning ? static_cast<int>(lm.num_beams())
                                                                 : lm.lines},
      {"range_sigma_m", cfg.noise.range_sigma_m >= 0 ? cfg.noise.range_sigma_m : lm.range_sigma_m},
      {"dropout_probability", cfg.noise.dropout_probability},
      {"min_range_m", cfg.noise.min_range_m >= 0 ? cfg.noise.min_range_m : lm.min_range_m},
      {"max_range_m", cfg.noise.max_range_m >= 0 ? cfg.noise.max_range_m : lm.max_range_m},
      {"range_resolution_m", lm.range_resolution_m}};
  j["extrinsic"] = {{"frame", "T_imu_lidar: p_imu = R * p_lidar + t"},
                    {"translation_m", vec_json(cfg.T_imu_lidar.translation())},
                    {"rotation_wxyz", json::array({q_il.w(), q_il.x(), q_il.y(), q_il.z()})}};
  j["imu"] = {{"rate_hz", imu.rate_hz},
              {"gyro_noise_density", imu.gyro_noise_density},
              {"accel_noise_density", imu.accel_noise_density},
              {"gyro_bias_random_walk", imu.gyro_bias_random_walk},
              {"accel_bias_random_walk", imu.accel_bias_random_walk},
              {"gyro_bias_initial", vec_json(imu.gyro_bias_initial)},
              {"accel_bias_initial", vec_json(imu.accel_bias_initial)},
              {"gravity_mps2", imu.gravity_mps2},
              {"gyro_range_radps", imu.gyro_range_radps},
              {"accel_range_mps2", imu.accel_range_mps2}};
}

/// sim.json's "imu_logs" section and their files.
void imu_logs_json(const ImuLogSummaries& logs, json& j) {
  if (logs.candump) {
    j["files"]["imu_candump"] = "imu.candump";
    j["imu_logs"]["candump"] = {{"protocol", "j1939"},
                                {"interface", logs.candump_options.interface},
                                {"source_address", logs.candump_options.source_address},
                                {"axis_order", "payload_slots"},
                                {"frames", logs.candump->frames},
                                {"clamped_axes", logs.candump->clamped_axes},
                                {"stamps", "host receive time on the LiDAR clock"},
                                {"latency_ns", logs.candump_options.latency_ns},
                                {"frame_spacing_ns", logs.candump_options.frame_spacing_ns}};
  }
  if (logs.xbus) {
    j["files"]["imu_xbus"] = "imu.xbus";
    j["files"]["imu_xbus_times"] = "imu_xbus_times.csv";
    j["imu_logs"]["xbus"] = {
        {"messages", logs.xbus->messages},
        {"bytes", logs.xbus->bytes},
        {"content",
         "MTData2: PacketCounter, SampleTimeFine, Acceleration and RateOfTurn "
         "(float32), StatusWord"},
        {"device_clock",
         "SampleTimeFine = (imu stamp - clock.start_ns + "
         "device_uptime_at_start_ns) / 100 us"},
        {"device_uptime_at_start_ns", logs.xbus_options.device_uptime_at_start_ns},
        {"receive_time", "host_receive_ns = LiDAR-clock sample time + latency_ns"},
        {"latency_ns", logs.xbus_options.latency_ns}};
  }
}

/// Points written over all sweeps.
std::size_t points_total(const liod::dataset::ScanIndexWriter& writer) {
  std::size_t n = 0;
  for (const auto& e : writer.entries()) n += e.points;
  return n;
}

/// sim.json: every parameter, the seed and summary figures (without the wire and IMU logs).
json recording_json(const Cli& cli, const liod::sim::SimulationConfig& cfg,
                    const liod::sim::Simulation& sim, const liod::sim::LidarModel& lm,
                    const liod::dataset::ScanIndexWriter& writer,
                    const liod::sim::SweepStats& total) {
  const liod::sim::MotionSummary ms = sim.motion_summary();
  json j;
  j["format"] = "liod-sim recording";
  j["format_version"] = 1;
  j["seed"] = cfg.seed;
  j["scene"] = {{"kind", std::string(liod::sim::scene_kind_name(cfg.scene))},
                {"clearance_m", cfg.clearance_m},
                {"primitives", sim.scene().size()}};
  j["motion"] = motion_json(cli, cfg, sim);
  j["pass"] = pass_json(cfg, sim);
  j["clock"] = {{"start_ns", cfg.start_ns},
                {"lidar_clock", "true time"},
                {"imu_clock_offset_s", cfg.imu.clock_offset_s}};
  sensors_json(cfg, lm, j);
  j["summary"] = {{"duration_s", ms.duration_s},
                  {"path_length_m", ms.path_length_m},
                  {"max_speed_mps", ms.max_speed_mps},
                  {"max_angular_rate_radps", ms.max_angular_rate_radps},
                  {"max_accel_mps2", ms.max_accel_mps2},
                  {"scans", writer.entries().size()},
                  {"points", points_total(writer)},
                  {"rays", total.rays},
                  {"dropped", total.dropped_noise},
                  {"out_of_range", total.out_of_range},
                  {"imu_samples", sim.imu().samples.size()}};
  j["files"] = {{"scans", "scans.csv"},
                {"imu", "imu.csv"},
                {"groundtruth", "groundtruth.tum"},
                {"imu_bias", "imu_bias.csv"}};
  return j;
}

/// The two human-readable summary lines (not with --quiet).
void print_summary(const liod::sim::SimulationConfig& cfg, const liod::sim::Simulation& sim,
                   const liod::sim::LidarModel& lm, const liod::dataset::ScanIndexWriter& writer,
                   const std::filesystem::path& out_dir, double wall_s, double setup_s) {
  const liod::sim::MotionSummary ms = sim.motion_summary();
  std::printf(
      "scene %s (%zu primitives), %s motion, %.1f s, path %.1f m, max %.1f "
      "m/s, "
      "%.2f rad/s, %.1f m/s^2\n",
      std::string(liod::sim::scene_kind_name(cfg.scene)).c_str(), sim.scene().size(),
      cfg.ground_truth_samples.empty()
          ? std::string(liod::sim::motion_kind_name(cfg.motion.kind)).c_str()
          : "recorded",
      ms.duration_s, ms.path_length_m, ms.max_speed_mps, ms.max_angular_rate_radps,
      ms.max_accel_mps2);
  std::printf(
      "%s: %zu sweeps, %.0f points/sweep; IMU %zu samples at %.0f Hz; "
      "wrote %s in %.1f s "
      "(set-up %.1f s)\n",
      lm.name.c_str(), writer.entries().size(),
      writer.entries().empty() ? 0.0
                               : static_cast<double>(points_total(writer)) /
                                     static_cast<double>(writer.entries().size()),
      sim.imu().samples.size(), cfg.imu.rate_hz, out_dir.c_str(), wall_s, setup_s);
}

/// Writes `j` to DIR/sim.json.
void write_sim_json(const std::filesystem::path& out_dir, const json& j) {
  std::ofstream f(out_dir / "sim.json");
  f << j.dump(2) << '\n';
  if (!f) throw ToolFailure(1, (out_dir / "sim.json").string() + ": write failed");
}

/// --bag and --bag-compression; nothing without --bag.
std::optional<liod::tools::RosBagOptions> parse_bag(const Cli& cli) {
  if (!cli.has("bag")) {
    if (cli.has("bag-compression")) throw CliError("--bag-compression needs --bag FILE.mcap");
    return std::nullopt;
  }
  liod::tools::RosBagOptions bag;
  bag.path = cli.str("bag", "");
  const std::string c = cli.str("bag-compression", "zstd");
  if (!liod::bag::parse_mcap_compression(c, bag.compression)) {
    throw CliError("--bag-compression '" + c + "': allowed none, zstd, lz4");
  }
  if (cli.has("bag-compression") && bag.path.extension() != ".mcap") {
    throw CliError("--bag-compression: only for an MCAP bag (--bag FILE.mcap)");
  }
  return bag;
}

/// The recording in `out_dir` written again as the ROS 2 bag `bag`.
liod::tools::RosBagSummary write_bag(const std::filesystem::path& out_dir,
                                     const liod::sim::ImuModel& imu,
                                     liod::tools::RosBagOptions& bag) {
  // Discrete white noise: variance = density^2 * rate.
  bag.gyro_variance = imu.gyro_noise_density * imu.gyro_noise_density * imu.rate_hz;
  bag.accel_variance = imu.accel_noise_density * imu.accel_noise_density * imu.rate_hz;
  auto r = liod::tools::write_ros_bag(out_dir, bag);
  if (!r) throw ToolFailure(1, r.error());
  return *r;
}

/// sim.json's "ros_bag" section and file.
void bag_json(const liod::tools::RosBagOptions& bag, const liod::tools::RosBagSummary& summary,
              json& j) {
  j["files"]["ros_bag"] = bag.path.string();
  j["ros_bag"] = {{"storage", summary.storage},
                  {"clouds", summary.clouds},
                  {"imu", summary.imu},
                  {"topics", {"/ouster/points", "/ouster/imu"}}};
}

int run(int argc, char** argv) {
  std::set<std::string> options = {"out",          "scene",
                                   "motion",       "duration",
                                   "trajectory",   "trajectory-format",
                                   "kitti-times",  "max-duration",
                                   "rest",         "clearance",
                                   "seed",         "start-time",
                                   "lidar",        "lidar-mode",
                                   "range-noise",  "dropout",
                                   "min-range",    "max-range",
                                   "extrinsic",    "imu-rate",
                                   "gyro-noise",   "accel-noise",
                                   "gyro-bias-rw", "accel-bias-rw",
                                   "gyro-bias",    "accel-bias",
                                   "gyro-range",   "accel-range",
                                   "clock-offset", "threads",
                                   "wire",         "imu-log",
                                   "speed",        "agents",
                                   "foliage",      "rough-ground",
                                   "start-offset", "pass-ramp",
                                   "bag",          "bag-compression"};
  for (const std::string& o : liod::tools::fault_option_names()) options.insert(o);
  const Cli cli(argc, argv, std::move(options),
                {"help", "perturbed", "quiet", "facade-relief", "reverse"});
  if (cli.flag("help")) {
    std::fputs(kHelp, stdout);
    return 0;
  }
  const auto wall0 = std::chrono::steady_clock::now();
  const std::filesystem::path out_dir = cli.required("out");
  const bool quiet = cli.flag("quiet");
  std::optional<liod::tools::RosBagOptions> bag = parse_bag(cli);

  liod::sim::SimulationConfig cfg;
  parse_scene_and_motion(cli, cfg);
  parse_world(cli, cfg);
  parse_lidar(cli, cfg);
  parse_imu(cli, cfg.seed, cfg.imu);
  const liod::tools::FaultFlags fault_flags =
      liod::tools::parse_faults(cli, cfg.seed, cfg.start_ns);
  const auto hw = std::max(1U, std::thread::hardware_concurrency());
  const auto threads = static_cast<unsigned>(cli.integer("threads", hw, 1, 256));

  liod::sim::SimulationConfig sim_cfg = cfg;
  std::optional<liod::sim::LidarModel> own_model = own_lidar_model(cfg, sim_cfg);
  auto sim_or = liod::sim::Simulation::create(sim_cfg);
  if (!sim_or) throw ToolFailure(2, sim_or.error());
  const liod::sim::Simulation& sim = *sim_or;
  std::optional<liod::sim::ScanSimulator> own_lidar;
  if (own_model) {
    liod::sim::ScanSimConfig lc = sim.lidar().config();
    lc.model = std::move(*own_model);
    own_lidar.emplace(sim.scene(), sim.trajectory(), std::move(lc), sim.lidar().effects());
  }
  const liod::sim::ScanSimulator& lidar = own_lidar ? *own_lidar : sim.lidar();
  const auto t_setup = std::chrono::steady_clock::now();
  if (!sim.rest_note().empty()) std::fprintf(stderr, "liod-sim: %s\n", sim.rest_note().c_str());
  const bool progress = !quiet && ::isatty(STDERR_FILENO) == 1;

  liod::tools::AppliedFaults faults(fault_flags, lidar, sim.imu().samples,
                                    liod::from_seconds(cfg.imu.clock_offset_s), cfg.start_ns,
                                    sim.trajectory().end_ns(), cfg.T_imu_lidar, cfg.seed);
  auto writer = liod::dataset::ScanIndexWriter::create(out_dir);
  if (!writer) throw ToolFailure(1, writer.error());
  const liod::simwire::WireFormat wire_format = parse_wire(cli);
  const ImuLogs imu_logs = parse_imu_logs(cli);
  const auto wire = open_wire(wire_format, out_dir, lidar, faults, cfg.T_imu_lidar);
  const bool labelled = lidar.effects() != nullptr;
  const std::filesystem::path labels_dir = out_dir / "labels";
  if (labelled) {
    std::error_code ec;
    std::filesystem::create_directories(labels_dir, ec);
    if (ec) throw ToolFailure(1, labels_dir.string() + ": " + ec.message());
  }
  const liod::sim::SweepStats total = simulate_sweeps(lidar, *writer, wire.get(), faults, threads,
                                                      progress, labelled ? &labels_dir : nullptr);
  if (!sim.effects().agents.empty()) {
    if (auto r = write_agents_csv(out_dir / "agents.csv", sim); !r) throw ToolFailure(1, r.error());
  }
  if (auto r = writer->close(); !r) throw ToolFailure(1, r.error());
  if (wire) {
    if (auto r = wire->finish(); !r) throw ToolFailure(1, r.error());
  }
  std::optional<liod::tools::RosBagSummary> bag_summary;
  const ImuLogSummaries logs = write_ground_truth_and_imu(cli, out_dir, sim, cfg, imu_logs, faults);
  faults.write_files(out_dir, wire_format == liod::simwire::WireFormat::kOuster);
  if (bag) bag_summary = write_bag(out_dir, cfg.imu, *bag);

  const liod::sim::LidarModel& lm = lidar.config().model;
  const double wall_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  json j = recording_json(cli, cfg, sim, lm, *writer, total);
  if (labelled || !sim.features().empty() || cfg.world.facade_relief) {
    j["world"] = world_json(cfg, sim, total);
    if (labelled) j["files"]["labels"] = "labels/NNNNNN.bin";
    if (!sim.effects().agents.empty()) j["files"]["agents"] = "agents.csv";
  }
  if (cfg.motion.speed_mps > 0.0 && cfg.ground_truth_samples.empty()) {
    j["motion"]["speed_mps"] = cfg.motion.speed_mps;
  }
  if (wire) wire->describe(j);
  if (bag_summary) bag_json(*bag, *bag_summary, j);
  imu_logs_json(logs, j);
  faults.describe(j);
  write_sim_json(out_dir, j);
  const double setup_s = std::chrono::duration<double>(t_setup - wall0).count();
  if (!quiet) print_summary(cfg, sim, lm, *writer, out_dir, wall_s, setup_s);
  json line = j["summary"];
  line["out"] = out_dir.string();
  line["wall_s"] = wall_s;
  std::printf("%s\n", line.dump().c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const ToolFailure& e) {
    std::fprintf(stderr, "liod-sim: %s\n", e.what());
    return e.status;
  } catch (const CliError& e) {
    std::fprintf(stderr, "liod-sim: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "liod-sim: %s\n", e.what());
    return 1;
  }
}
