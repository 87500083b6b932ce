// Global relocalisation on a prior map (issue 17). The map is what a pass-A drive through a
// simulated scene saw (sweeps placed with the true poses, voxel-downsampled); the queries are
// single sweeps of a pass B through the same scene from another start (SimulationConfig::pass),
// deskewed with the truth, with initial guesses up to 10 m off and any yaw. Measured: the success
// rate, the pose error of successes, and that no wrong lock is reported as success (sweeps of
// another scene must all come back lost).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <tuple>
#include <vector>

#include "liod/core/relocalizer.hpp"
#include "liod/sim/simulation.hpp"

namespace liod {
namespace {

sim::SimulationConfig scene_config(sim::SceneKind scene, sim::MotionKind motion, double duration_s,
                                   std::uint64_t seed, const char* lidar, const char* mode) {
  sim::SimulationConfig c;
  c.seed = c.motion.seed = seed;
  c.scene = scene;
  c.motion.kind = motion;
  c.motion.duration_s = duration_s;
  c.rest_s = 1.0;
  c.lidar = lidar;
  c.lidar_mode = mode;
  c.noise.dropout_probability = 0.005;
  c.T_imu_lidar.translation() = Eigen::Vector3d(0.0, 0.0, 0.1);
  return c;
}

/// Sweep k of `s` deskewed with the truth: in the body (IMU) frame at the sweep's end, and the
/// true pose there.
std::vector<Eigen::Vector3f> body_sweep(const sim::Simulation& s, std::size_t k,
                                        Eigen::Isometry3d& world_T_body_end) {
  const LidarScan scan = s.lidar().sweep(k);
  world_T_body_end = s.trajectory().evaluate(scan.end_ns).pose().isometry();
  const Eigen::Isometry3d end_inv = world_T_body_end.inverse();
  std::vector<Eigen::Vector3f> out;
  out.reserve(scan.points.size());
  for (const LidarPoint& p : scan.points) {
    const Eigen::Isometry3d T =
        end_inv * s.trajectory().evaluate(scan.start_ns + p.offset_ns).pose().isometry() *
        s.config().T_imu_lidar;
    out.push_back((T * Eigen::Vector3d(p.x, p.y, p.z)).cast<float>());
  }
  return out;
}

/// Every `stride`-th sweep of `s` in the world, averaged per voxel of side `voxel`.
std::vector<Eigen::Vector3f> world_map(const sim::Simulation& s, std::size_t stride, double voxel) {
  std::map<std::tuple<long, long, long>, std::pair<Eigen::Vector3d, int>> cells;
  for (std::size_t k = 0; k < s.lidar().num_sweeps(); k += stride) {
    Eigen::Isometry3d T;
    for (const Eigen::Vector3f& p : body_sweep(s, k, T)) {
      const Eigen::Vector3d w = T * p.cast<double>();
      auto [it, fresh] = cells.try_emplace({static_cast<long>(std::floor(w.x() / voxel)),
                                            static_cast<long>(std::floor(w.y() / voxel)),
                                            static_cast<long>(std::floor(w.z() / voxel))},
                                           Eigen::Vector3d::Zero(), 0);
      auto& c = it->second;
      c.first += w;
      ++c.second;
    }
  }
  std::vector<Eigen::Vector3f> out;
  out.reserve(cells.size());
  for (const auto& [key, c] : cells) out.push_back((c.first / c.second).cast<float>());
  return out;
}

struct Tally {
  int trials = 0;
  int successes = 0;
  int wrong_locks = 0;  ///< success reported more than 0.3 m or 2 degrees off
  double max_err_m = 0.0;
  double sum_err_m = 0.0;
  double max_err_deg = 0.0;
  double seconds = 0.0;
};

/// `trials` relocalisations of sweeps of `query` (spread over its motion) in `reloc`'s map,
/// guesses within 10 m horizontally (and 0.3 m vertically) of the truth and any yaw, roll and
/// pitch 0.3 degrees off.
Tally run_trials(const Relocalizer& reloc, const sim::Simulation& query, int trials,
                 std::uint64_t seed, bool report) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const std::size_t first = static_cast<std::size_t>(std::ceil(query.applied_rest_s() * 10.0));
  const std::size_t n = query.lidar().num_sweeps();
  Tally t;
  for (int i = 0; i < trials; ++i) {
    const std::size_t k =
        first + static_cast<std::size_t>(i) * (n - first - 1) / static_cast<std::size_t>(trials);
    Eigen::Isometry3d truth;
    const std::vector<Eigen::Vector3f> scan = body_sweep(query, k, truth);
    RelocalizationGuess g;
    const double r = 10.0 * std::sqrt(u(rng));
    const double a = 2.0 * std::numbers::pi * u(rng);
    g.position = truth.translation() +
                 Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.6 * (u(rng) - 0.5));
    g.radius_m = 10.0;
    g.yaw_rad = 2.0 * std::numbers::pi * u(rng);  // and yaw_radius_rad = pi: unknown
    const auto t0 = std::chrono::steady_clock::now();
    const RelocalizationResult res = reloc.localize(scan, Eigen::Quaterniond(truth.linear()), g);
    t.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++t.trials;
    const double err_m = (res.world_T_body.translation() - truth.translation()).norm();
    const double err_deg =
        Eigen::AngleAxisd(res.world_T_body.linear().transpose() * truth.linear()).angle() * 180.0 /
        std::numbers::pi;
    if (report) {
      std::printf(
          "  sweep %3zu: %s err %.3f m %.2f deg, inliers %.3f rms %.3f amb %.3f (scores %.3f) %s\n",
          k, res.success() ? "ok  " : "lost", err_m, err_deg, res.inlier_fraction, res.rms_m,
          res.ambiguity_ratio, res.score_ratio, res.reason.c_str());
    }
    if (!res.success()) continue;
    if (err_m > 0.3 || err_deg > 2.0) {
      ++t.wrong_locks;
      continue;
    }
    ++t.successes;
    t.sum_err_m += err_m;
    t.max_err_m = std::max(t.max_err_m, err_m);
    t.max_err_deg = std::max(t.max_err_deg, err_deg);
  }
  return t;
}

