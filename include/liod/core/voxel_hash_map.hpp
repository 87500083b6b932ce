#pragma once
/// @file voxel_hash_map.hpp
/// A voxel-hash map of the iVox kind (Bai et al., "Faster-LIO: Lightweight Tightly Coupled Lidar-
/// Inertial Odometry Using Parallel Sparse Incremental Voxels", RA-L 2022, cited as [ivox]): the
/// points live in a hash map of cubic voxels, each holding a small array of points; a k-NN query
/// searches the query's voxel and a fixed pattern of neighbour voxels ([ivox] Sec. III-B,
/// NEARBY6/18/26 with the centre: 7, 19 or 27 voxels); an optional LRU cap on the number of
/// voxels forgets the voxels least recently inserted into ([ivox] Sec. III-A).
///
/// Written for the side-by-side comparison with liod::IkdTree (issue 16): the same point type,
/// the same k-NN contract and the same downsampled insert (FAST-LIO2's on-tree downsampling, one
/// point per downsample box, the one nearest the box centre), so that the two maps can be swapped
/// in a benchmark like for like.
///
/// The k-NN is approximate: a point outside the voxel pattern is never returned even when it is
/// nearer than a returned one. What is guaranteed: with the 27-voxel pattern every point within
/// voxel_side() of the query (per axis, hence also in Euclidean distance) is seen, so the result
/// is exact whenever the k-th neighbour found lies within voxel_side() (or fewer than k points lie
/// within voxel_side() and max_dist_m <= voxel_side()). The 7- and 19-voxel patterns guarantee
/// only the query's own voxel.
///
/// Points are 3-D floats in the caller's map frame (the odometry's world frame) [m].
///
/// Thread-safety: not safe for concurrent writes. The const methods (knn, size, flatten, stats)
/// may run concurrently with each other (the odometry's parallel residual chunks), never with a
/// write; knn does not update the LRU order for that reason (only inserts do, as in [ivox]).
///
/// Memory: every voxel owns a fixed slot of max_points_per_voxel() points in a pool of chunks
/// (256 voxel slots each), taken when the voxel is created and recycled through a free list when it
/// empties; the voxel records and the open-addressing hash table (linear probing, load <= 1/2)
/// grow by doubling. In steady state (the map no larger than it has been) no call allocates.

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include "liod/core/ikd_tree.hpp"  // Aabb3f

namespace liod {

/// Which voxels around the query's voxel a k-NN query searches ([ivox] Sec. III-B).
enum class VoxelNeighborhood : std::uint8_t {
  kFaces7 = 7,    ///< the voxel and its 6 face neighbours (Faster-LIO NEARBY6)
  kEdges19 = 19,  ///< ... and the 12 edge neighbours (NEARBY18, Faster-LIO's default)
  kCube27 = 27,   ///< the whole 3x3x3 block (NEARBY26)
};

/// Tuning of a VoxelHashMap.
struct VoxelHashMapConfig {
  /// Side of the downsampling box of add_points(..., downsample = true) [m]: FAST-LIO2's
  /// filter_size_map, as IkdTreeConfig::downsample_side_m. Must be finite and > 0.
  float downsample_side_m = 0.5F;
  /// Side of a hash voxel [m]. Must be a whole multiple m >= 1 of downsample_side_m (within
  /// 1e-4 relative), so that every downsample box lies in exactly one voxel; the voxel of a point
  /// is the box index floor(p / downsample_side_m) divided by m, rounded down (the map uses
  /// m * downsample_side_m as the exact side). m <= 6.
  float voxel_side_m = 0.5F;
  /// Most points one voxel holds (its slot in the pool). 0: m^3, the most a downsampled voxel
  /// can hold, so that downsampled inserts never drop a point. An insert that would need a new
  /// place in a full voxel is dropped (counted in VoxelHashMapStats::dropped_full). <= 255.
  std::size_t max_points_per_voxel = 0;
  /// Voxels searched by knn().
  VoxelNeighborhood neighborhood = VoxelNeighborhood::kEdges19;
  /// Most voxels kept; creating one more evicts the voxel least recently inserted into, with its
  /// points (counted in evicted_voxels / evicted_points). 0: no cap (no LRU bookkeeping).
  /// <= 2^30.
  std::size_t capacity_voxels = 0;
};

/// Counters of a VoxelHashMap; O(1).
struct VoxelHashMapStats {
  std::size_t points = 0;           ///< points held (= size())
  std::size_t voxels = 0;           ///< voxels holding at least one point
  std::size_t slot_points = 0;      ///< point places in the pool (voxel slots ever created)
  std::size_t table_slots = 0;      ///< hash table slots
  std::size_t dropped_full = 0;     ///< inserts dropped because their voxel was full
  std::size_t dropped_invalid = 0;  ///< non-finite or out-of-range inserts skipped
  std::size_t evicted_voxels = 0;   ///< voxels forgotten by the LRU cap
  std::size_t evicted_points = 0;   ///< their points
  std::size_t memory_bytes = 0;     ///< as memory_bytes()
};

/// Hash map of voxels holding point arrays; see the file comment.
class VoxelHashMap {
 public:
  using Point = Eigen::Vector3f;  ///< [m]

