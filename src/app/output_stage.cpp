#include "output_stage.hpp"

#include <utility>

#include "host_clock.hpp"
#include "liod/publish/odometry_message.hpp"

namespace liod::app {

OutputStage::OutputStage(publish::DdsPublisher publisher, const OutputLinks& links,
                         OutputOptions options)
    : publisher_(std::move(publisher)),
      links_(links),
      options_(std::move(options)),
      imu_rate_(options_.imu_rate_poses),
      base_(publish::base_extrinsic(options_.T_base_imu)),
      path_(options_.path ? options_.path_max_poses : 1, options_.path_min_distance_m) {
  if (options_.cloud_body) cloud_body_.reserve(kMaxCloudPoints);
}

std::expected<void, std::string> OutputStage::publish_static_frames() {
  return publisher_.publish_tf_static(
      realtime_ns(), publish::static_frames(options_.T_base_imu, options_.T_imu_lidar));
}

void OutputStage::drain() {
  while (links_.outputs.try_pop(out_)) publish(out_);
  while (links_.imu.try_pop(sample_)) publish_imu_rate(sample_);
  while (links_.clouds != nullptr && links_.clouds->receive(cloud_)) {
    publish_cloud(cloud_);
    links_.clouds->release(std::move(cloud_));
    cloud_ = CloudSlot{};
  }
}

bool OutputStage::has_data() const {
  return links_.outputs.has_data() || links_.imu.has_data() ||
         (links_.clouds != nullptr && links_.clouds->has_data());
}

std::optional<StampNs> OutputStage::publish_stamp(StampNs sensor_ns, bool mapped,
                                                  StampNs host_minus_sensor_ns, bool count) {
  if (!options_.host_stamps) return sensor_ns;
  if (!mapped) {
    if (count) links_.counters.stamps_unmapped.fetch_add(1, std::memory_order_relaxed);
    return std::nullopt;
  }
  return sensor_ns + host_minus_sensor_ns;
}

void OutputStage::publish(const Output& o) {
  if (o.kind == Output::Kind::kReset) {
    imu_rate_.on_reset();
    travelled_.reset();
    drift_cov_.setZero();
    path_.clear();  // the next run has a new odom frame
    return;
  }
  origin_ = publish::odom_origin(o.start.R_world_imu, o.start.p_world_imu, base_);
  if (options_.imu_rate) imu_rate_.on_update(o.state, o.covariance);
  const auto stamp = publish_stamp(o.sensor_ns, o.mapped, o.host_minus_sensor_ns);
  if (!stamp) return;
  publish::OdometryMessage m =
      publish::make_odometry_message(*stamp, o.state, o.covariance, o.gyro_radps, base_, origin_);
  travelled_.add(m.p_odom_base_m);
  drift_cov_ = publish::drift_covariance(options_.drift, travelled_.metres());
  m.pose_covariance += drift_cov_;
  if (auto r = publisher_.publish_odometry(m); !r) {
    if (options_.log) options_.log(LogLevel::kError, "publish odometry: " + r.error());
    return;
  }
  const HostRealNs written_ns = realtime_ns();
  if (o.received_ns != 0) links_.counters.scan_latency.add(written_ns - o.received_ns);
  links_.counters.add_scan_stages(o, written_ns);
  if (options_.tf) (void)publisher_.publish_tf(m);
  if (options_.map) publish_map(*stamp, o);
  if (options_.path) publish_path(*stamp, m);
  links_.counters.odometry_published.fetch_add(1, std::memory_order_relaxed);
  last_out_ = o;
  have_out_ = true;
}

/// The high-rate pose: the last scan's state propagated through the samples since that scan's
/// end, published with the scan's covariance.
void OutputStage::publish_imu_rate(const FastImuRecord& queued) {
  const ImuRecord& rec = queued.record;
  NavState x;
  const bool have_pose = imu_rate_.on_sample(rec.sample, x);
  links_.counters.imu_rate_paused.store(imu_rate_.overflows(), std::memory_order_relaxed);
  if (!have_pose) return;
  const auto stamp = publish_stamp(rec.sample.stamp_ns + options_.time_offset_ns, rec.mapped,
                                   rec.host_minus_sensor_ns);
  if (!stamp) return;
  publish::OdometryMessage m = publish::make_odometry_message(
      *stamp, x, imu_rate_.covariance(), rec.sample.gyro_radps, base_, origin_);
  m.pose_covariance += drift_cov_;  // the last scan's distance, as its covariance is the scan's
  if (auto r = publisher_.publish_imu_rate_odometry(m); r) {
    const HostRealNs written_ns = realtime_ns();
    if (rec.received_ns != 0) {
      links_.counters.imu_latency.add(written_ns - rec.received_ns);
      if (queued.queued_ns != 0) {
        links_.counters.imu_stages[0].add(queued.queued_ns - rec.received_ns);
        links_.counters.imu_stages[1].add(written_ns - queued.queued_ns);
      }
    }
    links_.counters.imu_rate_published.fetch_add(1, std::memory_order_relaxed);
  }
}

/// On a prior map, where the world frame is the map's: map -> odom (T_world_odom, which a
/// relocalisation moves while odom stays continuous) and the base's pose in the map, with the
/// filter's covariance in the map's axes (no drift term: the map bounds it).
void OutputStage::publish_map(StampNs stamp_ns, const Output& o) {
  const publish::RigidTransform T_odom_map{origin_.R_odom_world, origin_.p_odom_world_m};
  if (options_.tf) {
    if (auto r = publisher_.publish_map_tf(stamp_ns, T_odom_map.inverse()); !r) {
      if (options_.log) options_.log(LogLevel::kError, "publish map tf: " + r.error());
    }
  }
  const publish::OdometryMessage in_map =
      publish::make_odometry_message(stamp_ns, o.state, o.covariance, o.gyro_radps, base_);
  const publish::RigidTransform T_map_base{in_map.q_odom_base.toRotationMatrix(),
                                           in_map.p_odom_base_m};
  if (auto r = publisher_.publish_map_pose(stamp_ns, T_map_base, in_map.pose_covariance); !r) {
    if (options_.log) options_.log(LogLevel::kError, "publish map pose: " + r.error());
  }
}

/// The scan's pose joins the path (publish.path_min_distance), and the path is published.
void OutputStage::publish_path(StampNs stamp_ns, const publish::OdometryMessage& m) {
  StampedPose p;
  p.stamp_ns = stamp_ns;
  p.q = m.q_odom_base;
  p.p = m.p_odom_base_m;
  path_.add(p);
  if (auto r = publisher_.publish_path(stamp_ns, path_.poses()); !r) {
    if (options_.log) options_.log(LogLevel::kError, "publish path: " + r.error());
  }
}

/// The registered scan: into the base frame at the scan's end (publish.cloud_body), then moved
/// from the world frame into odom in place (the slot goes back to the estimator afterwards).
void OutputStage::publish_cloud(CloudSlot& c) {
  // Withheld exactly when its scan's odometry is, which is counted already.
  const auto stamp = publish_stamp(c.sensor_ns, c.mapped, c.host_minus_sensor_ns, false);
  if (!stamp) return;
  if (options_.cloud_body) {
    // T_base_world = T_base_imu T_imu_world at the scan's end.
    const publish::RigidTransform T_imu_world =
        publish::RigidTransform{c.R_world_imu, c.p_world_imu}.inverse();
    const publish::RigidTransform T = options_.T_base_imu * T_imu_world;
    const Eigen::Matrix3f R = T.R.cast<float>();
    const Eigen::Vector3f t = T.t_m.cast<float>();
    cloud_body_.resize(c.points_odom_m.size());  // within the reserved kMaxCloudPoints
    for (std::size_t i = 0; i < c.points_odom_m.size(); ++i) {
      cloud_body_[i] = R * c.points_odom_m[i] + t;
    }
    if (auto r = publisher_.publish_cloud_body(*stamp, cloud_body_); !r) {
      if (options_.log) options_.log(LogLevel::kError, "publish cloud_body: " + r.error());
    }
  }
  const publish::OdomOrigin origin =
      publish::odom_origin(c.start.R_world_imu, c.start.p_world_imu, base_);
  if (!origin.R_odom_world.isIdentity(0.0) || !origin.p_odom_world_m.isZero(0.0)) {
    const Eigen::Matrix3f R = origin.R_odom_world.cast<float>();
    const Eigen::Vector3f t = origin.p_odom_world_m.cast<float>();
    for (Eigen::Vector3f& p : c.points_odom_m) p = R * p + t;
  }
  if (auto r = publisher_.publish_cloud(*stamp, c.points_odom_m); !r) {
    if (options_.log) options_.log(LogLevel::kError, "publish cloud: " + r.error());
    return;
  }
  links_.counters.clouds_published.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace liod::app
