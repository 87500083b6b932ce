#include "liod/core/odometry.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "liod/core/bucket_kd_tree.hpp"
#include "liod/core/buffer.hpp"
#include "liod/core/deskew.hpp"
#include "liod/core/free_space_carver.hpp"
#include "liod/core/iekf.hpp"
#include "liod/core/ikd_tree.hpp"
#include "liod/core/imu_initializer.hpp"
#include "liod/core/imu_propagator.hpp"
#include "liod/core/local_map.hpp"
#include "liod/core/point_filter.hpp"
#include "liod/core/point_to_plane.hpp"
#include "liod/core/time_offset_estimator.hpp"
#include "liod/core/voxel_hash_map.hpp"
#include "liod/core/zero_velocity.hpp"

namespace liod {
namespace {

/// The local map cube moves when the sensor comes within kMoveThreshold * det_range of a face
/// (FAST-LIO2's MOV_THRESHOLD).
constexpr double kMoveThreshold = 1.5;
/// Fewer valid correspondences than this: the update is not trusted and the scan is skipped.
constexpr int kMinCorrespondences = 20;
/// Far extent of the slabs cut off the local map [m].
constexpr float kFar = 1e7F;
/// Cap of the map's node reservation (2^24 nodes, 1 GiB of address space).
constexpr double kMaxReservedMapNodes = 16777216.0;
/// Sweeps predicted without (full) IMU data are deskewed again by the motion their update
/// found, this many times, each followed by a new update.
constexpr int kRedeskewPasses = 2;
/// With a prior map: the uncertainty of a given start pose (mapping.initial_position /
/// initial_yaw, set_initial_pose), so that the first scans register it on the map [m, rad].
constexpr double kPriorPositionStd_m = 1.0;
constexpr double kPriorYawStd_rad = 10.0 * 3.14159265358979323846 / 180.0;

/// Nodes the map reserves up front: one point per filter_size_map voxel over a cube face of
/// cube_side_length (a flat world's ground fully mapped), capped. The ikd-Tree leaves reserved
/// memory untouched until used, so only the map's actual size is resident; a larger map grows in
/// chunks.
std::size_t map_reserve_nodes(const MapConfig& m) {
  if (!(m.filter_size_map > 0.0)) return 0;
  const double per_side = m.cube_side_length / m.filter_size_map;
  return static_cast<std::size_t>(std::min(per_side * per_side, kMaxReservedMapNodes));
}

CarveConfig carve_config(const OdometryConfig& c) {
  CarveConfig cc;
  cc.misses = c.map.carve_misses;
  cc.range = c.map.carve_range;
  cc.margin = c.map.carve_margin;
  cc.bin_deg = c.map.carve_bin_deg;
  cc.blind = c.preprocess.blind;
  cc.voxel_m = c.map.filter_size_map;
  return cc;
}

std::string check(bool ok, const char* key, double value, const char* allowed) {
  if (ok) return {};
  return std::string("odometry config: ") + key + " = " + std::to_string(value) + ": " + allowed;
}

/// The IEKF's extrinsic config: the time offset is never a column of its update (it is
/// estimated from the registered rotations instead, time_offset_estimator.hpp).
ExtrinsicConfig iekf_extrinsic(ExtrinsicConfig c) {
  c.time_offset_est_en = false;
  return c;
}

TimeOffsetEstimatorConfig offset_estimator_config(const ExtrinsicConfig& c) {
  TimeOffsetEstimatorConfig t;
  t.initial_s = c.time_offset;
  return t;
}

}  // namespace

const char* to_string(ImuMode mode) {
  switch (mode) {
    case ImuMode::kTight:
      return "tight";
    case ImuMode::kLidarOnly:
      return "lidar_only";
    case ImuMode::kImuSaturated:
      return "imu_saturated";
  }
  return "unknown";
}

Eigen::Vector3d canonical_axis(const Eigen::Vector3d& axis) {
  Eigen::Index largest = 0;
  axis.cwiseAbs().maxCoeff(&largest);
  return axis(largest) < 0.0 ? Eigen::Vector3d(-axis) : axis;
}

const char* to_string(OdometryStatus status) {
  switch (status) {
    case OdometryStatus::kInitializing:
      return "initializing";
    case OdometryStatus::kMapInitialized:
      return "map_initialized";
    case OdometryStatus::kTracking:
      return "tracking";
    case OdometryStatus::kDegenerate:
      return "degenerate";
    case OdometryStatus::kSkipped:
      return "skipped";
  }
  return "unknown";
}

struct Odometry::Impl {
  Impl(const OdometryConfig& c, MonotonicClockNs clk, Executor& executor, LocalMap&& tree)
      : config(c),
        clock(clk),
        initializer(c.init, c.imu, c.extrinsic),
        propagator(c.imu),
        iekf(c.update, iekf_extrinsic(c.extrinsic), PointToPlaneModel::kDefaultResidualRangeFactor,
             Iekf::kDefaultResearchDisplacement_m, executor),
        offset_estimator(offset_estimator_config(c.extrinsic)),
        map(std::move(tree)),
        start_position(c.map.initial_position),
        start_yaw_rad(c.map.initial_yaw * 3.14159265358979323846 / 180.0),
        carver(carve_config(c)) {
    search = [this](const Eigen::Vector3f& q, int k, std::vector<Eigen::Vector3f>& out,
                    std::vector<float>& sq) {
      map.knn(q, static_cast<std::size_t>(k),
              static_cast<float>(config.update.max_neighbor_distance), out, sq);
    };
  }

