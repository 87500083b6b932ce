// The daemon's frames end to end (REP-103 / REP-105): liod starts from config/ouster.yaml with the
// IMU mounted off the robot's base (frames.imu_in_base: a 0.3 / -0.1 / 0.5 m lever arm, 90 deg
// yaw and 20 deg pitch), a simulated Ouster recording is sent to its UDP ports, and Cyclone
// readers in this process take what it publishes. The simulator's ground truth is the IMU's pose
// (groundtruth.tum); the base's truth is T_world_imu T_imu_base. Checked against it: every
// published odometry field of the base (position and orientation after one rigid alignment of
// the odom frame onto the simulator's world, linear and angular velocity in the base frame, no
// alignment needed); the odom frame's origin (the base's start pose, z up, yaw 0); /tf equal to
// the odometry; /tf_static (base -> imu_link, base -> lidar_link) as a late joiner gets it; the
// nav_msgs/Path bounded and equal to the last odometry poses; the body-frame cloud equal to the
// odom-frame cloud moved by the odometry of its scan. Stamps are on the sensor clock
// (publish.stamp_source sensor), the ground truth's.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "diagnostic_msgs.h"
#include "geometry_msgs.h"
#include "integration/process_helpers.hpp"
#include "integration/replay_helpers.hpp"
#include "liod/dataset/trajectory_io.hpp"
#include "liod/eval/metrics.hpp"
#include "liod/math/so3.hpp"
#include "liod/publish/frames.hpp"
#include "nav_msgs.h"
#include "sensor_msgs.h"
#include "tf2_msgs.h"
#include "unit/publish/cyclone_reader.hpp"

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

using liod::StampedPose;
using liod::StampNs;
using liod::publish::RigidTransform;
using liod::publish::testing::CycloneReader;
using liod::test_support::free_udp_port;
using liod::test_support::NotifySocket;
using liod::test_support::slurp;
using liod::test_support::spawn;
using liod::test_support::wait_child;

constexpr std::size_t kPathMaxPoses = 30;

/// The mounting under test: T_base_imu.
RigidTransform mounting() {
  const Eigen::Matrix3d R =
      (Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()) *
       Eigen::AngleAxisd(20.0 * std::numbers::pi / 180.0, Eigen::Vector3d::UnitY()))
          .toRotationMatrix();
  return {R, Eigen::Vector3d(0.3, -0.1, 0.5)};
}

std::string yaml_matrix(const Eigen::Matrix3d& R) {
  std::string s = "[";
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      char buf[40];
      std::snprintf(buf, sizeof buf, "%.17g", R(r, c));
      s += (r + c > 0 ? "," : "") + std::string(buf);
    }
  }
  return s + "]";
}

StampNs stamp_of(const builtin_interfaces_msg_dds__Time_& t) {
  return static_cast<StampNs>(t.sec) * liod::kNsPerSecond + static_cast<StampNs>(t.nanosec);
}

struct Odom {
  StampedPose pose;
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d w = Eigen::Vector3d::Zero();
  std::string frame, child;
};

StampedPose pose_of(StampNs stamp, const geometry_msgs_msg_dds__Pose_& p) {
  StampedPose s;
  s.stamp_ns = stamp;
  s.p = Eigen::Vector3d(p.position.x, p.position.y, p.position.z);
  s.q = Eigen::Quaterniond(p.orientation.w, p.orientation.x, p.orientation.y, p.orientation.z);
  return s;
}

struct Tf {
  std::string parent, child;
  StampedPose pose;
};

std::vector<Tf> transforms_of(const tf2_msgs_msg_dds__TFMessage_& m) {
  std::vector<Tf> out;
  for (std::uint32_t i = 0; i < m.transforms._length; ++i) {
    const auto& ts = m.transforms._buffer[i];
    Tf t;
    t.parent = ts.header.frame_id;
    t.child = ts.child_frame_id;
    t.pose.stamp_ns = stamp_of(ts.header.stamp);
    t.pose.p = {ts.transform.translation.x, ts.transform.translation.y, ts.transform.translation.z};
    t.pose.q = Eigen::Quaterniond(ts.transform.rotation.w, ts.transform.rotation.x,
                                  ts.transform.rotation.y, ts.transform.rotation.z);
    out.push_back(t);
  }
  return out;
}

struct Cloud {
  StampNs stamp_ns = 0;
  std::string frame;
  std::vector<Eigen::Vector3f> points;
};

Cloud cloud_of(const sensor_msgs_msg_dds__PointCloud2_& m) {
  Cloud c;
  c.stamp_ns = stamp_of(m.header.stamp);
  c.frame = m.header.frame_id;
  for (std::uint32_t i = 0; i < m.width && m.point_step == 16; ++i) {
    float xyz[3];
    std::memcpy(xyz, m.data._buffer + std::size_t{i} * 16, sizeof xyz);
    c.points.emplace_back(xyz[0], xyz[1], xyz[2]);
  }
  return c;
}

