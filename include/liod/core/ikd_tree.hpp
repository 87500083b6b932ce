#pragma once
/// @file ikd_tree.hpp
/// An incremental k-d tree map (ikd-Tree) after Cai, Xu, Zhang, "ikd-Tree: An Incremental K-D Tree
/// for Robotic Applications", arXiv 2102.10808 (cited below as [ikd]), the map structure of a
/// FAST-LIO2-class odometry (Xu et al., arXiv 2107.06829, Sec. V).
///
/// Points are 3-D floats in whatever frame the caller keeps its map in (the odometry's world
/// frame), in metres. The tree stores points only, no payload.
///
/// Thread-safety: an IkdTree is not safe for concurrent calls. All public methods (writes and
/// queries) must come from one thread at a time (the estimator's). The tree owns no thread: when
/// IkdTreeConfig::background_rebuild is on, it posts the rebuilds of large unbalanced subtrees
/// ([ikd] Sec. III-C, "parallel rebuild") to the background lane of the Executor it was created
/// with (liod/types/executor.hpp; one job at a time). The job never touches the live tree: it
/// only orders a snapshot of the subtree's points into the layout of a balanced tree (the
/// expensive median splits). The swap happens on the caller's thread inside the next write call
/// or sync_rebuild(): the ordered points are linked into the old subtree's nodes (the
/// node list collected when the rebuild started, with the nodes that joined or left the subtree
/// meanwhile applied, in address order; O(n), no tree walk) and the operations logged meanwhile
/// are replayed, so a rebuild never holds a second copy of the subtree's nodes. With
/// background_rebuild off the tree is fully single-threaded and deterministic; with
/// IkdTreeConfig::swap_only_on_sync the swap waits for sync_rebuild(), so a caller that syncs at
/// fixed points is deterministic too, and gets the same tree on any executor (an InlineExecutor
/// runs the job when it is posted, a runtime::ThreadExecutor on its lane thread).

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <limits>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "liod/types/executor.hpp"

namespace liod {

/// Closed axis-aligned box: p is inside when min <= p <= max on every axis [m].
/// A box with min > max on some axis is empty.
struct Aabb3f {
  Eigen::Vector3f min = Eigen::Vector3f::Zero();  ///< lower corner [m]
  Eigen::Vector3f max = Eigen::Vector3f::Zero();  ///< upper corner [m]