void print(const char* what, const Tally& t) {
  std::printf(
      "%s: %d / %d relocalised (%.1f %%), %d wrong locks; error of successes mean %.3f m, max "
      "%.3f m, %.2f deg; %.3f s per relocalisation\n",
      what, t.successes, t.trials, 100.0 * t.successes / std::max(1, t.trials), t.wrong_locks,
      t.successes > 0 ? t.sum_err_m / t.successes : 0.0, t.max_err_m, t.max_err_deg,
      t.seconds / std::max(1, t.trials));
}

struct SceneCase {
  sim::SceneKind scene;
  sim::MotionKind motion;
  double duration_s;
  double offset_s;
  const char* lidar;
  const char* mode;
  double map_voxel_m;
  RelocalizerConfig config;
  double max_mean_err_m;
};

void check_scene(const SceneCase& sc) {
  const sim::SimulationConfig ca =
      scene_config(sc.scene, sc.motion, sc.duration_s, 5, sc.lidar, sc.mode);
  sim::SimulationConfig cb = ca;
  cb.pass.start_offset_s = sc.offset_s;
  sim::SimulationConfig cother = ca;  // another scene altogether
  cother.seed = cother.motion.seed = 6;
  auto a = sim::Simulation::create(ca);
  auto b = sim::Simulation::create(cb);
  auto other = sim::Simulation::create(cother);
  ASSERT_TRUE(a && b && other);

  const std::vector<Eigen::Vector3f> map = world_map(*a, 5, sc.map_voxel_m);
  const auto t0 = std::chrono::steady_clock::now();
  auto reloc = Relocalizer::create(map, sc.config);
  ASSERT_TRUE(reloc.has_value()) << reloc.error();
  std::printf("map: %zu points, built in %.3f s\n", map.size(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // LIOD_RELOC_VERBOSE=1 prints every trial (error, fine score, RMS, ambiguity, reason).
  const bool verbose = std::getenv("LIOD_RELOC_VERBOSE") != nullptr;
  const Tally same = run_trials(*reloc, *b, 40, 17, verbose);
  print("pass B in pass A's map", same);
  EXPECT_GE(same.successes, 38) << "issue 17: >= 95 % of 40 trials";
  EXPECT_EQ(same.wrong_locks, 0);
  EXPECT_LT(same.sum_err_m / std::max(1, same.successes), sc.max_mean_err_m);

  const Tally foreign = run_trials(*reloc, *other, 12, 29, verbose);
  print("another scene in pass A's map", foreign);
  EXPECT_EQ(foreign.successes, 0) << "a sweep of another scene must never lock";
  EXPECT_EQ(foreign.wrong_locks, 0) << "a sweep of another scene must never lock";
}

TEST(Relocalizer, StreetPassBLocksOnPassAsMapAndAnotherStreetNever) {
  check_scene({sim::SceneKind::kStreet, sim::MotionKind::kDrive, 20.0, 6.0, "VLP-16", "", 0.5,
               RelocalizerConfig{}, 0.05});
}

TEST(Relocalizer, RoomPassBLocksOnPassAsMapAndAnotherRoomNever) {
  check_scene({sim::SceneKind::kRoom, sim::MotionKind::kHandheld, 8.0, 3.0, "OS1-64", "512x10",
               0.25, RelocalizerConfig::indoor(), 0.03});
}

TEST(Relocalizer, WithoutAGuessSearchesTheWholeMap) {
  // No prior at all: the whole street map's extent at the sensor's height (timing printed).
  const sim::SimulationConfig ca =
      scene_config(sim::SceneKind::kStreet, sim::MotionKind::kDrive, 20.0, 5, "VLP-16", "");
  sim::SimulationConfig cb = ca;
  cb.pass.start_offset_s = 6.0;
  auto a = sim::Simulation::create(ca);
  auto b = sim::Simulation::create(cb);
  ASSERT_TRUE(a && b);
  auto reloc = Relocalizer::create(world_map(*a, 5, 0.5));
  ASSERT_TRUE(reloc.has_value()) << reloc.error();
  const Eigen::AlignedBox3f box = reloc->bounds();
  {
    const std::size_t k = 80;  // one sweep: a whole-map search takes seconds
    Eigen::Isometry3d truth;
    const std::vector<Eigen::Vector3f> scan = body_sweep(*b, k, truth);
    const auto t0 = std::chrono::steady_clock::now();
    const RelocalizationResult res = reloc->localize(scan, Eigen::Quaterniond(truth.linear()),
                                                     std::nullopt, truth.translation().z());
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double err = (res.world_T_body.translation() - truth.translation()).norm();
    std::printf("whole map %.0f x %.0f m, sweep %zu: %s, error %.3f m, %zu poses scored, %.2f s\n",
                box.sizes().x(), box.sizes().y(), k,
                res.success() ? "relocalised" : res.reason.c_str(), err, res.poses_scored, s);
    EXPECT_TRUE(res.success()) << res.reason;
    EXPECT_LT(err, 0.1) << "never a wrong lock";
  }
}

TEST(Relocalizer, BadInputGivesErrorsOrLost) {
  std::vector<Eigen::Vector3f> few(50, Eigen::Vector3f::Zero());
  auto r = Relocalizer::create(few);
  ASSERT_FALSE(r.has_value());
  EXPECT_NE(r.error().find("50"), std::string::npos) << r.error();
  RelocalizerConfig bad;
  bad.coarse_cell_m = -1.0;
  std::vector<Eigen::Vector3f> grid;
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j)
      grid.emplace_back(static_cast<float>(i), static_cast<float>(j), 0.0F);
  }
  EXPECT_FALSE(Relocalizer::create(grid, bad).has_value());
  auto ok = Relocalizer::create(grid);
  ASSERT_TRUE(ok.has_value()) << ok.error();
  // An empty scan, and a guess with a NaN position: lost with a reason, no crash.
  const RelocalizationResult empty =
      ok->localize({}, Eigen::Quaterniond::Identity(), RelocalizationGuess{});
  EXPECT_FALSE(empty.success());
  EXPECT_FALSE(empty.reason.empty());
  std::vector<Eigen::Vector3f> scan;
  for (int i = 0; i < 400; ++i) {
    scan.emplace_back(static_cast<float>(i % 20) - 10.0F, static_cast<float>(i / 20) - 10.0F,
                      -1.5F);
  }
  RelocalizationGuess nan_guess;
  nan_guess.position.x() = std::numeric_limits<double>::quiet_NaN();
  const RelocalizationResult nan_res =
      ok->localize(scan, Eigen::Quaterniond::Identity(), nan_guess);
  EXPECT_FALSE(nan_res.success());
  EXPECT_FALSE(nan_res.reason.empty());
  // A flat floor alone fixes neither x, y nor yaw: ambiguous, so lost.
  RelocalizationGuess g;
  g.position = Eigen::Vector3d(10.0, 10.0, 1.5);
  const RelocalizationResult flat = ok->localize(scan, Eigen::Quaterniond::Identity(), g);
  EXPECT_FALSE(flat.success()) << flat.reason;
}

}  // namespace
}  // namespace liod