  StampNs now() const { return clock != nullptr ? clock() : 0; }
  static double ms(StampNs a, StampNs b) { return static_cast<double>(b - a) * 1e-6; }

  // World points of the current scan's body points under the current state.
  void body_to_world() {
    const Eigen::Matrix3d R = x.R_world_imu * x.R_imu_lidar;
    const Eigen::Vector3d t = x.R_world_imu * x.t_imu_lidar + x.p_world_imu;
    const Eigen::Matrix3f Rf = R.cast<float>();
    const Eigen::Vector3f tf = t.cast<float>();
    world.resize(body.size());
    for (std::size_t i = 0; i < body.size(); ++i) world[i] = Rf * body[i] + tf;
  }

  /// mapping.keep_trimmed (odometry, mapping_on_prior): the points of a slab about to leave the
  /// local map are kept, so that a saved map holds the whole run (full_map_points). A rare event
  /// (every few hundred metres with the default cube): the map is flattened once per move
  /// (`flattened`).
  void keep_trimmed(const Aabb3f& cut, bool flattened) {
    if (!config.map.keep_trimmed || config.map.mode == MapMode::kLocalization) return;
    if (!flattened) map.flatten(trim_scratch);
    for (const Eigen::Vector3f& q : trim_scratch) {
      if ((q.array() >= cut.min.array()).all() && (q.array() <= cut.max.array()).all()) {
        trimmed.push_back(q);
      }
    }
  }

  // FAST-LIO2's moving local map: keep a cube of side cube_side_length around the sensor; when
  // the sensor comes near a face, move the cube and delete the slab left behind.
  bool trim_local_map(const Eigen::Vector3d& p) {
    const double half = 0.5 * config.map.cube_side_length;
    const double det = config.map.det_range;
    if (!box_initialized) {
      box_min = p.array() - half;
      box_max = p.array() + half;
      box_initialized = true;
      return false;
    }
    const double near = kMoveThreshold * det;
    const double move = std::max((config.map.cube_side_length - 2.0 * near) * 0.5 * 0.9,
                                 det * (kMoveThreshold - 1.0));
    bool moved = false;
    for (int i = 0; i < 3; ++i) {
      Aabb3f cut;
      cut.min = Eigen::Vector3f::Constant(-kFar);
      cut.max = Eigen::Vector3f::Constant(kFar);
      if (p[i] - box_min[i] <= near) {
        const double old_max = box_max[i];
        box_min[i] -= move;
        box_max[i] -= move;
        cut.min[i] = static_cast<float>(box_max[i]);
        cut.max[i] = static_cast<float>(old_max + kFar);
      } else if (box_max[i] - p[i] <= near) {
        const double old_min = box_min[i];
        box_min[i] += move;
        box_max[i] += move;
        cut.min[i] = static_cast<float>(old_min - kFar);
        cut.max[i] = static_cast<float>(box_min[i]);
      } else {
        continue;
      }
      keep_trimmed(cut, moved);
      map.delete_box(cut);
      moved = true;
    }
    return moved;
  }