  bool contains(const Eigen::Vector3f& p) const {
    return p.x() >= min.x() && p.x() <= max.x() && p.y() >= min.y() && p.y() <= max.y() &&
           p.z() >= min.z() && p.z() <= max.z();
  }
};

/// Tuning of an IkdTree; defaults follow [ikd] Sec. V and FAST-LIO2.
struct IkdTreeConfig {
  /// Side of the downsampling voxel (cube) used by add_points(..., downsample = true) [m];
  /// the FAST-LIO2 map resolution. Must be finite and > 0.
  float downsample_side_m = 0.5F;
  /// Size-balance criterion alpha_bal ([ikd] Eq. 1): a subtree T is unbalanced when one child
  /// holds more than alpha_bal * (|T| - 1) nodes and more than a median split would give
  /// (|T| / 2, rounded down). Must lie in [0.5, 1).
  float alpha_bal = 0.6F;
  /// Deletion criterion alpha_del ([ikd] Eq. 2): a subtree is rebuilt when more than
  /// alpha_del * |T| of its nodes are deleted. Must lie in (0, 1).
  float alpha_del = 0.5F;
  /// Subtrees with fewer nodes than this are never checked against the criteria (tiny subtrees
  /// are cheap to search however they look). Must be >= 3.
  std::size_t min_check_size = 10;
  /// N_max of [ikd]: subtrees of at least this many nodes are rebuilt in the background (when
  /// background_rebuild is on); smaller ones are rebuilt in place. Must be >= 1.
  std::size_t background_rebuild_min_size = 1500;
  /// Nodes the pool reserves when the tree is created (its first chunk). The memory is left
  /// untouched until nodes are used, so a generous bound costs address space (64 bytes a node),
  /// not resident memory; a tree that outgrows it adds chunks of 8192 nodes, one allocation each.
  /// 0: no reservation. Must be <= 2^28.
  std::size_t reserve_nodes = 0;
  /// Rebuild large subtrees as jobs on the executor's background lane (a second thread with a
  /// runtime::ThreadExecutor). Off: everything runs on the caller's thread and results (tree
  /// shape included) are deterministic.
  bool background_rebuild = true;
  /// With background_rebuild: a finished rebuild is swapped in only by sync_rebuild(), not by
  /// whichever write call follows the job finishing (which depends on timing). A caller that
  /// calls sync_rebuild() at fixed points of its work gets results independent of thread timing
  /// (deterministic) while the rebuilds still run in parallel between those points.
  bool swap_only_on_sync = false;
};

/// Memory and maintenance counters of an IkdTree.
struct IkdTreeStats {
  std::size_t tree_nodes = 0;      ///< nodes in the tree, deleted ones included (= size())
  std::size_t valid_points = 0;    ///< points not deleted (= valid_size())
  std::size_t deleted_points = 0;  ///< lazily deleted nodes still in the tree
  std::size_t pool_nodes = 0;      ///< nodes allocated by the pool (in use or free)
  std::size_t free_nodes = 0;      ///< pool nodes on the free list
  /// Pool nodes ever handed out since the last build(): the pool's high-water mark, i.e. the
  /// nodes whose memory has been touched (resident). Equals the largest tree_nodes so far.
  std::size_t touched_nodes = 0;
  std::size_t pool_bytes = 0;           ///< bytes held by the node pool
  std::size_t rebuilds_in_place = 0;    ///< subtree rebuilds done on the caller's thread
  std::size_t rebuilds_background = 0;  ///< subtree rebuilds done as background jobs
  std::size_t replayed_ops = 0;         ///< logged operations replayed onto rebuilt subtrees
  bool rebuild_in_progress = false;     ///< a background rebuild is pending or running
};

/// Result of an earlier knn() on the same tree, per point of a batch to insert (see
/// IkdTree::add_points_downsampled). All spans are indexed like the batch; neighbors holds k
/// slots per point of which counts[i] are filled, nearest first, exactly as knn() returned them.
struct KnnHints {
  std::span<const Eigen::Vector3f> queries;  ///< where point i's query was made [m]
  std::span<const Eigen::Vector3f> neighbors;
  std::span<const std::uint8_t> counts;
  std::size_t k = 0;        ///< the queries' k (slots per point)
  float max_dist_m = 0.0F;  ///< the queries' distance limit [m]
  /// IkdTree::version() when the queries were made; hints of another version are ignored.
  std::uint64_t tree_version = 0;
};

/// Incremental k-d tree of 3-D points with lazy deletion, on-tree downsampling and partial
/// rebuilds ([ikd] Alg. 1-4). See the file comment for thread-safety.
///
/// Every node holds one point and the bounding box of the valid points of its subtree; all
/// searches prune with these boxes. Nodes come from a pool with an intrusive free list: in steady
/// state no call allocates per point, and none at all while the tree stays within
/// IkdTreeConfig::reserve_nodes nodes and its scratch buffers have reached their high-water marks.
class IkdTree {
 public:
  using Point = Eigen::Vector3f;  ///< [m]

  /// Checks a configuration; the message names the bad field and its value.
  static std::expected<void, std::string> validate(const IkdTreeConfig& config);
  /// A tree with the given configuration, or the validation error. Background rebuilds run on
  /// `executor`'s lane; it must outlive the tree (and whatever the tree is moved into).
  static std::expected<IkdTree, std::string> create(const IkdTreeConfig& config,
                                                    Executor& executor = inline_executor());

  /// A tree with the default configuration on the inline executor.
  IkdTree();
  /// Waits for a background job still running on the executor (it refers to the tree).
  ~IkdTree();
  IkdTree(IkdTree&& other) noexcept;
  IkdTree& operator=(IkdTree&& other) noexcept;
  IkdTree(const IkdTree&) = delete;
  IkdTree& operator=(const IkdTree&) = delete;
  // A moved-from IkdTree may only be destroyed or assigned to.

  /// Replaces the whole content by a balanced tree of `points` (median split on the axis of
  /// largest spread, [ikd] Alg. 1 "Build"). Non-finite points are skipped.
  void build(std::span<const Point> points);

  /// Inserts points ([ikd] Alg. 2). With downsample = false every finite point is added. With
  /// downsample = true each point p is inserted as in [ikd] Sec. III-B: the voxel of side
  /// downsample_side_m containing p (index floor(p / side) per axis, computed in double) is
  /// searched; of its valid points and p, only the one nearest to the voxel centre stays (ties
  /// go to an existing point, the lexicographically smallest (x, y, z) among equals).
  /// Non-finite points are skipped. Returns the number of input points added to the tree.
  std::size_t add_points(std::span<const Point> points, bool downsample);

