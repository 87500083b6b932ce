#pragma once
/// @file metrics.hpp
/// Trajectory accuracy of an estimate against ground truth: time association with interpolation,
/// Umeyama alignment, absolute trajectory error (ATE), end-point drift and the KITTI odometry
/// benchmark's relative error over path segments.
///
/// Frames: ground-truth poses are T_gtworld_body, estimate poses T_estworld_body of the same body
/// frame; the alignment is the fixed transform T_gtworld_estworld (optionally with a scale).
/// Every function is pure and thread-safe (no shared state).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "liod/types/pose.hpp"

namespace liod::eval {

/// Default association tolerance: an estimate is matched when the nearest ground-truth sample is at
/// most this far from it in time [s].
inline constexpr double kDefaultMaxDt_s = 0.05;

/// Ground truth sampled at the estimate's stamps.
struct Association {
  std::vector<StampedPose> gt;   ///< gt interpolated at est[i].stamp_ns (liod::interpolate_at)
  std::vector<StampedPose> est;  ///< the matched estimate poses, in estimate order
  std::size_t num_est = 0;       ///< estimate poses offered
  std::size_t num_outside = 0;   ///< estimate poses outside the ground truth's time span
  std::size_t num_in_gap = 0;    ///< estimate poses farther than max_dt from every gt sample
  std::size_t matched() const { return est.size(); }
};

/// For each estimate pose inside the gt time span whose nearest gt sample lies within max_dt_s,
/// interpolates gt at its stamp (linear position, slerp rotation). `gt` must be sorted by stamp.
Association associate(std::span<const StampedPose> gt, std::span<const StampedPose> est,
                      double max_dt_s = kDefaultMaxDt_s);

/// Similarity transform from the estimate's world to the ground truth's world:
/// p_gt = scale * R_gt_est * p_est + t_gt_est.
struct Alignment {
  Eigen::Matrix3d R_gt_est = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_gt_est = Eigen::Vector3d::Zero();  ///< [m]
  double scale = 1.0;                                  ///< 1 unless aligned with scale

  Eigen::Vector3d apply(const Eigen::Vector3d& p_est) const {
    return scale * (R_gt_est * p_est) + t_gt_est;
  }
  /// The pose in the ground truth's world: rotation R_gt_est * R, position apply(p).
  StampedPose apply(const StampedPose& T_est_body) const;
  /// T_gt_est as a rigid transform (the scale is not part of it).
  Eigen::Isometry3d T_gt_est() const;
};

/// Least-squares alignment of corresponding points, Umeyama, "Least-squares estimation of
/// transformation parameters between two point patterns", IEEE TPAMI 13(4), 1991, eqs. (34)-(43):
/// minimises sum |p_gt - (s R p_est + t)|^2 over R in SO(3), t and (if with_scale) s > 0; s = 1
/// otherwise. Needs at least 3 pairs; with_scale needs the estimate points not all equal.
std::expected<Alignment, std::string> umeyama(std::span<const Eigen::Vector3d> p_est,
                                              std::span<const Eigen::Vector3d> p_gt,
                                              bool with_scale = false);

/// Summary of a set of non-negative errors (NaN everywhere when empty).
struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0.0;
  double mean = 0.0;
  double median = 0.0;
  double std_dev = 0.0;  ///< population standard deviation
  double min = 0.0;
  double max = 0.0;
};
ErrorStats compute_stats(std::span<const double> errors);

/// Cumulative path length along the positions [m]: out[0] = 0, out[i] = sum |p_k - p_{k-1}|.
std::vector<double> cumulative_distances(std::span<const StampedPose> poses);

/// Path length at or above which the KITTI lengths {100, 200, ..., 800} m are used [m].
inline constexpr double kKittiLengthsMinPath_m = 1000.0;
/// Number of segment lengths in the set (KITTI uses 8).
inline constexpr std::size_t kNumSegmentLengths = 8;

/// Segment lengths for the relative error [m]: KITTI's {100, ..., 800} when the path is at least
/// kKittiLengthsMinPath_m, otherwise {1, ..., 8} * u with u the largest of {1, 2, 2.5, 5} * 10^k
/// not above path / 16, so the longest segment is at most half the path. Empty for a zero-length
/// path.
std::vector<double> select_segment_lengths(double path_length_m);