/// Everything a reader holds, taken until it has nothing for `quiet`.
template <typename T, typename F>
auto drain(CycloneReader<T>& reader, F&& f, std::chrono::milliseconds quiet = 500ms) {
  std::vector<decltype(f(std::declval<const T&>()))> out;
  while (auto x = reader.take(f, quiet)) out.push_back(std::move(*x));
  return out;
}

double angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return Eigen::AngleAxisd(a.toRotationMatrix().transpose() * b.toRotationMatrix()).angle() *
         180.0 / std::numbers::pi;
}

/// The daemon, logging to dir/liod.log, notifying dir/notify.sock, Cyclone DDS on loopback.
pid_t spawn_daemon(const std::vector<std::string>& args, const fs::path& dir) {
  return spawn(
      args, dir / "liod.log",
      {"NOTIFY_SOCKET=" + (dir / "notify.sock").string(),
       "CYCLONEDDS_URI=file://" LIOD_SOURCE_DIR "/tests/unit/publish/cyclonedds_loopback.xml"});
}

/// Reliable readers of the odometry and /tf with room for a whole run.
CycloneReader<nav_msgs_msg_dds__Odometry_> odometry_reader(std::uint32_t domain) {
  return {domain, &nav_msgs_msg_dds__Odometry__desc, "rt/liod/odometry", true, 5000};
}
CycloneReader<tf2_msgs_msg_dds__TFMessage_> tf_reader_of(std::uint32_t domain) {
  return {domain, &tf2_msgs_msg_dds__TFMessage__desc, "rt/tf", true, 5000};
}

/// The recording replayed to the daemon's ports at its pace.
void replay_recording(const fs::path& pcap, std::uint16_t lidar_port, std::uint16_t imu_port) {
  using liod::test_support::replay_recorded_port;
  std::thread lidar_thread(replay_recorded_port, pcap, 7502, lidar_port);
  std::thread imu_thread(replay_recorded_port, pcap, 7503, imu_port);
  lidar_thread.join();
  imu_thread.join();
}

