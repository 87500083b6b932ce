#pragma once
/// @file relocalizer.hpp
/// Global relocalisation on a prior map (issue 17): where is the body in a map it was not
/// tracking in, from one (or a few merged) deskewed scans whose gravity direction is known.
///
/// Method (coarse to fine, all deterministic; pure computation: no I/O, threads or clocks):
///  1. Level the scan: rotate the body points by the known roll and pitch (the yaw of the given
///     attitude is ignored), so the search is over x, y, z and yaw only.
///  2. Coarse correlative search: the map points near the search region are rasterised into a
///     3-D likelihood grid (a cell is 1 where the map has a point, decaying over the next two
///     cells), and a subsample of the levelled scan is scored (mean likelihood of its points)
///     at every yaw step and every translation step within the guess's radius. The best
///     hypotheses, pairwise distinct (non-maximum suppression), go on.
///  3. Each is searched again on a grid of half the cell with finer steps around it.
///  4. The best few are refined by robust point-to-plane ICP against the map (nearest map point
///     from a k-d tree, the plane fitted to its k neighbours once when the map is set), first in
///     x, y, z, yaw, then in all six degrees of freedom.
///  5. Fine score: the fraction of the scan's points within inlier_distance_m of their plane
///     (and near a map point). The verdict is success only when the best hypothesis's fine
///     score and RMS clear their thresholds AND the best distinct other hypothesis leaves
///     clearly more of the scan unexplained (ambiguity ratio); anything else is "lost", never a
///     guess. (Comparing unexplained rather than explained fractions matters in small closed
///     rooms: a pose turned by 180 degrees still explains ~93 % of the points, the right one
///     99 %: the other leaves ten times as many points unexplained.)
/// Related work: Olson, "Real-time correlative scan matching" (ICRA 2009) for the coarse search;
/// Hess et al., "Real-time loop closure in 2D LIDAR SLAM" (Cartographer, ICRA 2016) for the
/// multi-resolution idea.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <expected>
#include <memory>
#include <optional>
#include <span>
#include <string>

namespace liod {

/// Tuning of the relocaliser. The defaults suit a street map downsampled at 0.5 m and one
/// sweep of a 16-128 beam LiDAR; for a room use indoor().
struct RelocalizerConfig {
  // Search.
  double coarse_cell_m = 1.0;        ///< likelihood grid cell, translation step of step 2 [m]
  double coarse_yaw_step_deg = 5.0;  ///< yaw step of step 2 [deg]
  double z_radius_m = 1.0;     ///< height searched around the guess (step 2, one cell steps) [m]
  int coarse_hypotheses = 24;  ///< distinct hypotheses kept from step 2
  int fine_hypotheses = 6;     ///< distinct hypotheses refined by ICP (steps 3-4)
  double distinct_distance_m = 1.5;  ///< hypotheses closer than this in position ...
  double distinct_yaw_deg = 10.0;    ///< ... and yaw are the same one (suppression, ambiguity)
  // Scan subsampling.
  double min_range_m = 1.0;   ///< scan points nearer than this are ignored [m]
  double max_range_m = 40.0;  ///< and farther than this [m]
  int coarse_points =
      500;                 ///< scan points scored in steps 2-3 (after a coarse_cell_m voxel filter)
  int fine_points = 1500;  ///< scan points used in ICP and the fine score (0.25 m voxel filter)
  // ICP.
  int icp_iterations = 20;          ///< 4-DOF iterations, then half as many in 6 DOF
  double icp_max_distance_m = 1.0;  ///< correspondences farther than this are not used [m]
  double icp_robust_scale_m = 0.2;  ///< Cauchy scale of the point-to-plane residuals [m]
  int plane_neighbors = 6;          ///< map neighbours a plane is fitted to
  double plane_thickness_m = 0.15;  ///< a neighbour farther from the plane: no plane there [m]
  // Verdict.
  double inlier_distance_m = 0.15;   ///< a point within this of its plane is an inlier [m]
  double inlier_neighbor_m = 0.75;   ///< ... and within this of the nearest map point [m]
  double min_inlier_fraction = 0.8;  ///< success needs at least this fine score
  double max_rms_m = 0.06;           ///< and an inlier point-to-plane RMS at most this [m]
  /// and an ambiguity ratio (RelocalizationResult::ambiguity_ratio) at most this
  double max_ambiguity_ratio = 0.5;
  int min_points = 100;  ///< fewer usable scan points: lost