struct RpeOptions {
  /// Segment lengths [m]; empty: select_segment_lengths() of the ground truth's path length.
  std::vector<double> segment_lengths_m;
  /// Start a segment at every step_frames-th pose (the KITTI devkit uses 10).
  std::size_t step_frames = 10;
};

/// Relative error of one segment length, averaged over its segments.
struct SegmentLengthError {
  double length_m = 0.0;
  std::size_t num_segments = 0;
  double trans_pct = 0.0;      ///< mean |t(E)| / L * 100 [%] (NaN without segments)
  double rot_deg_per_m = 0.0;  ///< mean angle(E) / L [deg/m] (NaN without segments)
};

/// KITTI odometry benchmark relative error (Geiger et al., CVPR 2012, and its devkit
/// evaluate_odometry.cpp): for each start frame i (every step_frames) and length L, j is the first
/// frame with gt path distance d(j) >= d(i) + L and E = (T_gt_i^-1 T_gt_j)^-1 (T_est_i^-1 T_est_j);
/// the figures are |t(E)| / L and angle(E) / L averaged over all segments of all lengths.
struct RelativeError {
  std::vector<double> lengths_m;  ///< the segment lengths used
  bool kitti_lengths = false;     ///< true when lengths_m is the KITTI set {100, ..., 800}
  std::vector<SegmentLengthError> per_length;
  std::size_t num_segments = 0;
  double trans_pct = 0.0;      ///< [%], NaN without segments
  double rot_deg_per_m = 0.0;  ///< [deg/m], NaN without segments
};

/// Relative error of `est` against `gt`, two pose sequences of equal length with gt[i] and est[i]
/// at the same time (the output of associate()). Relative poses do not depend on a rigid
/// alignment, but they do on a scale: pass the scaled estimate when aligning with scale.
RelativeError relative_error(std::span<const StampedPose> gt, std::span<const StampedPose> est,
                             const RpeOptions& options = {});

struct EvaluationOptions {
  double max_dt_s = kDefaultMaxDt_s;  ///< association tolerance [s], see associate()
  bool align_scale = false;           ///< Sim(3) instead of SE(3) alignment (monocular estimates)
  RpeOptions rpe;
  /// Use this alignment instead of fitting one: e.g. the one fitted on the run that made a prior
  /// map, so that a run localised on that map is judged in the map's frame (issue 17).
  std::optional<Alignment> fixed_alignment;
};

/// Every figure of one evaluation.
struct EvaluationResult {
  std::size_t num_gt = 0;
  std::size_t num_est = 0;
  std::size_t matched = 0;
  std::size_t num_outside = 0;       ///< estimate poses outside the gt time span (see Association)
  std::size_t num_in_gap = 0;        ///< estimate poses farther than max_dt from every gt sample
  double duration_s = 0.0;           ///< from the first to the last matched pose [s]
  double path_length_m = 0.0;        ///< ground-truth path over the matched poses [m]
  Alignment alignment;               ///< estimate -> ground truth, fitted on all matched positions
  ErrorStats ate_m;                  ///< translation errors after alignment [m]
  std::vector<double> ate_errors_m;  ///< per matched pose [m]
  std::vector<double> times_s;       ///< per matched pose, seconds since the first one
  double final_drift_m = 0.0;        ///< translation error of the last pose after alignment [m]
  double final_drift_pct = 0.0;      ///< final_drift_m / path_length_m * 100 [%]
  /// End-point error with the estimate anchored at the first pose only (no fit): the estimate is
  /// moved by T_gt_0 * T_est_0^-1 and compared at the last pose [m].
  double start_aligned_end_drift_m = 0.0;
  RelativeError rpe;
  std::vector<StampedPose> gt_matched;   ///< gt at the matched stamps
  std::vector<StampedPose> est_aligned;  ///< matched estimate, alignment applied
};

/// associate() -> umeyama() on the positions -> ATE, drift, relative_error(). Error when fewer
/// than 3 poses match (the message gives both time spans) or the alignment fails.
std::expected<EvaluationResult, std::string> evaluate(std::span<const StampedPose> gt,
                                                      std::span<const StampedPose> est,
                                                      const EvaluationOptions& options = {});

}  // namespace liod::eval
