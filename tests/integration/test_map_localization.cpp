// Localisation on a prior map through LiveOdometry (the daemon's and liod-replay's core; issue
// 17): pass A maps a street, pass B drives the same street backwards from 6 s into pass A's
// motion (facing the other way), with mapping.mode localization on A's map. Every pose is judged
// in the map frame: pass A's estimate is aligned to the ground truth once, and that alignment is
// applied unchanged to pass B (the map's frame, not a fit of B).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "integration/sim_bundles.hpp"
#include "liod/core/live_odometry.hpp"
#include "liod/dataset/map_file.hpp"
#include "liod/eval/metrics.hpp"
#include "liod/setup/prior_map.hpp"
#include "liod/sim/simulation.hpp"

namespace liod {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Pass {
  std::vector<LidarScan> scans;
  std::vector<ImuSample> imu;
  std::vector<StampedPose> truth;
};

Pass simulate(sim::SceneKind scene, double offset_s, bool reverse, std::uint64_t seed = 21) {
  sim::SimulationConfig c =
      test_support::sim_config(scene, sim::MotionKind::kDrive, 10.0, seed, "OS1-64", "512x10", 1.5);
  if (scene == sim::SceneKind::kRoom) c.motion.kind = sim::MotionKind::kHandheld;
  c.pass.start_offset_s = offset_s;
  c.pass.reverse = reverse;
  auto s = sim::Simulation::create(c);
  EXPECT_TRUE(s.has_value()) << s.error();
  Pass p;
  if (!s) return p;
  p.truth = s->ground_truth();
  p.imu = s->imu().samples;
  p.scans = test_support::simulate_sweeps(*s);
  return p;
}

OdometryConfig odometry_config(MapMode mode) {
  OdometryConfig c;
  c.extrinsic.extrinsic_T = test_support::kSimLidarInImu_m;
  c.map.deterministic_rebuild = true;
  c.map.mode = mode;
  return c;
}

double yaw_of(const Eigen::Matrix3d& R) {
  return std::atan2(R(1, 0), R(0, 0));
}

/// What a run saw: the poses of updated scans, the localisation per scan, and a hook that may
/// act on the estimator after a scan (a kidnapping, a pose request).
struct Outcome {
  std::vector<StampedPose> poses;
  std::vector<LocalizationState> states;  // per scan with a pose
  LiveCounters counters;
  std::vector<Eigen::Vector3f> map;
};

class Sink final : public LiveOdometrySink {
 public:
  explicit Sink(Outcome& run) : run_(run) {}
  void on_pose(const OdometryResult&, StampNs) override {}
  void on_scan(const OdometryResult& r) override {
    if (!r.has_pose) return;
    ++scans_;
    if (r.health.status == OdometryStatus::kSkipped) return;
    StampedPose p;
    p.stamp_ns = r.stamp_ns;
    p.q = Eigen::Quaterniond(r.state.R_world_imu).normalized();
    p.p = r.state.p_world_imu;
    run_.poses.push_back(p);
  }
  void on_reset(std::string_view) override {}
  std::size_t scans() const { return scans_; }