  OdometryResult process(const ScanBundle& bundle, EarlyPoseSink* early) {
    OdometryResult r;
    const StampNs t_start = now();
    r.stamp_ns = bundle.scan.end_ns;
    r.health.points_in = bundle.scan.points.size();
    r.health.imu_gap = bundle.imu_gap;
    auto skip = [&](const char* why) {
      r.health.status = OdometryStatus::kSkipped;
      r.health.skip_reason = why;
      r.has_pose = initialized;
      r.state = x;
      r.covariance = P;
      r.health.map_points = map.valid_size();
      r.timing.total_ms = ms(t_start, now());
      return r;
    };

    if (!initialized && !initialize(bundle, r)) {
      r.timing.total_ms = ms(t_start, now());
      return r;
    }
    r.health.static_init = static_init;

    // The scan's time span on the IMU clock.
    const StampNs offset_ns = from_seconds(x.time_offset_s);
    const StampNs t_end_imu = bundle.scan.end_ns - offset_ns;
    const StampNs t_begin_imu = bundle.scan.start_ns - offset_ns;
    if (t_end_imu <= x.stamp_ns) return skip("scan ends before the filter's state");
    if (map.size() == 0 && t_begin_imu < x.stamp_ns) {
      return skip("scan starts before initialisation");
    }

    // 1. Propagate to the scan's end, recording the trace for deskew: through the IMU samples,
    // or by constant velocity without them (LiDAR-only).
    StageTimes t;
    t.start = now();
    // The offsets the propagation's start and end were placed with (time-offset estimate).
    const double offset_start_s = state_offset_s;
    const bool start_registered = state_registered;
    state_registered = false;
    const MotionStart start{x.R_world_imu, x.p_world_imu, x.stamp_ns};
    if (const char* why = propagate_scan(bundle, r, t_end_imu); why != nullptr) return skip(why);
    state_offset_s = x.time_offset_s;
    const math::Mat3 R_prior = x.R_world_imu;
    t.propagated = now();
    // 2.-4. Filter, deskew, downsample.
    if (const char* why = prepare_points(bundle, r, t, propagator.trace()); why != nullptr) {
      return skip(why);
    }
    if (hold) {
      // Held (a relocalisation is pending): the scan is deskewed and downsampled for it, the
      // state only propagated; no update, no insert.
      body_to_world();
      return skip("held: relocalising on the prior map");
    }
    // 5. Update against the map (the first scan seeds it instead).
    const std::uint64_t map_version = map.version();
    bool have_hints = false;
    if (r.health.imu_mode != ImuMode::kTight && map.size() > 0) {
      if (const char* why = update_redeskewed(bundle, r, t, have_hints, start); why != nullptr) {
        return skip(why);
      }
    }
    if (const char* why = update_against_map(r, t, have_hints); why != nullptr) return skip(why);
    zero_velocity_if_at_rest(bundle, r);
    remember_rate(r.health.imu_mode, start);
    state_registered = true;  // updated, or the map's first scan (the map's frame)
    // The offset is learnt from the gyro's rotation against the scan match's: with every IMU
    // sample of the scan only (not LiDAR-only, not with clipped samples).
    if (config.extrinsic.time_offset_est_en && start_registered &&
        r.health.status == OdometryStatus::kTracking && r.health.imu_mode == ImuMode::kTight) {
      estimate_time_offset(R_prior, offset_start_s);
    }

    // 6. The pose is final: hand it out before the map insert.
    body_to_world();
    r.has_pose = true;
    r.state = x;
    r.covariance = P;
    r.timing.propagate_ms = ms(t.start, t.propagated);
    r.timing.preprocess_ms = ms(t.propagated, t.filtered);
    r.timing.deskew_ms = ms(t.filtered, t.deskewed);
    r.timing.downsample_ms = ms(t.deskewed, t.downsampled);
    StampNs early_ns = 0;  // the sink's own time, not the map's
    if (early != nullptr) {
      r.health.map_points = map.valid_size();
      const StampNs t_early = now();
      r.timing.total_ms = ms(t_start, t_early);
      early->on_pose(r);
      early_ns = now() - t_early;
    }

    // 7. Insert into the map and keep the local map bounded.
    insert_into_map(r, have_hints, map_version);
    const StampNs t_inserted = now();
    r.health.map_points = map.valid_size();
    r.timing.map_ms = ms(t.updated, t_inserted - early_ns);
    r.timing.total_ms = ms(t_start, t_inserted - early_ns);
    return r;
  }

  /// Feeds the time-offset estimator the rotation this scan's update added to the gyro
  /// prediction (time_offset_estimator.hpp) and takes its estimate for the next propagation.
  void estimate_time_offset(const math::Mat3& R_prior, double offset_start_s) {
    const auto trace = propagator.trace();
    const ImuTracePoint& a = trace.front();
    const ImuTracePoint& b = trace.back();
    const math::Vec3 y = math::log_so3(R_prior.transpose() * x.R_world_imu);
    if (!offset_estimator.add(y, a.omega_imu_radps, b.omega_imu_radps,
                              a.R_world_imu.transpose() * b.R_world_imu, offset_start_s,
                              state_offset_s)) {
      return;
    }
    x.time_offset_s = offset_estimator.offset_s();
    const double sd = offset_estimator.std_s();
    P.row(ErrIdx::kTimeOffset).setZero();
    P.col(ErrIdx::kTimeOffset).setZero();
    P(ErrIdx::kTimeOffset, ErrIdx::kTimeOffset) = sd * sd;
  }

  /// The ends of process()'s stages (this estimator's clock).
  struct StageTimes {
    StampNs start = 0;
    StampNs propagated = 0;
    StampNs filtered = 0;
    StampNs deskewed = 0;
    StampNs downsampled = 0;
    StampNs updated = 0;
  };

  /// Step 1: propagation to the scan's end through the IMU samples (clipped ones inflated), or by
  /// constant velocity for a LiDAR-only bundle; the bias and gravity covariance is inflated when
  /// the IMU is lost and when it is back. nullptr, or why the scan is skipped.
  const char* propagate_scan(const ScanBundle& bundle, OdometryResult& r, StampNs t_end_imu) {
    if (bundle.lidar_only) {
      r.health.imu_mode = ImuMode::kLidarOnly;
      if (last_mode != ImuMode::kLidarOnly) inflate_imu_covariance();  // the IMU was lost
      if (auto ok = propagator.propagate_constant_velocity(x, P, omega_last, t_end_imu,
                                                           config.lidar_only);
          !ok) {
        return "constant-velocity prediction failed";
      }
    } else {
      if (last_mode == ImuMode::kLidarOnly) inflate_imu_covariance();  // the IMU is back
      const std::span<const ImuSample> imu = unclipped(bundle.imu, r);
      if (auto ok = propagator.propagate(x, P, imu, t_end_imu); !ok) {
        return "IMU data unusable for the scan (missing, unsorted or non-finite)";
      }
    }
    last_mode = r.health.imu_mode;
    return nullptr;
  }