TEST(DaemonFrames, BaseOffTheImuIsPublishedAgainstTheBasesGroundTruth) {
  const fs::path dir =
      fs::temp_directory_path() / ("liod_daemon_frames_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const fs::path rec = dir / "rec";
  ASSERT_EQ(liod::test_support::sh(std::string(LIOD_SIM_BIN) + " --out " + rec.string() +
                                       " --scene street --duration 10 --rest 2 --seed 3 "
                                       "--wire ouster --quiet",
                                   dir / "sim.log"),
            0)
      << slurp(dir / "sim.log");

  const RigidTransform T_base_imu = mounting();
  const std::uint16_t lidar_port = free_udp_port();
  const std::uint16_t imu_port = free_udp_port();
  const int domain = 40 + (::getpid() + 33) % 150;  // pid-based, as the other daemon tests
  std::vector<std::string> args = {LIOD_BIN, "--config", LIOD_SOURCE_DIR "/config/ouster.yaml"};
  for (std::string& a : liod::test_support::sanitizer_overrides()) args.push_back(std::move(a));
  for (const std::string& a :
       {"lidar.metadata=" + (rec / "ouster_metadata.json").string(),
        "lidar.port=" + std::to_string(lidar_port), "lidar.imu_port=" + std::to_string(imu_port),
        "publish.domain_id=" + std::to_string(domain), std::string("publish.stamp_source=sensor"),
        std::string("frames.imu_in_base.translation=[0.3,-0.1,0.5]"),
        "frames.imu_in_base.rotation=" + yaml_matrix(T_base_imu.R),
        std::string("publish.path=true"), "publish.path_max_poses=" + std::to_string(kPathMaxPoses),
        std::string("publish.cloud=true"), std::string("publish.cloud_body=true")}) {
    args.emplace_back("--set");
    args.push_back(a);
  }
  liod::publish::testing::use_loopback_config();
  const auto dom = static_cast<std::uint32_t>(domain);
  // Volatile readers first, so they match before the data flows.
  CycloneReader<nav_msgs_msg_dds__Odometry_> odom_reader = odometry_reader(dom);
  CycloneReader<tf2_msgs_msg_dds__TFMessage_> tf_reader = tf_reader_of(dom);
  CycloneReader<nav_msgs_msg_dds__Path_> path_reader(dom, &nav_msgs_msg_dds__Path__desc,
                                                     "rt/liod/path", true, 5000);
  CycloneReader<sensor_msgs_msg_dds__PointCloud2_> body_reader(
      dom, &sensor_msgs_msg_dds__PointCloud2__desc, "rt/liod/cloud_body", false, 8);
  CycloneReader<sensor_msgs_msg_dds__PointCloud2_> cloud_reader(
      dom, &sensor_msgs_msg_dds__PointCloud2__desc, "rt/liod/cloud_registered", false, 8);
  ASSERT_TRUE(odom_reader.ok() && tf_reader.ok() && path_reader.ok() && body_reader.ok() &&
              cloud_reader.ok());

  NotifySocket notify(dir / "notify.sock");
  ASSERT_TRUE(notify.ok());
  const pid_t daemon = spawn_daemon(args, dir);
  ASSERT_GT(daemon, 0);
  liod::test_support::ChildReaper reaper{daemon};  // a failed assertion: killed
  ASSERT_TRUE(notify.wait_for("STATUS=waiting", 20s)) << slurp(dir / "liod.log");

  // /tf_static was written at start-up, before this reader existed: a late joiner.
  CycloneReader<tf2_msgs_msg_dds__TFMessage_> static_reader(
      dom, &tf2_msgs_msg_dds__TFMessage__desc, "rt/tf_static", true, 1, /*transient_local=*/true);
  const auto statics = static_reader.take(transforms_of, 10s);
  ASSERT_TRUE(statics.has_value()) << "no /tf_static for a late joiner";
  ASSERT_EQ(statics->size(), 2u);
  EXPECT_EQ((*statics)[0].parent, "base_link");
  EXPECT_EQ((*statics)[0].child, "imu_link");
  EXPECT_EQ((*statics)[1].parent, "base_link");
  EXPECT_EQ((*statics)[1].child, "lidar_link");
  EXPECT_LT(((*statics)[0].pose.p - T_base_imu.t_m).norm(), 1e-12);
  EXPECT_LT(((*statics)[0].pose.q.toRotationMatrix() - T_base_imu.R).norm(), 1e-9);
  // The LiDAR: liod-sim's extrinsic T_imu_lidar (0, 0, 0.1 m, no rotation), from the metadata.
  const RigidTransform T_base_lidar =
      T_base_imu * RigidTransform{Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.1)};
  EXPECT_LT(((*statics)[1].pose.p - T_base_lidar.t_m).norm(), 1e-6);
  EXPECT_LT(((*statics)[1].pose.q.toRotationMatrix() - T_base_lidar.R).norm(), 1e-6);

  replay_recording(rec / "ouster.pcap", lidar_port, imu_port);
  EXPECT_TRUE(notify.wait_for("STATUS=tracking", 5s)) << notify.all();
  ::kill(daemon, SIGTERM);
  const int status = wait_child(daemon, 30s);
  reaper.reaped = status != -1;
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(dir / "liod.log");

  const auto odo = drain(odom_reader, [](const nav_msgs_msg_dds__Odometry_& m) {
    Odom o;
    o.pose = pose_of(stamp_of(m.header.stamp), m.pose.pose);
    o.v = {m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.linear.z};
    o.w = {m.twist.twist.angular.x, m.twist.twist.angular.y, m.twist.twist.angular.z};
    o.frame = m.header.frame_id;
    o.child = m.child_frame_id;
    return o;
  });
  const auto tfs = drain(tf_reader, transforms_of);
  const auto paths = drain(path_reader, [](const nav_msgs_msg_dds__Path_& m) {
    std::vector<StampedPose> poses;
    for (std::uint32_t i = 0; i < m.poses._length; ++i) {
      poses.push_back(pose_of(stamp_of(m.poses._buffer[i].header.stamp), m.poses._buffer[i].pose));
    }
    return poses;
  });
  const auto bodies = drain(body_reader, cloud_of);
  const auto clouds = drain(cloud_reader, cloud_of);
  ASSERT_GT(odo.size(), 60u) << slurp(dir / "liod.log");

  // The base's ground truth: T_world_base = T_world_imu T_imu_base.
  auto gt = liod::dataset::read_tum(rec / "groundtruth.tum");
  ASSERT_TRUE(gt) << gt.error();
  const RigidTransform T_imu_base = T_base_imu.inverse();
  std::vector<StampedPose> base_gt;
  for (const StampedPose& g : *gt) {
    const RigidTransform T = RigidTransform{g.q.toRotationMatrix(), g.p} * T_imu_base;
    base_gt.push_back({g.stamp_ns, Eigen::Quaterniond(T.R), T.t_m});
  }

  // REP-105: odom starts at the base's pose, z up, yaw 0 (the recording starts at rest).
  const Eigen::Matrix3d R_first = odo.front().pose.q.toRotationMatrix();
  EXPECT_LT(odo.front().pose.p.norm(), 0.05) << odo.front().pose.p.transpose();
  EXPECT_LT(std::abs(std::atan2(R_first(1, 0), R_first(0, 0))) * 180.0 / std::numbers::pi, 1.0);

  // Pose: one rigid alignment of odom onto the simulator's world, then every sample.
  std::vector<StampedPose> est;
  for (const Odom& o : odo) {
    EXPECT_EQ(o.frame, "odom");
    EXPECT_EQ(o.child, "base_link");
    est.push_back(o.pose);
  }
  const auto r = liod::eval::evaluate(base_gt, est);
  ASSERT_TRUE(r) << r.error();
  EXPECT_GE(r->matched + 1, est.size());
  EXPECT_LT(r->ate_m.rmse, 0.10) << "base ATE " << r->ate_m.rmse;
  // Orientation: positions alone leave the roll about a straight street's axis open, so the odom
  // frame is placed on the world by the first pose, and that placement must be a rotation about
  // z (both frames are gravity-aligned); every orientation is then compared.
  StampedPose gt0;
  ASSERT_TRUE(liod::interpolate_at(base_gt, est.front().stamp_ns, gt0));
  const RigidTransform T_world_odom =
      RigidTransform{gt0.q.toRotationMatrix(), gt0.p} *
      RigidTransform{est.front().q.toRotationMatrix(), est.front().p}.inverse();
  const double tilt_deg =
      std::acos(std::clamp(T_world_odom.R(2, 2), -1.0, 1.0)) * 180.0 / std::numbers::pi;
  EXPECT_LT(tilt_deg, 1.0) << "odom is not z up";
  double max_rot_deg = 0.0;
  double max_start_aligned_m = 0.0;
  for (const StampedPose& p : est) {
    StampedPose g;
    if (!liod::interpolate_at(base_gt, p.stamp_ns, g)) continue;
    const RigidTransform T = T_world_odom * RigidTransform{p.q.toRotationMatrix(), p.p};
    max_rot_deg = std::max(max_rot_deg, angle_deg(g.q, Eigen::Quaterniond(T.R)));
    max_start_aligned_m = std::max(max_start_aligned_m, (T.t_m - g.p).norm());
  }
  EXPECT_LT(max_rot_deg, 1.0) << "base orientation against the base's truth";
  EXPECT_LT(max_start_aligned_m, 0.5) << "base position, odom placed by the first pose";
  // The same poses moved back to the IMU match the simulator's IMU truth.
  std::vector<StampedPose> est_imu;
  for (const StampedPose& p : est) {
    const RigidTransform T = RigidTransform{p.q.toRotationMatrix(), p.p} * T_base_imu;
    est_imu.push_back({p.stamp_ns, Eigen::Quaterniond(T.R), T.t_m});
  }
  const auto ri = liod::eval::evaluate(*gt, est_imu);
  ASSERT_TRUE(ri) << ri.error();
  EXPECT_LT(ri->ate_m.rmse, 0.10) << "IMU ATE " << ri->ate_m.rmse;

  // Twist in the base frame against the truth's finite differences (no alignment: body frame).
  constexpr StampNs kHalfNs = 10'000'000;
  double v_sq = 0.0, w_sq = 0.0, v_max = 0.0, w_max = 0.0, speed_max = 0.0;
  std::size_t twists = 0;
  for (const Odom& o : odo) {
    StampedPose a, b, c;
    if (!liod::interpolate_at(base_gt, o.pose.stamp_ns - kHalfNs, a) ||
        !liod::interpolate_at(base_gt, o.pose.stamp_ns + kHalfNs, b) ||
        !liod::interpolate_at(base_gt, o.pose.stamp_ns, c)) {
      continue;
    }
    const double dt = 2e-9 * static_cast<double>(kHalfNs);
    const Eigen::Matrix3d Rc = c.q.toRotationMatrix();
    const Eigen::Vector3d v_true = Rc.transpose() * (b.p - a.p) / dt;
    const Eigen::Vector3d w_true =
        liod::math::log_so3(a.q.toRotationMatrix().transpose() * b.q.toRotationMatrix()) / dt;
    const double ev = (o.v - v_true).norm();
    const double ew = (o.w - w_true).norm();
    v_sq += ev * ev;
    w_sq += ew * ew;
    v_max = std::max(v_max, ev);
    w_max = std::max(w_max, ew);
    speed_max = std::max(speed_max, v_true.norm());
    ++twists;
  }
  ASSERT_GT(twists, odo.size() - 3);
  const double v_rms = std::sqrt(v_sq / static_cast<double>(twists));
  const double w_rms = std::sqrt(w_sq / static_cast<double>(twists));
  EXPECT_GT(speed_max, 1.0) << "the drive moves";
  EXPECT_LT(v_rms, 0.15) << "linear velocity RMS error [m/s]";
  EXPECT_LT(w_rms, 0.05) << "angular velocity RMS error [rad/s]";

  // /tf: odom -> base_link, equal to the odometry of its stamp.
  std::map<StampNs, const Odom*> by_stamp;
  for (const Odom& o : odo) by_stamp[o.pose.stamp_ns] = &o;
  ASSERT_EQ(tfs.size(), odo.size());
  for (const auto& m : tfs) {
    ASSERT_EQ(m.size(), 1u);
    EXPECT_EQ(m[0].parent, "odom");
    EXPECT_EQ(m[0].child, "base_link");
    const auto it = by_stamp.find(m[0].pose.stamp_ns);
    ASSERT_NE(it, by_stamp.end());
    EXPECT_EQ(m[0].pose.p, it->second->pose.p);
    EXPECT_EQ(m[0].pose.q.coeffs(), it->second->pose.q.coeffs());
  }

  // Path: bounded, and the last one is the last kPathMaxPoses odometry poses.
  ASSERT_FALSE(paths.empty());
  for (const auto& p : paths) EXPECT_LE(p.size(), kPathMaxPoses);
  const auto& last_path = paths.back();
  ASSERT_EQ(last_path.size(), kPathMaxPoses);
  for (std::size_t i = 0; i < kPathMaxPoses; ++i) {
    const StampedPose& o = odo[odo.size() - kPathMaxPoses + i].pose;
    EXPECT_EQ(last_path[i].stamp_ns, o.stamp_ns) << i;
    EXPECT_EQ(last_path[i].p, o.p) << i;
    EXPECT_EQ(last_path[i].q.coeffs(), o.q.coeffs()) << i;
  }

  // Body cloud: in base_link; moved by its scan's odometry it is the odom cloud.
  std::size_t compared = 0;
  double max_diff_m = 0.0;
  for (const Cloud& b : bodies) {
    EXPECT_EQ(b.frame, "base_link");
    const auto it = by_stamp.find(b.stamp_ns);
    ASSERT_NE(it, by_stamp.end()) << "a body cloud without the odometry of its stamp";
    const auto odom_cloud = std::find_if(clouds.begin(), clouds.end(),
                                         [&](const Cloud& c) { return c.stamp_ns == b.stamp_ns; });
    if (odom_cloud == clouds.end()) continue;  // best effort
    EXPECT_EQ(odom_cloud->frame, "odom");
    ASSERT_EQ(odom_cloud->points.size(), b.points.size());
    const Eigen::Matrix3d R = it->second->pose.q.toRotationMatrix();
    for (std::size_t i = 0; i < b.points.size(); ++i) {
      const Eigen::Vector3d p = R * b.points[i].cast<double>() + it->second->pose.p;
      max_diff_m = std::max(max_diff_m, (p - odom_cloud->points[i].cast<double>()).norm());
    }
    ++compared;
  }
  EXPECT_GT(compared, 0u) << bodies.size() << " body clouds, " << clouds.size() << " odom clouds";
  EXPECT_LT(max_diff_m, 1e-3);

  std::printf(
      "base off the IMU: %zu poses, base ATE RMSE %.4f m, max orientation error %.3f deg (odom "
      "tilt %.3f deg), max position error from the first pose %.3f m, IMU ATE RMSE %.4f m; twist "
      "RMS error %.4f m/s (max %.4f, top speed %.2f m/s), %.4f rad/s (max "
      "%.4f); first pose %.4f m from odom's origin; path %zu messages; %zu body clouds compared "
      "(max %.2e m)\n",
      est.size(), r->ate_m.rmse, max_rot_deg, tilt_deg, max_start_aligned_m, ri->ate_m.rmse, v_rms,
      v_max, speed_max, w_rms, w_max, odo.front().pose.p.norm(), paths.size(), compared,
      max_diff_m);
  fs::remove_all(dir);
}

/// The values of the named status in a DiagnosticArray (empty when it is not there).
std::map<std::string, std::string> status_values(const diagnostic_msgs_msg_dds__DiagnosticArray_& m,
                                                 const std::string& name) {
  std::map<std::string, std::string> out;
  for (std::uint32_t i = 0; i < m.status._length; ++i) {
    const auto& st = m.status._buffer[i];
    if (name != st.name) continue;
    out["message"] = st.message;
    for (std::uint32_t k = 0; k < st.values._length; ++k) {
      out[st.values._buffer[k].key] = st.values._buffer[k].value;
    }
  }
  return out;
}

/// A geometry_msgs/PoseWithCovarianceStamped writer on /initialpose, as RViz's 2D Pose Estimate
/// (reliable, volatile).
class InitialPoseWriter {
 public:
  explicit InitialPoseWriter(std::uint32_t domain) {
    participant_ = dds_create_participant(domain, nullptr, nullptr);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, 100'000'000);
    const dds_data_representation_id_t rep = DDS_DATA_REPRESENTATION_XCDR1;
    dds_qset_data_representation(qos, 1, &rep);
    const dds_entity_t topic =
        dds_create_topic(participant_, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                         "rt/initialpose", nullptr, nullptr);
    writer_ = dds_create_writer(participant_, topic, qos, nullptr);
    dds_delete_qos(qos);
  }
  ~InitialPoseWriter() {
    if (participant_ > 0) dds_delete(participant_);
  }
  InitialPoseWriter(const InitialPoseWriter&) = delete;
  InitialPoseWriter& operator=(const InitialPoseWriter&) = delete;
  bool ok() const { return writer_ > 0; }
  /// Waits (a DDS status condition, no polling) for the daemon's reader to match.
  bool wait_matched(std::chrono::nanoseconds timeout) const {
    const dds_entity_t ws = dds_create_waitset(participant_);
    dds_set_status_mask(writer_, DDS_PUBLICATION_MATCHED_STATUS);
    dds_waitset_attach(ws, writer_, writer_);
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    bool matched = false;
    while (!matched && std::chrono::steady_clock::now() < deadline) {
      dds_publication_matched_status_t st{};
      dds_get_publication_matched_status(writer_, &st);
      matched = st.current_count > 0;
      if (!matched) dds_waitset_wait(ws, nullptr, 0, DDS_MSECS(200));
    }
    dds_delete(ws);
    return matched;
  }
  bool write(StampNs stamp, const char* frame, const StampedPose& p, double var_xy,
             double var_yaw) {
    geometry_msgs_msg_dds__PoseWithCovarianceStamped_ m{};
    m.header.stamp.sec = static_cast<std::int32_t>(stamp / liod::kNsPerSecond);
    m.header.stamp.nanosec = static_cast<std::uint32_t>(stamp % liod::kNsPerSecond);
    m.header.frame_id = const_cast<char*>(frame);
    m.pose.pose.position = {p.p.x(), p.p.y(), p.p.z()};
    m.pose.pose.orientation = {p.q.x(), p.q.y(), p.q.z(), p.q.w()};
    m.pose.covariance[0] = var_xy;
    m.pose.covariance[7] = var_xy;
    m.pose.covariance[35] = var_yaw;
    return dds_write(writer_, &m) == DDS_RETCODE_OK;
  }

 private:
  dds_entity_t participant_ = 0;
  dds_entity_t writer_ = 0;
};

TEST(DaemonFrames, LocalisesOnAPriorMapAndPublishesTheMapFrame) {
  // Pass A of a street is mapped by liod-replay (--save-map); the daemon runs pass B (the same
  // street driven backwards from 4 s into pass A) with mapping.mode localization on that map,
  // started 6.4 m off and turned 120 degrees. It must find itself, publish map -> odom on /tf,
  // the base's pose in the map on /liod/map_pose (against the ground truth in the map's frame,
  // the alignment of pass A applied unchanged), report the localisation on /diagnostics, take a
  // pose request from /initialpose (one in another frame refused), and save no map.
  const fs::path dir =
      fs::temp_directory_path() / ("liod_daemon_loc_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string sim = std::string(LIOD_SIM_BIN) +
                          " --scene street --duration 10 --rest 2 --seed 3 --wire ouster --quiet";
  ASSERT_EQ(liod::test_support::sh(sim + " --out " + (dir / "a").string(), dir / "sim.log"), 0)
      << slurp(dir / "sim.log");
  ASSERT_EQ(liod::test_support::sh(
                sim + " --start-offset 4 --reverse --out " + (dir / "b").string(), dir / "sim.log"),
            0)
      << slurp(dir / "sim.log");
  const std::string config = LIOD_SOURCE_DIR "/config/ouster.yaml";
  ASSERT_EQ(liod::test_support::sh(
                std::string(LIOD_REPLAY_BIN) + " --config " + config +
                    " --set lidar.metadata=" + (dir / "a" / "ouster_metadata.json").string() +
                    " --input " + (dir / "a" / "ouster.pcap").string() + " --trajectory " +
                    (dir / "a.tum").string() + " --save-map " + (dir / "map.pcd").string(),
                dir / "replay.log"),
            0)
      << slurp(dir / "replay.log");
  auto gt_a = liod::dataset::read_tum(dir / "a" / "groundtruth.tum");
  auto est_a = liod::dataset::read_tum(dir / "a.tum");
  auto gt_b = liod::dataset::read_tum(dir / "b" / "groundtruth.tum");
  ASSERT_TRUE(gt_a && est_a && gt_b);
  const auto fit = liod::eval::evaluate(*gt_a, *est_a);
  ASSERT_TRUE(fit) << fit.error();
  const liod::eval::Alignment scene_from_map = fit->alignment;
  // The guess: pass B's true start in the map frame, moved (4, -5) m and turned 120 degrees.
  const Eigen::Matrix3d R_map_scene = scene_from_map.R_gt_est.transpose();
  const Eigen::Vector3d start_map =
      R_map_scene * (gt_b->front().p - scene_from_map.t_gt_est) + Eigen::Vector3d(4.0, -5.0, 0.0);
  const Eigen::Matrix3d R0 = R_map_scene * gt_b->front().q.toRotationMatrix();
  const double yaw0_deg = std::atan2(R0(1, 0), R0(0, 0)) * 180.0 / std::numbers::pi + 120.0;

  const std::uint16_t lidar_port = free_udp_port();
  const std::uint16_t imu_port = free_udp_port();
  const int domain = 40 + (::getpid() + 71) % 150;
  std::vector<std::string> args = {LIOD_BIN, "--config", config};
  for (std::string& a : liod::test_support::sanitizer_overrides()) args.push_back(std::move(a));
  char position[128];
  std::snprintf(position, sizeof position, "mapping.initial_position=[%.6f,%.6f,%.6f]",
                start_map.x(), start_map.y(), start_map.z());
  for (const std::string& a :
       {"lidar.metadata=" + (dir / "b" / "ouster_metadata.json").string(),
        "lidar.port=" + std::to_string(lidar_port), "lidar.imu_port=" + std::to_string(imu_port),
        "publish.domain_id=" + std::to_string(domain), std::string("publish.stamp_source=sensor"),
        std::string("mapping.mode=localization"), "mapping.prior_map=" + (dir / "map.pcd").string(),
        std::string(position),
        "mapping.initial_yaw=" + std::to_string(yaw0_deg > 180.0 ? yaw0_deg - 360.0 : yaw0_deg),
        "mapping.save_map=" + (dir / "saved.pcd").string()}) {
    args.emplace_back("--set");
    args.push_back(a);
  }
  liod::publish::testing::use_loopback_config();
  const auto dom = static_cast<std::uint32_t>(domain);
  CycloneReader<nav_msgs_msg_dds__Odometry_> odom_reader = odometry_reader(dom);
  CycloneReader<tf2_msgs_msg_dds__TFMessage_> tf_reader = tf_reader_of(dom);
  CycloneReader<geometry_msgs_msg_dds__PoseWithCovarianceStamped_> map_reader(
      dom, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, "rt/liod/map_pose", true, 5000);
  CycloneReader<diagnostic_msgs_msg_dds__DiagnosticArray_> diag_reader(
      dom, &diagnostic_msgs_msg_dds__DiagnosticArray__desc, "rt/diagnostics", true, 1000);
  InitialPoseWriter initial_pose(dom);
  ASSERT_TRUE(odom_reader.ok() && tf_reader.ok() && map_reader.ok() && diag_reader.ok() &&
              initial_pose.ok());

  NotifySocket notify(dir / "notify.sock");
  ASSERT_TRUE(notify.ok());
  const pid_t daemon = spawn_daemon(args, dir);
  ASSERT_GT(daemon, 0);
  liod::test_support::ChildReaper reaper{daemon};  // a failed assertion: killed
  ASSERT_TRUE(notify.wait_for("STATUS=waiting", 20s)) << slurp(dir / "liod.log");
  ASSERT_TRUE(initial_pose.wait_matched(10s)) << "the daemon's /initialpose reader";

  // Pass B at its pace; once the map poses flow, a request in the odom frame (refused) and one
  // in the map frame 0.8 m off the last map pose (taken: found again around it).
  std::thread player(replay_recording, dir / "b" / "ouster.pcap", lidar_port, imu_port);
  std::vector<StampedPose> map_poses;
  std::vector<std::string> map_frames;
  auto map_pose_of = [](const geometry_msgs_msg_dds__PoseWithCovarianceStamped_& m) {
    return std::pair{pose_of(stamp_of(m.header.stamp), m.pose.pose),
                     std::string(m.header.frame_id)};
  };
  for (int k = 0; k < 20; ++k) {
    auto m = map_reader.take(map_pose_of, 20s);
    ASSERT_TRUE(m.has_value()) << "no map pose " << k << "\n" << slurp(dir / "liod.log");
    map_poses.push_back(m->first);
    map_frames.push_back(m->second);
  }
  EXPECT_TRUE(initial_pose.write(map_poses.back().stamp_ns, "odom", map_poses.back(), 1.0, 0.05));
  // Five scans later (the estimator takes requests between inputs: the first is taken by then,
  // not replaced by the second), the one in the map frame.
  for (int k = 0; k < 5; ++k) {
    auto m = map_reader.take(map_pose_of, 20s);
    ASSERT_TRUE(m.has_value()) << slurp(dir / "liod.log");
    map_poses.push_back(m->first);
    map_frames.push_back(m->second);
  }
  StampedPose guess = map_poses.back();
  guess.p += Eigen::Vector3d(0.8, -0.6, 0.0);
  EXPECT_TRUE(initial_pose.write(guess.stamp_ns, "map", guess, 4.0, 0.05));
  player.join();
  ::kill(daemon, SIGTERM);
  const int status = wait_child(daemon, 30s);
  reaper.reaped = status != -1;
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp(dir / "liod.log");

  for (auto& m : drain(map_reader, map_pose_of)) {
    map_poses.push_back(m.first);
    map_frames.push_back(m.second);
  }
  const auto odo = drain(odom_reader, [](const nav_msgs_msg_dds__Odometry_& m) {
    return pose_of(stamp_of(m.header.stamp), m.pose.pose);
  });
  const auto tfs = drain(tf_reader, transforms_of);
  const auto diags = drain(diag_reader, [](const diagnostic_msgs_msg_dds__DiagnosticArray_& m) {
    return status_values(m, "liod: localization");
  });
  const std::string log = slurp(dir / "liod.log");
  ASSERT_GT(map_poses.size(), 50u) << log;

  // The map pose against the truth in the map's frame (pass A's alignment, unchanged).
  double worst_m = 0.0, sq = 0.0;
  std::size_t compared = 0;
  for (std::size_t i = 0; i < map_poses.size(); ++i) {
    EXPECT_EQ(map_frames[i], "map");
    StampedPose t;
    if (!liod::interpolate_at(*gt_b, map_poses[i].stamp_ns, t)) continue;
    const double e = (scene_from_map.apply(map_poses[i].p) - t.p).norm();
    worst_m = std::max(worst_m, e);
    sq += e * e;
    ++compared;
  }
  ASSERT_GT(compared, map_poses.size() - 3);
  const double rmse_m = std::sqrt(sq / static_cast<double>(compared));
  EXPECT_LT(rmse_m, 0.05) << "map-frame ATE";
  EXPECT_LT(worst_m, 0.15);

  // map -> odom on /tf: with odom -> base it gives the map pose of the same stamp, and odom is
  // continuous (steps no longer than the drive's).
  std::map<StampNs, StampedPose> odom_at, map_odom_at;
  for (const StampedPose& o : odo) odom_at[o.stamp_ns] = o;
  for (const auto& m : tfs) {
    for (const Tf& t : m) {
      if (t.parent == "map") {
        EXPECT_EQ(t.child, "odom");
        map_odom_at[t.pose.stamp_ns] = t.pose;
      }
    }
  }
  ASSERT_GE(map_odom_at.size(), map_poses.size() - 1);
  std::size_t chained = 0;
  for (const StampedPose& m : map_poses) {
    const auto a = map_odom_at.find(m.stamp_ns);
    const auto b = odom_at.find(m.stamp_ns);
    if (a == map_odom_at.end() || b == odom_at.end()) continue;
    const RigidTransform T = RigidTransform{a->second.q.toRotationMatrix(), a->second.p} *
                             RigidTransform{b->second.q.toRotationMatrix(), b->second.p};
    EXPECT_LT((T.t_m - m.p).norm(), 1e-6);
    EXPECT_LT(angle_deg(Eigen::Quaterniond(T.R), m.q), 1e-4);
    ++chained;
  }
  EXPECT_GE(chained, map_poses.size() - 1);
  double max_step_m = 0.0;
  for (std::size_t i = 1; i < odo.size(); ++i) {
    max_step_m = std::max(max_step_m, (odo[i].p - odo[i - 1].p).norm());
  }
  EXPECT_LT(max_step_m, 2.0) << "odom jumped";

  // /diagnostics: tracking, found at the start and again after the request; the request in the
  // odom frame refused.
  ASSERT_FALSE(diags.empty());
  const std::map<std::string, std::string>* last = nullptr;
  for (const auto& d : diags) {
    if (!d.empty()) last = &d;
  }
  ASSERT_NE(last, nullptr) << "no liod: localization status";
  EXPECT_EQ(last->at("mode"), "localization");
  EXPECT_EQ(last->at("state"), "tracking");
  EXPECT_EQ(last->at("relocalized"), "2") << last->at("relocalizations") << " attempts";
  EXPECT_EQ(last->at("pose_requests_received"), "2");
  EXPECT_EQ(last->at("pose_requests_taken"), "1");
  EXPECT_EQ(last->at("pose_requests_refused"), "1");
  EXPECT_GT(std::stod(last->at("match_fraction")), 0.5);
  // Localization leaves the prior map as it is: nothing saved.
  EXPECT_FALSE(fs::exists(dir / "saved.pcd"));
  std::printf(
      "daemon on a prior map: %zu map poses, map-frame ATE RMSE %.4f m (max %.4f m), %zu map -> "
      "odom transforms chained with the odometry, max odom step %.3f m; relocalisations %s, "
      "match fraction %s\n",
      map_poses.size(), rmse_m, worst_m, chained, max_step_m, last->at("relocalizations").c_str(),
      last->at("match_fraction").c_str());
  fs::remove_all(dir);
}

}  // namespace