  /// The preset for rooms and other small indoor spaces (a map downsampled at about 0.25 m):
  /// 0.5 m cells, points within 20 m, hypotheses distinct beyond 0.75 m, height searched 0.5 m.
  static RelocalizerConfig indoor() {
    RelocalizerConfig c;
    c.coarse_cell_m = 0.5;
    c.max_range_m = 20.0;
    c.distinct_distance_m = 0.75;
    c.z_radius_m = 0.5;
    return c;
  }
};

/// A prior on the pose: position within radius, yaw within yaw_radius (pi: unknown).
struct RelocalizationGuess {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  ///< body position in the map [m]
  double radius_m = 10.0;                              ///< horizontal uncertainty [m]
  double yaw_rad = 0.0;                                ///< body heading in the map [rad]
  double yaw_radius_rad = 3.141592653589793;           ///< pi = any yaw
};

struct RelocalizationResult {
  enum class Verdict { kSuccess, kLost };
  Verdict verdict = Verdict::kLost;
  Eigen::Isometry3d world_T_body = Eigen::Isometry3d::Identity();  ///< best hypothesis
  double inlier_fraction = 0.0;  ///< fine score of the best hypothesis
  double rms_m = 0.0;            ///< point-to-plane RMS of its inliers [m]
  /// The best's unexplained (non-inlier) fraction over that of the best distinct other
  /// hypothesis, 1 / points_used added to both: 1 = the other explains the scan as well, 0.1 =
  /// it leaves ten times as many points unexplained (0: there was no other).
  double ambiguity_ratio = 0.0;
  /// Fine score of the best distinct other over the best's (for diagnostics).
  double score_ratio = 0.0;
  double coarse_score = 0.0;     ///< step 2's score of the best hypothesis
  std::size_t poses_scored = 0;  ///< coarse and medium poses evaluated
  std::size_t points_used = 0;   ///< scan points in the fine score
  std::string reason;            ///< why lost (empty on success)
  bool success() const { return verdict == Verdict::kSuccess; }
};

/// A prior map and its search structures. Build once per map (O(n log n) plus a plane fit per
/// point: 0.1 s for 45k points), then localise any number of times. localize() is const and keeps
/// no state between calls (scratch is allocated per call), so results depend only on the inputs;
/// it is not safe to call concurrently (the k-d tree's queries are single-threaded).
/// Measured (tests/unit/core/test_relocalizer.cpp, one 0.1 s sweep, guesses up to 10 m off and any
/// yaw, a loaded 2-core machine): 0.13-0.17 s per relocalisation, pose error a few millimetres.
class Relocalizer {
 public:
  /// The map's world-frame points (e.g. the saved map, downsampled at about 0.5 m). Errors on an
  /// invalid config or a map with fewer than 100 finite points.
  static std::expected<Relocalizer, std::string> create(std::span<const Eigen::Vector3f> map_world,
                                                        const RelocalizerConfig& config = {});
  Relocalizer(Relocalizer&&) noexcept;
  Relocalizer& operator=(Relocalizer&&) noexcept;
  ~Relocalizer();

  /// Where the scan was taken. scan_body: deskewed points in the body frame (the frame the
  /// result's world_T_body maps from); a few scans merged into one body frame (with the
  /// odometry's relative poses) work the same way. attitude: the body's orientation in a
  /// gravity-aligned frame (z up); only its roll and pitch are used (errors of a few tenths of a
  /// degree are corrected by the final 6-DOF step). guess: where to search; without one the whole
  /// map's horizontal extent is searched at the height guess_z_m: the time grows with the area
  /// (8-10 s for a 245 x 210 m street map), and beyond 8 M coarse cells (a map diagonal of about
  /// 300 m) the result is lost with "search region too large". Bad input (no points in range, a
  /// non-finite guess) gives lost with a reason, never a crash.
  RelocalizationResult localize(std::span<const Eigen::Vector3f> scan_body,
                                const Eigen::Quaterniond& attitude,
                                const std::optional<RelocalizationGuess>& guess,
                                double guess_z_m = 0.0) const;

  const RelocalizerConfig& config() const;
  std::size_t map_size() const;
  /// Bounding box of the map's points [m].
  Eigen::AlignedBox3f bounds() const;

 private:
  struct Impl;
  explicit Relocalizer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod
