#pragma once
/// @file bucket_kd_tree.hpp
/// An incremental k-d tree whose leaves hold buckets of points (issue 16): the third map
/// structure beside the one-point-per-node ikd-Tree (ikd_tree.hpp) and the voxel-hash map
/// (voxel_hash_map.hpp), with the ikd-Tree's exact k-NN and its on-tree downsampling.
///
/// Inner nodes hold a split (axis, value: a guide for inserts) and the bounding box of their
/// subtree's points; leaves hold up to leaf_size points in one contiguous structure-of-arrays
/// bucket (x[], y[], z[]), so that a leaf scan is a short vectorisable loop over adjacent floats
/// instead of a chain of dependent node loads. Every box is tight (the box of the points below it)
/// after every call: inserts grow the boxes on their path, deletes shrink them on the way back up.
/// A full leaf is split at the median of its axis of largest extent; deletes remove points from
/// the bucket at once (no lazy tombstones), and a subtree that falls to half a leaf or less is
/// collapsed into one leaf; a subtree with one child holding more than alpha_bal of its points is
/// rebuilt in place (the topmost such on an insert's path; deletes make no path longer and check
/// nothing). Single-threaded and deterministic: no background rebuilds.
///
/// Points are 3-D floats in the caller's map frame (the odometry's world frame) [m].
///
/// Thread-safety: not safe for concurrent writes. The const methods may run concurrently with
/// each other (the odometry's parallel residual chunks), never with a write.
///
/// Memory: nodes and buckets come from two vectors with free lists; in steady state (the map no
/// larger than it has been) no call allocates, apart from the scratch buffers of rebuilds and
/// downsampled inserts reaching their high-water marks.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include "liod/core/ikd_tree.hpp"  // Aabb3f, KnnHints
#include "liod/core/map_voxel.hpp"

namespace liod {

/// Tuning of a BucketKdTree.
struct BucketKdTreeConfig {
  /// Side of the downsampling voxel of add_points(..., downsample = true) [m]; as
  /// IkdTreeConfig::downsample_side_m. Must be finite and > 0.
  float downsample_side_m = 0.5F;
  /// Most points a leaf holds. Must lie in [4, 64]. 16: on the 10 s OS1-64 street,
  /// tools/callgrind-scan counts 50.3 M instructions per updated scan at 16, 51.1 M at 8 and
  /// 50.6 M at 32, and BM_SimKnn5 / BM_SimInsert run a little faster at 16 than at 32.
  std::size_t leaf_size = 16;
  /// A subtree of at least 4 * leaf_size points is rebuilt when one child holds more than
  /// alpha_bal of its points. Must lie in (0.5, 1).
  float alpha_bal = 0.7F;
};

/// Counters of a BucketKdTree; O(1) except depth (O(nodes)).
struct BucketKdTreeStats {
  std::size_t points = 0;          ///< points held (= size())
  std::size_t leaves = 0;          ///< leaves in the tree
  std::size_t inner_nodes = 0;     ///< inner nodes in the tree
  std::size_t pool_nodes = 0;      ///< node records allocated (in use or free)
  std::size_t pool_buckets = 0;    ///< buckets allocated (in use or free)
  std::size_t rebuilds = 0;        ///< subtree rebuilds by the balance criterion
  std::size_t rebuilt_points = 0;  ///< points those rebuilds re-sorted
  std::size_t memory_bytes = 0;    ///< as memory_bytes()
};

/// Incremental k-d tree with leaf buckets; see the file comment.
class BucketKdTree {
 public:
  using Point = Eigen::Vector3f;  ///< [m]

  /// Checks a configuration; the message names the bad field and its value.
  static std::expected<void, std::string> validate(const BucketKdTreeConfig& config);
  /// A tree with the given configuration, or the validation error.
  static std::expected<BucketKdTree, std::string> create(const BucketKdTreeConfig& config);

  /// An empty tree with the default configuration.
  BucketKdTree();

  /// Replaces the whole content by a balanced tree of `points` (median splits on the axis of
  /// largest extent). Non-finite points are skipped.
  void build(std::span<const Point> points);

  /// Inserts points. With downsample = false every finite point is added. With downsample = true
  /// exactly IkdTree::add_points(..., true)'s rule: of the points in p's voxel (index
  /// floor(p / downsample_side_m) per axis, in double) and p, only the one nearest the voxel centre
  /// stays (distance in double; ties go to an existing point, the lexicographically smallest
  /// (x, y, z) among equals). Non-finite points are skipped. Returns the input points added.
  std::size_t add_points(std::span<const Point> points, bool downsample);
  /// add_points(points, true) with the voxel searches that earlier k-NN results decide saved:
  /// IkdTree::add_points_downsampled's rule and contract (map_voxel::plan_hinted_insert), hints
  /// of another version() ignored. A voxel's single point that the new one beats is overwritten
  /// in place (the ikd-Tree deletes it and inserts).
  std::size_t add_points_downsampled(std::span<const Point> points, const KnnHints& hints);
  /// Changes whenever the set of points changes (insert, delete, build).
  std::uint64_t version() const { return version_; }

  /// Deletes every point inside the closed box. Returns the number deleted.
  std::size_t delete_box(const Aabb3f& box);
  /// Deletes every point exactly equal to one of `points`. Returns the number deleted.
  std::size_t delete_points(std::span<const Point> points);

  /// IkdTree::knn's contract: the up to k points nearest to `query` with distance <= max_dist_m,
  /// sorted by increasing distance, exact; out_sq_dists[i] in float as (dx*dx + dy*dy) + dz*dz.
  /// Both vectors are resized to the returned count. Among points at exactly equal distance which
  /// ones are returned is unspecified.
  std::size_t knn(const Point& query, std::size_t k, float max_dist_m,
                  std::vector<Point>& out_points, std::vector<float>& out_sq_dists) const;
  /// Fills `out` (cleared first) with every point inside the closed box; returns the count.
  std::size_t box_search(const Aabb3f& box, std::vector<Point>& out) const;

  /// Points held (nothing is stored deleted: = valid_size()).
  std::size_t size() const;
  std::size_t valid_size() const { return size(); }
  /// Fills `out` (cleared first) with all points (order unspecified).
  void flatten(std::vector<Point>& out) const;
  /// Bytes held by the node and bucket arrays and the free lists (capacities).
  std::size_t memory_bytes() const;
  BucketKdTreeStats stats() const;
  const BucketKdTreeConfig& config() const { return cfg_; }

  /// Largest depth (root = 1, empty = 0). O(nodes).
  std::size_t max_depth() const;
  /// Verifies the structure: counts, tight boxes (every point inside its ancestors' boxes, every
  /// box the box of its points), leaf fill, children present, node and bucket accounting. O(n);
  /// meant for tests. The error names the first violated invariant.
  std::expected<void, std::string> check_invariants() const;

 private:
  static constexpr std::uint32_t kNone = 0xFFFFFFFFU;

  /// An inner node (left != kNone) or a leaf (left == kNone, its bucket in `right`).
  struct Node {
    float lo[3];  ///< box of the subtree's points [m]
    float hi[3];
    std::uint32_t left;
    std::uint32_t right;  ///< inner: right child; leaf: bucket index
    std::uint32_t count;  ///< points in the subtree
    float split;          ///< inner: left points <= split <= right points at split time
    std::uint8_t axis;
  };
  struct KnnState;

  explicit BucketKdTree(const BucketKdTreeConfig& config);

  bool is_leaf(std::uint32_t n) const { return nodes_[n].left == kNone; }
  float* bucket(std::uint32_t b) { return coords_.data() + static_cast<std::size_t>(b) * stride_; }
  const float* bucket(std::uint32_t b) const {
    return coords_.data() + static_cast<std::size_t>(b) * stride_;
  }
  std::uint32_t new_node();
  std::uint32_t new_bucket();
  void free_subtree(std::uint32_t n);  ///< returns n's descendants, buckets and n itself
  void make_leaf(std::uint32_t n, const Point* b, const Point* e);
  void build_into(std::uint32_t n, Point* b, Point* e, bool force_split = false);
  void leaf_box(std::uint32_t n);
  void inner_box(std::uint32_t n);
  void gather(std::uint32_t n, std::vector<Point>& out) const;
  void rebuild(std::uint32_t n);
  bool unbalanced(std::uint32_t n) const;
  void split_leaf(std::uint32_t n);
  void insert_rec(std::uint32_t n, const Point& p);
  void insert(const Point& p);
  template <class Pred>
  std::size_t delete_rec(std::uint32_t& slot, const Aabb3f& region, bool whole_ok,
                         const Pred& doomed);
  template <class Pred>
  std::size_t delete_where(const Aabb3f& region, bool whole_ok, const Pred& doomed);
  template <class Pred>
  void search_rec(std::uint32_t n, const Aabb3f& region, bool whole_ok, const Pred& pred,
                  std::vector<Point>& out) const;
  void knn_search(std::uint32_t start, float lb, KnnState& s) const;
  bool replace_rec(std::uint32_t n, const Point& old_p, const Point& new_p);
  bool downsample_insert(const Point& p);
  void finish_write();  ///< runs the rebuild an insert queued
  std::expected<std::size_t, std::string> check_rec(std::uint32_t n, std::size_t& nodes,
                                                    std::size_t& buckets) const;

  BucketKdTreeConfig cfg_;
  std::size_t leaf_ = 16;    ///< cfg_.leaf_size
  std::size_t stride_ = 48;  ///< floats per bucket: 3 * leaf_
  std::vector<Node> nodes_;
  std::vector<float> coords_;  ///< buckets of x[leaf_], y[leaf_], z[leaf_]
  std::vector<std::uint32_t> free_nodes_;
  std::vector<std::uint32_t> free_buckets_;
  std::uint32_t root_ = kNone;
  std::vector<std::uint32_t> pending_;  ///< the subtree to rebuild after the current insert
  std::vector<Point> scratch_;          ///< rebuild and split buffer
  std::vector<Point> voxel_buf_;        ///< downsampled insert's voxel content
  std::vector<map_voxel::HintedCandidate> plain_buf_;  ///< hinted insert's plan
  std::vector<std::size_t> full_buf_;
  std::uint64_t version_ = 0;
  std::size_t rebuilds_ = 0;
  std::size_t rebuilt_points_ = 0;
};

}  // namespace liod