 private:
  Outcome& run_;
  std::size_t scans_ = 0;
};

using Hook = std::function<void(LiveOdometry&, std::size_t scan_index)>;

/// The pass through LiveOdometry in arrival order; `prior` loaded first (prior modes).
Outcome run(const Pass& pass, const OdometryConfig& oc, const LiveOdometryConfig& lc,
            const std::vector<Eigen::Vector3f>& prior = {}, const Hook& hook = {}) {
  Outcome out;
  auto odo = Odometry::create(oc);
  EXPECT_TRUE(odo.has_value()) << odo.error();
  if (!odo) return out;
  if (!prior.empty()) odo->add_map_points(prior);
  LiveOdometry live(lc, std::move(*odo));
  Sink sink(out);
  std::size_t next_imu = 0;
  LidarScan scan;
  for (std::size_t k = 0; k < pass.scans.size(); ++k) {
    const LidarScan& sweep = pass.scans[k];
    while (next_imu < pass.imu.size() && pass.imu[next_imu].stamp_ns <= sweep.end_ns) {
      live.push_imu(pass.imu[next_imu++], 0, sink);
    }
    if (next_imu < pass.imu.size()) live.push_imu(pass.imu[next_imu++], 0, sink);
    scan.start_ns = sweep.start_ns;
    scan.end_ns = sweep.end_ns;
    scan.points.assign(sweep.points.begin(), sweep.points.end());
    const std::size_t before = sink.scans();
    live.push_scan(scan, 0, sink);
    if (sink.scans() != before) out.states.push_back(live.counters().localization_state);
    if (hook) hook(live, k);
  }
  live.process_ready(sink);
  out.counters = live.counters();
  live.odometry().map_points(out.map);
  return out;
}

/// Pass A mapped, its estimate aligned to the truth once (the map frame -> the scene frame).
struct MappedScene {
  Pass a;
  Outcome run_a;
  eval::Alignment map_to_scene;
};

const MappedScene& street() {
  static const MappedScene s = [] {
    MappedScene m;
    m.a = simulate(sim::SceneKind::kStreet, 0.0, false);
    m.run_a = run(m.a, odometry_config(MapMode::kOdometry), {});
    auto ev = eval::evaluate(m.a.truth, m.run_a.poses);
    EXPECT_TRUE(ev.has_value()) << ev.error();
    if (ev) m.map_to_scene = ev->alignment;
    return m;
  }();
  return s;
}

/// The poses' error in the map frame against the truth: max over the poses after `from_ns`.
double max_error_m(const std::vector<StampedPose>& poses, const Pass& pass,
                   const eval::Alignment& map_to_scene, StampNs from_ns = 0) {
  double worst = 0.0;
  for (const StampedPose& p : poses) {
    if (p.stamp_ns < from_ns) continue;
    StampedPose t;
    if (!interpolate_at(pass.truth, p.stamp_ns, t)) continue;
    worst = std::max(worst, (map_to_scene.apply(p.p) - t.p).norm());
  }
  return worst;
}

LiveOdometryConfig localization_config(double radius_m = 10.0) {
  LiveOdometryConfig lc;
  lc.localization.enabled = true;
  lc.localization.search_radius_m = radius_m;
  return lc;
}

/// Pass B's start in the scene frame (its truth's first pose) moved by (dx, dy) and turned by
/// dyaw: the initial guess, in the map frame.
OdometryConfig guess_config(const Pass& b, const eval::Alignment& map_to_scene, double dx,
                            double dy, double dyaw_deg) {
  OdometryConfig oc = odometry_config(MapMode::kLocalization);
  const Eigen::Matrix3d R_map_scene = map_to_scene.R_gt_est.transpose();
  const Eigen::Vector3d p_map = R_map_scene * (b.truth.front().p - map_to_scene.t_gt_est);
  oc.map.initial_position = p_map + Eigen::Vector3d(dx, dy, 0.0);
  oc.map.initial_yaw =
      (yaw_of(R_map_scene * b.truth.front().q.toRotationMatrix()) * 180.0 / kPi) + dyaw_deg;
  if (oc.map.initial_yaw > 360.0) oc.map.initial_yaw -= 360.0;
  return oc;
}

TEST(MapLocalization, RelocalisesFromAGuessTenMetresOffFacingAnyWay) {
  // Pass B drives backwards (turned 180 degrees against pass A); the guess is 9.2 m off and
  // turned another 150 degrees. The first deskewed scan is searched: the fix is within 2 s of
  // data, every pose after it within 5 cm of the truth in the map frame, the map unchanged.
  const MappedScene& s = street();
  ASSERT_GT(s.run_a.map.size(), 1000U);
  const Pass b = simulate(sim::SceneKind::kStreet, 6.0, true);
  const OdometryConfig oc = guess_config(b, s.map_to_scene, 7.0, -6.0, 150.0);
  const Outcome r = run(b, oc, localization_config(), s.run_a.map);
  const LocalizationCounters& lz = r.counters.localization;
  std::printf(
      "relocalisation: %llu attempts, %llu fixes, first fix after %.2f s, inliers %.3f, "
      "rms %.4f m, ambiguity %.3f; %zu poses\n",
      static_cast<unsigned long long>(lz.attempts), static_cast<unsigned long long>(lz.successes),
      to_seconds(lz.first_tracking_ns - lz.first_scan_ns), lz.last_inlier_fraction, lz.last_rms_m,
      lz.last_ambiguity_ratio, r.poses.size());
  EXPECT_EQ(r.counters.localization_state, LocalizationState::kTracking);
  EXPECT_GE(lz.successes, 1U);
  EXPECT_EQ(lz.losses, 0U);
  ASSERT_NE(lz.first_tracking_ns, 0);
  EXPECT_LE(lz.first_tracking_ns - lz.first_scan_ns, from_seconds(2.0));
  ASSERT_GT(r.poses.size(), 40U);
  // No scan updated before the fix (updates are held): the first pose is on the map already.
  EXPECT_GE(r.poses.front().stamp_ns, lz.first_tracking_ns);
  const double worst = max_error_m(r.poses, b, s.map_to_scene);
  std::printf("pass B in the map frame: max error %.4f m over %zu poses\n", worst, r.poses.size());
  EXPECT_LT(worst, 0.05);
  EXPECT_EQ(r.map.size(), s.run_a.map.size()) << "localization changed the prior map";
}

TEST(MapLocalization, NeverReportsAFixOnAMapOfAnotherPlace) {
  // The street's pass B on a map of another street (another seed): every attempt is lost, no
  // scan is updated against the wrong map, the state stays relocalizing.
  const MappedScene& s = street();
  const Pass other = simulate(sim::SceneKind::kStreet, 0.0, false, 77);
  const Outcome other_map = run(other, odometry_config(MapMode::kOdometry), {});
  const Pass b = simulate(sim::SceneKind::kStreet, 6.0, true);
  const OdometryConfig oc = guess_config(b, s.map_to_scene, 2.0, 1.0, 30.0);
  const Outcome r = run(b, oc, localization_config(), other_map.map);
  const LocalizationCounters& lz = r.counters.localization;
  std::printf("wrong map: %llu attempts, last inliers %.3f (%s)\n",
              static_cast<unsigned long long>(lz.attempts), lz.last_inlier_fraction,
              lz.last_reason);
  EXPECT_GE(lz.attempts, 5U);
  EXPECT_EQ(lz.successes, 0U);
  EXPECT_TRUE(r.poses.empty()) << "a scan was registered on the wrong map";
  EXPECT_EQ(r.counters.localization_state, LocalizationState::kRelocalizing);
  EXPECT_STRNE(lz.last_reason, "");
}

TEST(MapLocalization, FindsItselfAgainAfterAKidnapping) {
  // Tracking, then the estimate is moved 6 m sideways and turned 40 degrees (a kidnapping: as if
  // the state had diverged): the matches collapse, lost after mapping.lost_scans poor scans, the
  // pose is searched again around the wrong one and found; the poses after that are on the map.
  const MappedScene& s = street();
  const Pass b = simulate(sim::SceneKind::kStreet, 6.0, true);
  const OdometryConfig oc = guess_config(b, s.map_to_scene, 1.0, 0.5, 10.0);
  StampNs kidnapped_ns = 0;
  const Outcome r =
      run(b, oc, localization_config(), s.run_a.map, [&](LiveOdometry& live, std::size_t k) {
        if (k != 40 || !live.odometry().initialized()) return;
        const NavState& x = live.odometry().state();
        kidnapped_ns = x.stamp_ns;
        live.odometry().set_initial_pose(x.p_world_imu + Eigen::Vector3d(0.0, 6.0, 0.0),
                                         yaw_of(x.R_world_imu) + 40.0 * kPi / 180.0);
      });
  const LocalizationCounters& lz = r.counters.localization;
  std::printf("kidnapping: %llu losses, %llu fixes, %llu attempts\n",
              static_cast<unsigned long long>(lz.losses),
              static_cast<unsigned long long>(lz.successes),
              static_cast<unsigned long long>(lz.attempts));
  ASSERT_NE(kidnapped_ns, 0);
  EXPECT_EQ(lz.losses, 1U);
  EXPECT_EQ(lz.successes, 2U);
  EXPECT_EQ(r.counters.localization_state, LocalizationState::kTracking);
  EXPECT_EQ(r.counters.resets, 0U) << "lost on a prior map relocalises, it does not reset";
  // After the second fix (and 0.5 s to settle) every pose is on the map again.
  const double worst =
      max_error_m(r.poses, b, s.map_to_scene, lz.tracking_since_ns + from_seconds(0.5));
  std::printf("after the second fix: max error %.4f m\n", worst);
  EXPECT_LT(worst, 0.05);
}

TEST(MapLocalization, APoseRequestRelocalisesAroundIt) {
  // The start guess is 8 m off with a search radius of 2 m: lost, attempt after attempt, never a
  // wrong fix. Then a pose request (an operator's /initialpose) 1 m off the truth: found.
  const MappedScene& s = street();
  const Pass b = simulate(sim::SceneKind::kStreet, 6.0, true);
  const OdometryConfig oc = guess_config(b, s.map_to_scene, 8.0, 0.0, 0.0);
  std::uint64_t successes_before = 0;
  std::uint64_t attempts_before = 0;
  const Outcome r =
      run(b, oc, localization_config(2.0), s.run_a.map, [&](LiveOdometry& live, std::size_t k) {
        if (k != 30) return;
        successes_before = live.counters().localization.successes;
        attempts_before = live.counters().localization.attempts;
        StampedPose t;
        ASSERT_TRUE(interpolate_at(b.truth, live.odometry().state().stamp_ns, t));
        const Eigen::Matrix3d R_map_scene = s.map_to_scene.R_gt_est.transpose();
        RelocalizationGuess g;
        g.position =
            R_map_scene * (t.p - s.map_to_scene.t_gt_est) + Eigen::Vector3d(0.7, -0.7, 0.0);
        g.radius_m = 3.0;
        g.yaw_rad = yaw_of(R_map_scene * t.q.toRotationMatrix()) + 0.3;
        g.yaw_radius_rad = 0.8;
        live.request_pose(g);
      });
  const LocalizationCounters& lz = r.counters.localization;
  EXPECT_GE(attempts_before, 3U);
  EXPECT_EQ(successes_before, 0U);
  EXPECT_EQ(lz.requests, 1U);
  EXPECT_EQ(lz.successes, 1U);
  EXPECT_EQ(r.counters.localization_state, LocalizationState::kTracking);
  ASSERT_GT(r.poses.size(), 20U);
  EXPECT_LT(max_error_m(r.poses, b, s.map_to_scene), 0.05);
}

TEST(MapLocalization, MappingOnPriorKeepsWhatADroppedTileGained) {
  // mapping_on_prior: tile A (around (10, 10)) is loaded and extended by 40 points (as scans
  // would), then dropped when the sensor goes to tile B 500 m away: the save holds A with its
  // additions; back at A, the estimator gets A with them again, not the file's A.
  const std::filesystem::path file = std::filesystem::temp_directory_path() /
                                     ("liod_prior_edit_" + std::to_string(::getpid()) + ".pcd");
  std::vector<Eigen::Vector3f> prior;
  for (float i = 0.0F; i < 10.0F; i += 1.0F) {
    for (float j = 0.0F; j < 10.0F; j += 1.0F) {
      prior.emplace_back(2.0F + 1.5F * i, 2.0F + 1.5F * j, 0.0F);    // tile A
      prior.emplace_back(482.0F + 1.5F * i, 2.0F + 1.5F * j, 0.0F);  // tile B
    }
  }
  ASSERT_TRUE(dataset::write_map(file, prior, {}));
  MapConfig m;
  m.mode = MapMode::kMappingOnPrior;
  m.prior_map = file.string();
  m.prior_tile_radius = 50.0;
  auto keeper = setup::PriorMapKeeper::open(m);
  ASSERT_TRUE(keeper && keeper->has_value()) << (keeper ? "" : keeper.error());
  OdometryConfig oc = odometry_config(MapMode::kMappingOnPrior);
  auto odo = Odometry::create(oc);
  ASSERT_TRUE(odo);
  ASSERT_TRUE((*keeper)->update(*odo, Eigen::Vector3d(10, 10, 0)));
  EXPECT_EQ(odo->map_size(), 100U);
  std::vector<Eigen::Vector3f> gained;
  for (float i = 0.0F; i < 8.0F; i += 1.0F) {
    for (float j = 0.0F; j < 5.0F; j += 1.0F) gained.emplace_back(2.25F + i, 3.25F + j, 2.25F);
  }
  EXPECT_EQ(odo->add_map_points(gained), 40U);
  ASSERT_TRUE((*keeper)->update(*odo, Eigen::Vector3d(490, 10, 0)));
  EXPECT_EQ(odo->map_size(), 100U) << "B alone";
  EXPECT_EQ((*keeper)->edited_tiles(), 1U);
  std::vector<Eigen::Vector3f> unloaded;
  ASSERT_TRUE((*keeper)->append_unloaded(unloaded));
  EXPECT_EQ(unloaded.size(), 140U) << "A as it was extended";
  const auto has = [](const std::vector<Eigen::Vector3f>& v, const Eigen::Vector3f& p) {
    return std::any_of(v.begin(), v.end(), [&](const auto& q) { return (q - p).norm() < 1e-4F; });
  };
  for (const auto& g : gained) EXPECT_TRUE(has(unloaded, g));
  ASSERT_TRUE((*keeper)->update(*odo, Eigen::Vector3d(10, 10, 0)));
  EXPECT_EQ(odo->map_size(), 140U) << "A back, with what it gained";
  std::vector<Eigen::Vector3f> now;
  odo->map_points(now);
  for (const auto& g : gained) EXPECT_TRUE(has(now, g));
  unloaded.clear();
  ASSERT_TRUE((*keeper)->append_unloaded(unloaded));
  EXPECT_EQ(unloaded.size(), 100U) << "B from the file";
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace liod
