#pragma once
/// @file local_map.hpp
/// The odometry's map behind one interface: the incremental k-d tree (ikd_tree.hpp, the
/// default, FAST-LIO2's), the iVox-style voxel-hash map (voxel_hash_map.hpp) or the k-d tree
/// with leaf buckets (bucket_kd_tree.hpp), chosen by mapping.map_structure, so that they run on
/// the same estimator and are compared end to end (issue 16; bench_ikd_tree compares them on
/// their own).
///
/// The calls are the ones Odometry and the free-space carver make. What only the ikd-Tree has is
/// a no-op for the other two: their writes need no background rebuild (sync_rebuild), no scratch
/// warm-up (reserve_insert_scratch), and the voxel map needs no insert hints (the update's own
/// neighbour searches) to place a point.
///
/// Thread-safety as the structures': queries may run concurrently with each other (the update's
/// residual chunks), writes on one thread.

#include <cstdint>
#include <span>
#include <variant>
#include <vector>

#include "liod/core/bucket_kd_tree.hpp"
#include "liod/core/ikd_tree.hpp"
#include "liod/core/voxel_hash_map.hpp"

namespace liod {

class LocalMap {
 public:
  using Point = Eigen::Vector3f;

  LocalMap() = default;  ///< an empty default IkdTree
  explicit LocalMap(IkdTree tree) : map_(std::move(tree)) {}
  explicit LocalMap(VoxelHashMap map) : map_(std::move(map)) {}
  explicit LocalMap(BucketKdTree tree) : map_(std::move(tree)) {}

  bool is_voxel_hash() const { return std::holds_alternative<VoxelHashMap>(map_); }
  bool is_bucket_kd_tree() const { return std::holds_alternative<BucketKdTree>(map_); }

  /// The up to k points nearest to `query` within max_dist_m, nearest first (IkdTree::knn's
  /// contract, exact for both trees; the voxel map searches its neighbourhood pattern only, see
  /// voxel_hash_map.hpp).
  std::size_t knn(const Point& query, std::size_t k, float max_dist_m,
                  std::vector<Point>& out_points, std::vector<float>& out_sq_dists) const {
    return std::visit(
        [&](const auto& m) { return m.knn(query, k, max_dist_m, out_points, out_sq_dists); }, map_);
  }
  std::size_t box_search(const Aabb3f& box, std::vector<Point>& out) const {
    return std::visit([&](const auto& m) { return m.box_search(box, out); }, map_);
  }

  /// Replaces the content with `points` (not downsampled).
  void build(std::span<const Point> points);
  /// Adds points, downsampled to the map resolution when `downsample` (non-finite points are
  /// skipped); returns the points added.
  std::size_t add_points(std::span<const Point> points, bool downsample);
  /// The downsampled insert with the update's neighbour searches as hints (both trees); the
  /// voxel map places the points without them.
  std::size_t add_points_downsampled(std::span<const Point> points, const KnnHints& hints);
  std::size_t delete_box(const Aabb3f& box);
  std::size_t delete_points(std::span<const Point> points);
  /// The ikd-Tree: swaps a finished background rebuild in. The others: nothing.
  void sync_rebuild();
  /// The ikd-Tree: keeps its insert buffers at this size. The others: nothing.
  void reserve_insert_scratch(std::size_t points);

  /// Changes with every write (the trees' versions: hints of an older version are stale).
  std::uint64_t version() const;
  /// Points held (the ikd-Tree: not counting the deleted ones it still stores).
  std::size_t valid_size() const;
  /// Points stored (the ikd-Tree: deleted ones included until a rebuild drops them).
  std::size_t size() const;
  void flatten(std::vector<Point>& out) const;

 private:
  std::variant<IkdTree, VoxelHashMap, BucketKdTree> map_;
  std::uint64_t writes_ = 0;  ///< the voxel map's version
};

}  // namespace liod