  /// Checks a configuration; the message names the bad field and its value.
  static std::expected<void, std::string> validate(const VoxelHashMapConfig& config);
  /// A map with the given configuration, or the validation error.
  static std::expected<VoxelHashMap, std::string> create(const VoxelHashMapConfig& config);

  /// A map with the default configuration.
  VoxelHashMap();

  /// Replaces the whole content by `points`, inserted as add_points(points, false).
  void build(std::span<const Point> points);

  /// Inserts points, one after the other. With downsample = false each finite point goes into
  /// its voxel (dropped when the voxel is full). With downsample = true, exactly the rule of
  /// IkdTree::add_points(..., true): of the points already in p's downsample box (index
  /// floor(p / downsample_side_m) per axis, in double) and p, only the one nearest the box centre
  /// stays (distance in double; ties go to an existing point, the lexicographically smallest
  /// (x, y, z) among equals). Non-finite points and points whose box index exceeds 2^30 in
  /// magnitude are skipped. Every insert into a voxel makes it the most recently used. Returns
  /// the number of input points added.
  std::size_t add_points(std::span<const Point> points, bool downsample);

  /// Deletes every point inside the closed box; voxels left empty are freed. Returns the count.
  std::size_t delete_box(const Aabb3f& box);
  /// Deletes every point exactly equal to one of `points`. Returns the number deleted.
  std::size_t delete_points(std::span<const Point> points);
  /// Fills `out` (cleared first) with every point inside the closed box (IkdTree::box_search's
  /// contract); returns the count. Order unspecified.
  std::size_t box_search(const Aabb3f& box, std::vector<Point>& out) const;

  /// The up to k points nearest to `query` among those in the configured voxel pattern around
  /// the query's voxel, with squared distance <= max_dist_m^2, sorted by increasing distance.
  /// out_sq_dists[i] is the squared distance [m^2] of out_points[i], in float as
  /// (dx*dx + dy*dy) + dz*dz (as IkdTree::knn). Both vectors are resized to the returned count.
  /// Among points at exactly equal distance which ones are returned is unspecified.
  std::size_t knn(const Point& query, std::size_t k, float max_dist_m,
                  std::vector<Point>& out_points, std::vector<float>& out_sq_dists) const;

  /// Radius within which knn() sees every point [m]: voxel_side() for kCube27, 0 otherwise.
  float guaranteed_radius() const;
  /// The exact voxel side m * downsample_side_m [m].
  float voxel_side() const;
  /// Points per voxel slot (the resolved max_points_per_voxel).
  std::size_t max_points_per_voxel() const;

  /// Points held.
  std::size_t size() const;
  /// Voxels holding points.
  std::size_t voxel_count() const;
  /// Fills `out` (cleared first) with all points (order unspecified).
  void flatten(std::vector<Point>& out) const;
  /// Bytes held by the map's arrays (capacities: pool, voxel records, hash table, free list); the
  /// heap's per-allocation overhead (a handful of allocations) is not counted.
  std::size_t memory_bytes() const;
  VoxelHashMapStats stats() const;
  const VoxelHashMapConfig& config() const;

  /// Verifies the structure: every voxel in the table once, at its key, with its points inside
  /// it and at most one point per downsample box when `downsampled`; counts, free list and LRU
  /// list consistent. O(n); meant for tests. The error names the first violated invariant.
  std::expected<void, std::string> check_invariants(bool downsampled) const;

 private:
  using Key = std::array<std::int32_t, 3>;
  static constexpr std::uint32_t kNone = 0xFFFFFFFFU;

  struct Voxel {
    Key key{};
    std::uint32_t count = kNone;  ///< points in the slot; kNone: the record is free
    std::uint32_t lru_prev = kNone;
    std::uint32_t lru_next = kNone;
  };
  struct TableSlot {
    Key key{};
    std::uint32_t voxel = kNone;  ///< kNone: empty slot
  };

  explicit VoxelHashMap(const VoxelHashMapConfig& config);

  /// Calls fn(voxel record) for every live voxel the box may touch.
  template <typename Fn>
  void for_each_voxel_in_box(const Aabb3f& box, Fn&& fn) const;
  bool box_index(const Point& p, Key& box) const;
  Key voxel_of_box(const Key& box) const;
  static std::size_t hash(const Key& key);
  std::uint32_t find(const Key& key) const;
  void table_insert(const Key& key, std::uint32_t voxel);
  void table_erase(const Key& key);
  void grow_table();
  std::uint32_t create_voxel(const Key& key);
  void free_voxel(std::uint32_t v);
  void lru_unlink(std::uint32_t v);
  void lru_push_front(std::uint32_t v);
  void touch(std::uint32_t v);
  void remove_point(std::uint32_t v, std::uint32_t i);
  /// Removes voxel v's points for which doomed(point) holds; frees the voxel when it empties.
  template <typename Pred>
  void remove_if(std::uint32_t v, Pred&& doomed);
  bool insert_plain(const Point& p, const Key& vkey);
  bool insert_downsampled(const Point& p, const Key& box, const Key& vkey);
  static constexpr std::uint32_t kChunkShift = 8;  ///< 256 voxel slots per pool chunk
  Point* slot(std::uint32_t v) {
    return pool_[v >> kChunkShift].data() + static_cast<std::size_t>(v & kChunkMask) * cap_;
  }
  const Point* slot(std::uint32_t v) const {
    return pool_[v >> kChunkShift].data() + static_cast<std::size_t>(v & kChunkMask) * cap_;
  }
  static constexpr std::uint32_t kChunkMask = (1U << kChunkShift) - 1U;

  VoxelHashMapConfig cfg_;
  int boxes_per_side_ = 1;  ///< m
  double box_side_ = 0.5;   ///< downsample side, as double for the box index
  float side_ = 0.5F;       ///< voxel side m * downsample side
  std::uint32_t cap_ = 1;   ///< points per voxel slot
  std::vector<Key> offsets_;
  std::vector<Voxel> voxels_;
  std::vector<std::vector<Point>> pool_;  ///< chunks of 256 voxel slots
  std::vector<TableSlot> table_;
  std::vector<std::uint32_t> free_;
  std::size_t table_used_ = 0;
  std::size_t points_ = 0;
  std::size_t live_voxels_ = 0;
  std::uint32_t lru_head_ = kNone;
  std::uint32_t lru_tail_ = kNone;
  std::size_t dropped_full_ = 0;
  std::size_t dropped_invalid_ = 0;
  std::size_t evicted_voxels_ = 0;
  std::size_t evicted_points_ = 0;
};

}  // namespace liod