  /// add_points(points, true), with the voxel search saved where earlier k-NN results decide it
  /// (FAST-LIO2's map incremental step): for point p (voxel V, centre c) whose hint holds a
  /// neighbour in V nearer c (ties as above), p is not added; when the hint proves V held no
  /// point (its k-th neighbour, or its distance limit if fewer were found, lies beyond the
  /// farthest corner of V as seen from the query) p is inserted without a search; when the hint
  /// holds exactly one neighbour in V and p is nearer the centre, that point is deleted exactly
  /// and p inserted without a voxel search (in both cases the batch's own points of such a voxel
  /// are first reduced to the one nearest the centre, the earliest of equals); every other point
  /// takes the full path. The map ends up exactly as add_points(points, true) leaves it
  /// (one point per voxel, the one nearest its centre), provided the tree was only ever filled
  /// by downsampled inserts. Hints whose tree_version differs from version(), or whose spans do
  /// not match points, are ignored (full path for every point). Returns the points added.
  std::size_t add_points_downsampled(std::span<const Point> points, const KnnHints& hints);
  /// Grows add_points_downsampled's scratch buffers for a batch of `points` points now (to their
  /// usual high-water mark), so that the first insert after a while without inserts (a robot at
  /// rest) does not allocate. Allocates only when the buffers are smaller.
  void reserve_insert_scratch(std::size_t points);

  /// Changes whenever the set of valid points changes (insert, delete, build); rebuilds keep it.
  std::uint64_t version() const;

  /// Lazily deletes every valid point inside the closed box ([ikd] Alg. 3, box-wise delete).
  /// Returns the number of points deleted.
  std::size_t delete_box(const Aabb3f& box);

  /// Deletes every valid point exactly equal to one of `points` (point-wise delete). Returns the
  /// number of points deleted.
  std::size_t delete_points(std::span<const Point> points);

  /// The up to k valid points nearest to `query` whose distance is <= max_dist_m, sorted by
  /// increasing distance ([ikd] Sec. IV, k-NN with range limit). out_sq_dists[i] is the squared
  /// distance [m^2] of out_points[i], computed in float as (dx*dx + dy*dy) + dz*dz. Both vectors
  /// are resized to the returned count. Among points at exactly equal distance which ones are
  /// returned is unspecified.
  std::size_t knn(const Point& query, std::size_t k, float max_dist_m,
                  std::vector<Point>& out_points, std::vector<float>& out_sq_dists) const;

  /// Fills `out` (cleared first) with every valid point inside the closed box; returns the count.
  /// Order unspecified.
  std::size_t box_search(const Aabb3f& box, std::vector<Point>& out) const;

  /// Fills `out` (cleared first) with every valid point whose squared distance to `center` is
  /// <= radius_m * radius_m (same float formula as knn); returns the count. Order unspecified.
  std::size_t radius_search(const Point& center, float radius_m, std::vector<Point>& out) const;

  /// Nodes in the tree, lazily deleted ones included.
  std::size_t size() const;
  /// Valid (not deleted) points in the tree.
  std::size_t valid_size() const;
  /// Fills `out` (cleared first) with all valid points (order unspecified).
  void flatten(std::vector<Point>& out) const;
  /// Memory and maintenance counters; O(1).
  IkdTreeStats stats() const;
  const IkdTreeConfig& config() const;

  /// Blocks until a pending background rebuild (if any) has finished, then swaps it in.
  /// Releases a hold set by hold_background_rebuilds_for_testing().
  void sync_rebuild();
  /// Test hook: while held, a background rebuild that starts is not posted to the executor (it
  /// is posted on release or by sync_rebuild()), so a test can run operations against a rebuild
  /// in flight deterministically (they are logged and replayed), on any executor.
  void hold_background_rebuilds_for_testing(bool hold);
  /// True while a background rebuild is pending (not yet swapped in).
  bool rebuild_in_progress() const;

  /// Verifies the structure: subtree sizes and deleted counts, lazy labels, bounding boxes equal
  /// to the boxes of the valid points, the split order and the pool's node count. O(n log n);
  /// meant for tests. The error names the first violated invariant.
  std::expected<void, std::string> check_invariants() const;

  /// Largest depth of the tree (root = 1, empty = 0). O(n); meant for tests and benchmarks.
  std::size_t max_depth() const;
  /// Nodes (of at least min_check_size nodes) that violate the alpha_bal criterion. O(n); for
  /// tests. Zero right after build() and after insert-only use without background rebuilds.
  std::size_t unbalanced_nodes() const;

 private:
  struct Impl;
  IkdTree(const IkdTreeConfig& config, Executor& executor);
  std::unique_ptr<Impl> impl_;
};

}  // namespace liod