  /// The state at the previous scan's end (where a re-deskew's constant motion starts).
  struct MotionStart {
    math::Mat3 R;
    math::Vec3 p;
    StampNs stamp_ns = 0;
  };

  /// Step 5 without (full) IMU data, before the final update: updates and deskews again.
  const char* update_redeskewed(const ScanBundle& bundle, OdometryResult& r, StageTimes& t,
                                bool& have_hints, const MotionStart& start) {
    // Without (full) IMU data the sweep was deskewed by a predicted rate, which is off by the
    // angular acceleration over the sweep: deskew it again by the motion the update found
    // (constant rate and velocity from the previous scan's end to the updated end pose) and
    // update again from the same prior (the prediction stays the only prior).
    const NavState x_pred = x;
    const Mat24 P_pred = P;
    for (int pass = 0; pass < kRedeskewPasses; ++pass) {
      if (const char* why = update_against_map(r, t, have_hints); why != nullptr) {
        return why;
      }
      const double dt = to_seconds(x.stamp_ns - start.stamp_ns);
      if (!(dt > 0.0)) break;
      redeskew_trace[0] = propagator.trace().front();
      redeskew_trace[0].R_world_imu = start.R;
      redeskew_trace[0].p_world_imu = start.p;
      redeskew_trace[0].stamp_ns = start.stamp_ns;
      redeskew_trace[0].omega_imu_radps = math::log_so3(start.R.transpose() * x.R_world_imu) / dt;
      redeskew_trace[0].v_world = (x.p_world_imu - start.p) / dt;
      redeskew_trace[0].acc_world_mps2.setZero();
      redeskew_trace[1] = redeskew_trace[0];
      redeskew_trace[1].stamp_ns = x.stamp_ns;
      redeskew_trace[1].R_world_imu = x.R_world_imu;
      redeskew_trace[1].p_world_imu = x.p_world_imu;
      x = x_pred;
      P = P_pred;
      if (const char* why = prepare_points(bundle, r, t, redeskew_trace); why != nullptr) {
        return why;
      }
    }
    return nullptr;
  }

  /// The biases' and gravity's covariance back to the initialiser's (their correlations with
  /// the rest dropped), when the IMU is lost and when it is back: the biases are re-estimated
  /// from the new data; their values and the gravity direction are kept.
  void inflate_imu_covariance() {
    const double var_bg = config.init.init_bias_gyr_std * config.init.init_bias_gyr_std;
    const double var_ba = config.init.init_bias_acc_std * config.init.init_bias_acc_std;
    const double var_g = ImuInitStd{}.gravity_rad * ImuInitStd{}.gravity_rad;
    const auto reset_block = [&](int first, int size, double var) {
      P.middleRows(first, size).setZero();
      P.middleCols(first, size).setZero();
      for (int i = first; i < first + size; ++i) P(i, i) = var;
    };
    reset_block(ErrIdx::kBg, 3, var_bg);
    reset_block(ErrIdx::kBa, 3, var_ba);
    reset_block(ErrIdx::kGrav, 2, var_g);
  }

  /// The bundle's samples with every reading clipped at its range (imu.gyro_range /
  /// imu.accel_range) flagged saturated, so its noise is scaled by saturated_noise_scale and the
  /// LiDAR carries those steps; the sweep is then deskewed again by the motion the update found.
  /// (Replacing the clipped axis by the predicted rate measured worse on the hand-held room:
  /// the prediction lags the motion by half a sweep.) The bundle's own samples when nothing is
  /// clipped or nothing needs a flag.
  std::span<const ImuSample> unclipped(std::span<const ImuSample> imu, OdometryResult& r) {
    const double gyro_limit = config.imu.gyro_range * kSaturationFraction;
    const double accel_limit = config.imu.accel_range * kSaturationFraction;
    const auto at_range = [&](const ImuSample& s) {
      return (gyro_limit > 0.0 && s.gyro_radps.cwiseAbs().maxCoeff() >= gyro_limit) ||
             (accel_limit > 0.0 && s.accel_mps2.cwiseAbs().maxCoeff() >= accel_limit);
    };
    int flagged = 0;
    int unflagged = 0;
    for (const ImuSample& s : imu) {
      if (s.saturated) {
        ++flagged;
      } else if (at_range(s)) {
        ++unflagged;
      }
    }
    if (flagged + unflagged == 0) return imu;
    r.health.saturated_samples = flagged + unflagged;
    r.health.imu_mode = ImuMode::kImuSaturated;
    if (unflagged == 0) return imu;
    reserve_scratch(imu_fixed, imu.size());
    imu_fixed.assign(imu.begin(), imu.end());
    for (ImuSample& s : imu_fixed) s.saturated = s.saturated || at_range(s);
    return imu_fixed;
  }

  /// The angular rate the next constant-velocity prediction uses: the IMU's at the scan end when it
  /// was tightly coupled, else the mean rate of the updated rotation over the scan (the LiDAR's, as
  /// KISS-ICP does).
  void remember_rate(ImuMode mode, const MotionStart& start) {
    const double dt = to_seconds(x.stamp_ns - start.stamp_ns);
    if (mode == ImuMode::kTight || !(dt > 0.0)) {
      if (mode == ImuMode::kTight) omega_last = propagator.trace().back().omega_imu_radps;
      return;
    }
    omega_last = math::log_so3(start.R.transpose() * x.R_world_imu) / dt;
  }

  /// The initialiser fed the bundle's samples; true once it has initialised the state (else r
  /// says what it waits for).
  bool initialize(const ScanBundle& bundle, OdometryResult& r) {
    for (const ImuSample& s : bundle.imu) initializer.add(s);
    if (!initializer.ready()) {
      r.health.status = OdometryStatus::kInitializing;
      return false;
    }
    auto init = initializer.initialize();
    if (!init) {
      initializer.reset();
      r.health.status = OdometryStatus::kInitializing;
      r.health.skip_reason = "initialisation failed (no gravity direction)";
      return false;
    }
    x = init->state;
    P = init->covariance;
    if (config.map.mode != MapMode::kOdometry) {
      // The initialiser's state is at the origin with yaw 0: moved to the given start in the
      // prior map's frame, with that start's uncertainty.
      move_state(start_position, start_yaw_rad);
    }
    x0 = x;
    state_offset_s = x.time_offset_s;
    state_registered = false;
    static_init = init->static_init;
    initialized = true;
    return true;
  }

  /// Yaw of R_world_imu about world z [rad] (of its x axis projected on the horizontal).
  static double yaw_of(const math::Mat3& R) { return std::atan2(R(1, 0), R(0, 0)); }

  /// The state moved rigidly (about world z and along it) so that the IMU is at p with yaw
  /// `yaw` (its roll and pitch kept); the position and yaw uncertainty set to a start's.
  /// Returns the motion applied (world -> world).
  Eigen::Isometry3d move_state(const Eigen::Vector3d& p, double yaw) {
    const Eigen::Matrix3d D_R =
        Eigen::AngleAxisd(yaw - yaw_of(x.R_world_imu), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Isometry3d D = Eigen::Isometry3d::Identity();
    D.linear() = D_R;
    D.translation() = p - D_R * x.p_world_imu;
    x.R_world_imu = D_R * x.R_world_imu;
    x.p_world_imu = p;
    x.v_world = D_R * x.v_world;
    // Position and rotation decorrelated from the rest, then widened: position isotropic, the
    // rotation's yaw (world z in the IMU frame; the rotation error is right-perturbed).
    for (const int first : {ErrIdx::kRot, ErrIdx::kPos}) {
      P.middleRows<3>(first).setZero();
      P.middleCols<3>(first).setZero();
    }
    P.block<3, 3>(ErrIdx::kPos, ErrIdx::kPos) =
        kPriorPositionStd_m * kPriorPositionStd_m * Eigen::Matrix3d::Identity();
    const Eigen::Vector3d z_imu = x.R_world_imu.transpose() * Eigen::Vector3d::UnitZ();
    const double var_tilt = ImuInitStd{}.rot_rad * ImuInitStd{}.rot_rad;
    P.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) =
        var_tilt * Eigen::Matrix3d::Identity() +
        (kPriorYawStd_rad * kPriorYawStd_rad - var_tilt) * z_imu * z_imu.transpose();
    return D;
  }

  /// 2. Range filter and decimation, 3. every point deskewed to the scan's end, 4. voxel
  /// downsampling into body. A skip reason, or nullptr.
  const char* prepare_points(const ScanBundle& bundle, OdometryResult& r, StageTimes& t,
                             std::span<const ImuTracePoint> trace) {
    range_filter(bundle.scan.points, config.preprocess, filtered.points);
    filtered.start_ns = bundle.scan.start_ns;
    filtered.end_ns = bundle.scan.end_ns;
    r.health.points_filtered = filtered.points.size();
    t.filtered = now();
    if (auto ok =
            deskew_scan(trace, filtered, x.R_imu_lidar, x.t_imu_lidar, x.time_offset_s, deskewed);
        !ok) {
      return "deskew failed";
    }
    t.deskewed = now();
    voxel.filter(deskewed, config.preprocess.filter_size_surf, downsampled);
    reserve_scratch(body, downsampled.size());
    reserve_scratch(world, downsampled.size());
    // The insert gate's copy (used only by inserted scans, which may first come long after the
    // warm-up, e.g. after a rest).
    reserve_scratch(kept_world, downsampled.size());
    body.resize(downsampled.size());
    for (std::size_t i = 0; i < downsampled.size(); ++i) {
      body[i] = Eigen::Vector3f(downsampled[i].x, downsampled[i].y, downsampled[i].z);
    }
    r.health.points_downsampled = body.size();
    t.downsampled = now();
    if (body.size() < static_cast<std::size_t>(kMinCorrespondences)) {
      return "too few points after filtering";
    }
    return nullptr;
  }

  /// 5. The IEKF update against the map; the first scan seeds the map instead. A skip reason,
  /// or nullptr with the state updated; have_hints: the update's neighbour searches can serve
  /// the map insert.
  const char* update_against_map(OdometryResult& r, StageTimes& t, bool& have_hints) {
    t.updated = t.downsampled;  // no update: the map stage starts where downsampling ended
    if (map.size() == 0) {
      r.health.status = OdometryStatus::kMapInitialized;
      return nullptr;
    }
    const ImuTracePoint& end = propagator.trace().back();
    ScanMotion motion;
    motion.omega_imu_radps = end.omega_imu_radps;
    motion.v_world = x.v_world;
    motion.time_offset_ref_s = x.time_offset_s;
    NavState x_try = x;
    Mat24 P_try = P;
    const IekfResult u = iekf.update(x_try, P_try, motion, body, search);
    t.updated = now();
    r.health.iterations = u.iterations;
    r.health.converged = u.converged;
    r.health.valid_correspondences = u.valid_correspondences;
    r.health.residual_rms_m = u.residual_rms_m;
    r.health.min_info_pos = u.min_info_pos;
    r.health.weak_pos_dir = u.min_info_pos_dir;
    r.health.min_info_rot = u.min_info_rot;
    r.health.weak_rot_dir = u.min_info_rot_dir;
    r.health.remapped_pos_dims = u.remapped_pos_dims;
    r.timing.update_ms = ms(t.downsampled, t.updated);
    if (u.valid_correspondences < kMinCorrespondences) {
      r.timing.propagate_ms = ms(t.start, t.propagated);
      r.health.no_map_match = true;
      return "too few valid correspondences with the map";
    }
    x = x_try;
    P = P_try;
    have_hints = true;
    r.health.status = u.min_info_pos < config.update.degenerate_min_info
                          ? OdometryStatus::kDegenerate
                          : OdometryStatus::kTracking;
    return nullptr;
  }

  /// 5b. A tightly coupled, updated sweep whose IMU says "at rest" while the filter is slow: the
  /// measurement v = 0 (zero_velocity.hpp).
  void zero_velocity_if_at_rest(const ScanBundle& bundle, OdometryResult& r) {
    const UpdateConfig& c = config.update;
    if (!c.zero_velocity || r.health.imu_mode != ImuMode::kTight) return;
    if (r.health.status != OdometryStatus::kTracking &&
        r.health.status != OdometryStatus::kDegenerate) {
      return;
    }
    if (x.v_world.norm() >= c.zero_velocity_speed_max || !imu_stationary(bundle.imu, x, c)) return;
    zero_velocity_update(x, P, c.zero_velocity_std);
    r.health.zero_velocity = true;
  }

  /// 7. The scan into the map, the local map kept bounded, then free-space carving. (Deterministic
  /// mode: a background rebuild started by an earlier scan is swapped in here, at the same point
  /// every run.)
  void insert_into_map(OdometryResult& r, bool have_hints, std::uint64_t map_version) {
    if (config.map.deterministic_rebuild) map.sync_rebuild();
    // Localization: the prior map is fixed (its tiles come and go through add_map_points and
    // remove_map_box only).
    if (config.map.mode == MapMode::kLocalization) return;
    r.health.map_moved = trim_local_map(x.p_world_imu);
    if (map.size() == 0 || moved_since_insert()) {
      insert_scan(r, have_hints, map_version);
    } else {
      // Not inserted (at rest); the insert's buffers are kept at this scan's size so that the
      // first insert once the robot moves does not allocate.
      map.reserve_insert_scratch(world.size());
    }
    if (carver.enabled()) {
      const Eigen::Matrix3d R = x.R_world_imu * x.R_imu_lidar;
      const Eigen::Vector3d t = x.R_world_imu * x.t_imu_lidar + x.p_world_imu;
      r.health.map_points_carved = carver.carve(map, R, t, deskewed).deleted;
    }
  }

  void insert_scan(OdometryResult& r, bool have_hints, std::uint64_t map_version) {
    inserted_R = x.R_world_imu;
    inserted_p = x.p_world_imu;
    if (!have_hints) {
      map.add_points(world, true);
      return;
    }
    // The update's last neighbour search saves most voxel searches of the insert.
    const PointToPlaneModel& model = iekf.model();
    KnnHints hints;
    hints.queries = model.search_points_world();
    hints.neighbors = model.neighbors();
    hints.counts = model.neighbor_counts();
    hints.k = static_cast<std::size_t>(model.knn());
    hints.max_dist_m = static_cast<float>(config.update.max_neighbor_distance);
    hints.tree_version = map_version;
    if (!(config.map.insert_max_residual > 0.0)) {
      map.add_points_downsampled(world, hints);
      return;
    }
    // Points off a plane the map has near them stay out: they become NaN, which the insert
    // skips (the batch keeps its size, so the hints still match it).
    const std::span<const double> res = model.residuals();
    const std::span<const std::uint8_t> valid = model.plane_valid();
    const std::size_t k = hints.k;
    const float gate_sq =
        static_cast<float>(4.0 * config.map.filter_size_map * config.map.filter_size_map);
    const std::size_t n = world.size();
    kept_world.assign(world.begin(), world.end());
    for (std::size_t i = 0; i < n && i < res.size(); ++i) {
      const std::uint8_t count = hints.counts[i];
      const bool off_plane =
          valid[i] != 0 && count > 0 && std::abs(res[i]) > config.map.insert_max_residual &&
          (hints.neighbors[i * k + count - 1] - hints.queries[i]).squaredNorm() <= gate_sq;
      if (!off_plane) continue;
      kept_world[i].setConstant(std::numeric_limits<float>::quiet_NaN());
      ++r.health.points_not_inserted;
    }
    map.add_points_downsampled(kept_world, hints);
  }

  /// True once the pose moved insert_min_translation or turned insert_min_rotation since the
  /// last scan inserted into the map.
  bool moved_since_insert() const {
    constexpr double kDegToRad = 3.14159265358979323846 / 180.0;
    const double moved_m = (x.p_world_imu - inserted_p).norm();
    const double turned_rad = math::log_so3(inserted_R.transpose() * x.R_world_imu).norm();
    return moved_m >= config.map.insert_min_translation ||
           turned_rad >= config.map.insert_min_rotation * kDegToRad;
  }

  OdometryConfig config;
  math::Mat3 inserted_R = math::Mat3::Identity();  // pose of the last scan inserted into the map
  math::Vec3 inserted_p = math::Vec3::Zero();
  MonotonicClockNs clock;
  ImuInitializer initializer;
  ImuPropagator propagator;
  Iekf iekf;
  TimeOffsetEstimator offset_estimator;
  LocalMap map;
  VoxelFilter voxel;
  NeighborSearch search;

  bool initialized = false;
  bool static_init = false;
  bool hold = false;                            // hold_updates()
  ImuMode last_mode = ImuMode::kTight;          // of the last propagation
  math::Vec3 omega_last = math::Vec3::Zero();   // for the constant-velocity prediction [rad/s]
  std::vector<ImuSample> imu_fixed;             // a bundle's samples, clipped ones flagged
  std::array<ImuTracePoint, 2> redeskew_trace;  // the motion an update found over its sweep
  NavState x;
  NavState x0;  // the initialiser's state of this run (moved with set_initial_pose)
  // With a prior map: where the next run starts (mapping.initial_*, set_initial_pose, or the last
  // pose before a reset).
  Eigen::Vector3d start_position = Eigen::Vector3d::Zero();
  double start_yaw_rad = 0.0;
  // The time offset x's stamp was placed with (its last propagation's), and whether x holds a
  // scan's registered pose (the time-offset estimator's start of the next scan pair).
  double state_offset_s = 0.0;
  bool state_registered = false;
  Mat24 P = Mat24::Zero();
  bool box_initialized = false;
  Eigen::Vector3d box_min = Eigen::Vector3d::Zero();
  Eigen::Vector3d box_max = Eigen::Vector3d::Zero();

  // Scratch buffers, reused from scan to scan.
  LidarScan filtered;
  std::vector<LidarPoint> deskewed;
  std::vector<LidarPoint> downsampled;
  std::vector<Eigen::Vector3f> body;
  std::vector<Eigen::Vector3f> world;
  std::vector<Eigen::Vector3f> trimmed;       // keep_trimmed(): left the local map
  std::vector<Eigen::Vector3f> trim_scratch;  // the map flattened at a move
  // The points of a scan to insert, NaN where the insert gate keeps one out.
  std::vector<Eigen::Vector3f> kept_world;
  FreeSpaceCarver carver;
};

std::expected<Odometry, std::string> Odometry::create(const OdometryConfig& c,
                                                      MonotonicClockNs clock, Executor& executor) {
  std::string e;
  const MapConfig& m = c.map;
  if (e.empty()) e = check(m.det_range > 0.0, "mapping.det_range", m.det_range, "must be > 0 m");
  if (e.empty()) {
    e = check(m.cube_side_length > 2.0 * kMoveThreshold * m.det_range, "mapping.cube_side_length",
              m.cube_side_length, "must exceed 3 * mapping.det_range");
  }
  if (e.empty()) {
    e = check(c.preprocess.filter_size_surf >= 0.0, "preprocess.filter_size_surf",
              c.preprocess.filter_size_surf, "must be >= 0 m");
  }
  if (!e.empty()) return std::unexpected(e);
  if (m.structure == MapStructure::kVoxelHash) {
    VoxelHashMapConfig vc;
    vc.downsample_side_m = static_cast<float>(m.filter_size_map);
    vc.voxel_side_m = static_cast<float>(m.voxel_map_side);
    vc.max_points_per_voxel = 0;  // room for every downsampling box: the same map as the tree's
    switch (m.voxel_map_neighbors) {
      case 7:
        vc.neighborhood = VoxelNeighborhood::kFaces7;
        break;
      case 19:
        vc.neighborhood = VoxelNeighborhood::kEdges19;
        break;
      case 27:
        vc.neighborhood = VoxelNeighborhood::kCube27;
        break;
      default:
        return std::unexpected(check(false, "mapping.voxel_map_neighbors",
                                     static_cast<double>(m.voxel_map_neighbors),
                                     "allowed 7, 19 or 27"));
    }
    auto vox = VoxelHashMap::create(vc);
    if (!vox) return std::unexpected("odometry config: map: " + vox.error());
    return Odometry(std::make_unique<Impl>(c, clock, executor, LocalMap(std::move(*vox))));
  }
  if (m.structure == MapStructure::kBucketKdTree) {
    BucketKdTreeConfig bc;
    bc.downsample_side_m = static_cast<float>(m.filter_size_map);
    auto bucket = BucketKdTree::create(bc);
    if (!bucket) return std::unexpected("odometry config: map: " + bucket.error());
    return Odometry(std::make_unique<Impl>(c, clock, executor, LocalMap(std::move(*bucket))));
  }
  IkdTreeConfig tc;
  tc.downsample_side_m = static_cast<float>(m.filter_size_map);
  tc.alpha_bal = static_cast<float>(m.alpha_bal);
  tc.alpha_del = static_cast<float>(m.alpha_del);
  tc.background_rebuild = m.background_rebuild;
  tc.swap_only_on_sync = m.deterministic_rebuild;
  tc.reserve_nodes = map_reserve_nodes(m);
  auto tree = IkdTree::create(tc, executor);
  if (!tree) return std::unexpected("odometry config: map: " + tree.error());
  return Odometry(std::make_unique<Impl>(c, clock, executor, LocalMap(std::move(*tree))));
}

Odometry::Odometry(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Odometry::Odometry(Odometry&&) noexcept = default;
Odometry& Odometry::operator=(Odometry&&) noexcept = default;
Odometry::~Odometry() = default;

OdometryResult Odometry::process(const ScanBundle& bundle, EarlyPoseSink* early) {
  return impl_->process(bundle, early);
}

bool Odometry::predict(std::span<const ImuSample> samples, StampNs target_imu_ns,
                       NavState& out) const {
  if (!impl_->initialized) return false;
  out = impl_->x;
  return ImuPropagator::propagate_mean(out, samples, target_imu_ns).has_value();
}

bool Odometry::initialized() const {
  return impl_->initialized;
}
const NavState& Odometry::state() const {
  return impl_->x;
}
const NavState& Odometry::initial_state() const {
  return impl_->x0;
}
std::size_t Odometry::map_size() const {
  return impl_->map.valid_size();
}

void Odometry::map_points(std::vector<Eigen::Vector3f>& out) const {
  impl_->map.flatten(out);
}

void Odometry::full_map_points(std::vector<Eigen::Vector3f>& out) const {
  impl_->map.flatten(out);
  out.insert(out.end(), impl_->trimmed.begin(), impl_->trimmed.end());
}

std::size_t Odometry::add_map_points(std::span<const Eigen::Vector3f> points) {
  return impl_->map.add_points(points, true);
}

std::size_t Odometry::remove_map_box(const Aabb3f& box) {
  return impl_->map.delete_box(box);
}

void Odometry::set_initial_pose(const Eigen::Vector3d& p_world_imu, double yaw_rad) {
  Impl& i = *impl_;
  i.start_position = p_world_imu;
  i.start_yaw_rad = yaw_rad;
  if (!i.initialized) return;
  // Odom continuity: the odom frame (at x0) moves with the state.
  const Eigen::Isometry3d D = i.move_state(p_world_imu, yaw_rad);
  i.x0.R_world_imu = D.linear() * i.x0.R_world_imu;
  i.x0.p_world_imu = D * i.x0.p_world_imu;
  i.x0.v_world = D.linear() * i.x0.v_world;
}

void Odometry::reset() {
  Impl& i = *impl_;
  const bool prior = i.config.map.mode != MapMode::kOdometry;
  if (prior && i.initialized) {
    // The next run starts where this one was, on the same map.
    i.start_position = i.x.p_world_imu;
    i.start_yaw_rad = Impl::yaw_of(i.x.R_world_imu);
  }
  i.initializer.reset();
  i.initialized = false;
  i.static_init = false;
  i.last_mode = ImuMode::kTight;
  i.omega_last.setZero();
  i.offset_estimator.reset();
  i.state_registered = false;
  i.x = NavState{};
  i.P.setZero();
  i.box_initialized = false;
  if (!prior) {
    i.map.build({});
    i.trimmed.clear();  // a new world frame: the old run's points do not belong to it
  }
}

void Odometry::hold_updates(bool hold) {
  impl_->hold = hold;
}

std::span<const Eigen::Vector3f> Odometry::last_scan_lidar() const {
  return impl_->body;
}

std::span<const Eigen::Vector3f> Odometry::last_registered_scan() const {
  return impl_->world;
}

}  // namespace liod
