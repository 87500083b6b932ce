#include "liod/core/voxel_hash_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "liod/core/map_voxel.hpp"
#include "liod/core/sorted_top_k.hpp"

namespace liod {

namespace {

/// Box indices beyond this magnitude are rejected (keys are int32, voxel offsets add +-1).
constexpr double kMaxBoxIndex = 1073741824.0;  // 2^30
constexpr std::size_t kMaxBoxesPerSide = 6;
constexpr std::size_t kMaxPointsPerVoxel = 255;
constexpr std::size_t kMaxCapacityVoxels = std::size_t{1} << 30U;
constexpr std::size_t kMinTableSlots = 16;
/// Margin of the voxel pruning bound, as a fraction of the side: a point's voxel comes from a
/// double division, so it may sit a rounding error outside the voxel's float box.
constexpr float kPruneMargin = 1e-4F;

bool finite(const Eigen::Vector3f& p) {
  return p.allFinite();
}

float sq_dist(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const float dx = a.x() - b.x();
  const float dy = a.y() - b.y();
  const float dz = a.z() - b.z();
  return (dx * dx + dy * dy) + dz * dz;
}

/// Squared distance [m^2] in double from p to the centre of downsample box `box` of side `side`
/// (the exact maps' rule, map_voxel.hpp).
double box_centre_sq_dist(const Eigen::Vector3f& p, const std::array<std::int32_t, 3>& box,
                          double side) {
  return map_voxel::centre_sq_dist(p.data(), map_voxel::Key{box[0], box[1], box[2]}, side);
}

std::int32_t floor_div(std::int32_t a, std::int32_t m) {
  const std::int32_t q = a / m;
  return (a % m != 0 && a < 0) ? q - 1 : q;
}

std::string fmt(double v) {
  return std::to_string(v);
}

}  // namespace

std::expected<void, std::string> VoxelHashMap::validate(const VoxelHashMapConfig& c) {
  if (!std::isfinite(c.downsample_side_m) || !(c.downsample_side_m > 0.0F)) {
    return std::unexpected("voxel_hash_map.downsample_side_m = " + fmt(c.downsample_side_m) +
                           " must be finite and > 0 [m]");
  }
  if (!std::isfinite(c.voxel_side_m) || !(c.voxel_side_m > 0.0F)) {
    return std::unexpected("voxel_hash_map.voxel_side_m = " + fmt(c.voxel_side_m) +
                           " must be finite and > 0 [m]");
  }
  const double ratio =
      static_cast<double>(c.voxel_side_m) / static_cast<double>(c.downsample_side_m);
  const double m = std::round(ratio);
  if (m < 1.0 || m > static_cast<double>(kMaxBoxesPerSide) || std::abs(ratio - m) > 1e-4 * m) {
    return std::unexpected("voxel_hash_map.voxel_side_m = " + fmt(c.voxel_side_m) +
                           " must be a whole multiple (1 to 6) of downsample_side_m = " +
                           fmt(c.downsample_side_m) + " (ratio " + fmt(ratio) + ")");
  }
  if (c.max_points_per_voxel > kMaxPointsPerVoxel) {
    return std::unexpected(
        "voxel_hash_map.max_points_per_voxel = " + std::to_string(c.max_points_per_voxel) +
        " must be <= 255 (0: (voxel_side / downsample_side)^3)");
  }
  switch (c.neighborhood) {
    case VoxelNeighborhood::kFaces7:
    case VoxelNeighborhood::kEdges19:
    case VoxelNeighborhood::kCube27:
      break;
    default:
      return std::unexpected(
          "voxel_hash_map.neighborhood = " + std::to_string(static_cast<int>(c.neighborhood)) +
          " must be 7, 19 or 27 voxels");
  }
  if (c.capacity_voxels > kMaxCapacityVoxels) {
    return std::unexpected("voxel_hash_map.capacity_voxels = " + std::to_string(c.capacity_voxels) +
                           " must be <= 2^30 (0: no cap)");
  }
  return {};
}

std::expected<VoxelHashMap, std::string> VoxelHashMap::create(const VoxelHashMapConfig& config) {
  if (auto ok = validate(config); !ok) {
    return std::unexpected(ok.error());
  }
  return VoxelHashMap(config);
}

VoxelHashMap::VoxelHashMap() : VoxelHashMap(VoxelHashMapConfig{}) {}

VoxelHashMap::VoxelHashMap(const VoxelHashMapConfig& config) : cfg_(config) {
  boxes_per_side_ = static_cast<int>(std::round(static_cast<double>(config.voxel_side_m) /
                                                static_cast<double>(config.downsample_side_m)));
  box_side_ = static_cast<double>(config.downsample_side_m);
  side_ = static_cast<float>(box_side_ * boxes_per_side_);
  const auto m = static_cast<std::size_t>(boxes_per_side_);
  cap_ = static_cast<std::uint32_t>(config.max_points_per_voxel != 0
                                        ? config.max_points_per_voxel
                                        : std::min(m * m * m, kMaxPointsPerVoxel));
  // The pattern, nearest voxels first: the centre, faces, edges, corners.
  const int max_nonzero = config.neighborhood == VoxelNeighborhood::kFaces7    ? 1
                          : config.neighborhood == VoxelNeighborhood::kEdges19 ? 2
                                                                               : 3;
  for (int nonzero = 0; nonzero <= max_nonzero; ++nonzero) {
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          if ((dx != 0) + (dy != 0) + (dz != 0) == nonzero) {
            offsets_.push_back(Key{dx, dy, dz});
          }
        }
      }
    }
  }
}

bool VoxelHashMap::box_index(const Point& p, Key& box) const {
  if (!finite(p)) {
    return false;
  }
  for (int i = 0; i < 3; ++i) {
    const double v = std::floor(static_cast<double>(p[i]) / box_side_);
    if (!(std::abs(v) <= kMaxBoxIndex)) {
      return false;
    }
    box[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(v);
  }
  return true;
}

VoxelHashMap::Key VoxelHashMap::voxel_of_box(const Key& box) const {
  if (boxes_per_side_ == 1) {
    return box;
  }
  return Key{floor_div(box[0], boxes_per_side_), floor_div(box[1], boxes_per_side_),
             floor_div(box[2], boxes_per_side_)};
}

std::size_t VoxelHashMap::hash(const Key& key) {
  std::uint64_t h =
      static_cast<std::uint64_t>(static_cast<std::uint32_t>(key[0])) * 0x9E3779B97F4A7C15ULL;
  h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(key[1])) * 0xC2B2AE3D27D4EB4FULL;
  h ^= static_cast<std::uint64_t>(static_cast<std::uint32_t>(key[2])) * 0x165667B19E3779F9ULL;
  h ^= h >> 29U;
  h *= 0xBF58476D1CE4E5B9ULL;
  h ^= h >> 32U;
  return static_cast<std::size_t>(h);
}

std::uint32_t VoxelHashMap::find(const Key& key) const {
  if (table_.empty()) {
    return kNone;
  }
  const std::size_t mask = table_.size() - 1;
  for (std::size_t i = hash(key) & mask;; i = (i + 1) & mask) {
    const TableSlot& s = table_[i];
    if (s.voxel == kNone) {
      return kNone;
    }
    if (s.key == key) {
      return s.voxel;
    }
  }
}

void VoxelHashMap::grow_table() {
  std::vector<TableSlot> old;
  old.swap(table_);
  table_.assign(std::max(kMinTableSlots, 2 * old.size()), TableSlot{});
  table_used_ = 0;
  for (const TableSlot& s : old) {
    if (s.voxel != kNone) {
      table_insert(s.key, s.voxel);
    }
  }
}

void VoxelHashMap::table_insert(const Key& key, std::uint32_t voxel) {
  if (2 * (table_used_ + 1) > table_.size()) {
    grow_table();
  }
  const std::size_t mask = table_.size() - 1;
  std::size_t i = hash(key) & mask;
  while (table_[i].voxel != kNone) {
    i = (i + 1) & mask;
  }
  table_[i] = TableSlot{key, voxel};
  ++table_used_;
}

void VoxelHashMap::table_erase(const Key& key) {
  const std::size_t mask = table_.size() - 1;
  std::size_t i = hash(key) & mask;
  while (!(table_[i].key == key) || table_[i].voxel == kNone) {
    i = (i + 1) & mask;  // the key is in the table: its voxel is live
  }
  // Backward-shift deletion: pull every later entry of the probe run whose home slot does not
  // lie cyclically in (i, j] into the hole, so that no probe run is broken.
  std::size_t j = i;
  for (;;) {
    j = (j + 1) & mask;
    if (table_[j].voxel == kNone) {
      break;
    }
    const std::size_t home = hash(table_[j].key) & mask;
    const bool stays = i <= j ? (home > i && home <= j) : (home > i || home <= j);
    if (!stays) {
      table_[i] = table_[j];
      i = j;
    }
  }
  table_[i].voxel = kNone;
  --table_used_;
}

void VoxelHashMap::lru_unlink(std::uint32_t v) {
  Voxel& x = voxels_[v];
  if (x.lru_prev != kNone) {
    voxels_[x.lru_prev].lru_next = x.lru_next;
  } else {
    lru_head_ = x.lru_next;
  }
  if (x.lru_next != kNone) {
    voxels_[x.lru_next].lru_prev = x.lru_prev;
  } else {
    lru_tail_ = x.lru_prev;
  }
  x.lru_prev = kNone;
  x.lru_next = kNone;
}

void VoxelHashMap::lru_push_front(std::uint32_t v) {
  Voxel& x = voxels_[v];
  x.lru_prev = kNone;
  x.lru_next = lru_head_;
  if (lru_head_ != kNone) {
    voxels_[lru_head_].lru_prev = v;
  } else {
    lru_tail_ = v;
  }
  lru_head_ = v;
}

void VoxelHashMap::touch(std::uint32_t v) {
  if (cfg_.capacity_voxels != 0 && lru_head_ != v) {
    lru_unlink(v);
    lru_push_front(v);
  }
}

std::uint32_t VoxelHashMap::create_voxel(const Key& key) {
  if (cfg_.capacity_voxels != 0 && live_voxels_ >= cfg_.capacity_voxels) {
    const std::uint32_t victim = lru_tail_;
    ++evicted_voxels_;
    evicted_points_ += voxels_[victim].count;
    free_voxel(victim);
  }
  std::uint32_t v = 0;
  if (!free_.empty()) {
    v = free_.back();
    free_.pop_back();
  } else {
    v = static_cast<std::uint32_t>(voxels_.size());
    voxels_.emplace_back();
    if ((v & kChunkMask) == 0) {
      pool_.emplace_back(static_cast<std::size_t>(cap_) << kChunkShift);
    }
  }
  Voxel& x = voxels_[v];
  x.key = key;
  x.count = 0;
  table_insert(key, v);
  if (cfg_.capacity_voxels != 0) {
    lru_push_front(v);
  }
  ++live_voxels_;
  return v;
}

void VoxelHashMap::free_voxel(std::uint32_t v) {
  Voxel& x = voxels_[v];
  table_erase(x.key);
  if (cfg_.capacity_voxels != 0) {
    lru_unlink(v);
  }
  points_ -= x.count;
  x.count = kNone;
  free_.push_back(v);
  --live_voxels_;
}

void VoxelHashMap::remove_point(std::uint32_t v, std::uint32_t i) {
  Voxel& x = voxels_[v];
  Point* pts = slot(v);
  pts[i] = pts[x.count - 1];
  --x.count;
  --points_;
}

void VoxelHashMap::build(std::span<const Point> points) {
  voxels_.clear();
  pool_.clear();
  free_.clear();
  table_.clear();
  table_used_ = 0;
  points_ = 0;
  live_voxels_ = 0;
  lru_head_ = kNone;
  lru_tail_ = kNone;
  add_points(points, false);
}

bool VoxelHashMap::insert_plain(const Point& p, const Key& vkey) {
  std::uint32_t v = find(vkey);
  if (v == kNone) {
    v = create_voxel(vkey);
  } else {
    touch(v);
  }
  Voxel& x = voxels_[v];
  if (x.count >= cap_) {
    ++dropped_full_;
    return false;
  }
  slot(v)[x.count++] = p;
  ++points_;
  return true;
}

bool VoxelHashMap::insert_downsampled(const Point& p, const Key& box, const Key& vkey) {
  const std::uint32_t v = find(vkey);
  if (v == kNone) {
    return insert_plain(p, vkey);
  }
  touch(v);
  Voxel& x = voxels_[v];
  Point* pts = slot(v);
  // The voxel's points in p's downsample box and the best of them (nearest the centre, then the
  // lexicographically smallest).
  std::uint32_t in_box = 0;
  std::uint32_t best = kNone;
  double d_best = 0.0;
  Key b{};
  for (std::uint32_t i = 0; i < x.count; ++i) {
    if (boxes_per_side_ != 1 && (!box_index(pts[i], b) || b != box)) {
      continue;
    }
    ++in_box;
    const double d = box_centre_sq_dist(pts[i], box, box_side_);
    if (best == kNone || d < d_best ||
        (d == d_best && map_voxel::lexicographic_less(pts[i], pts[best]))) {
      best = i;
      d_best = d;
    }
  }
  if (in_box == 0) {
    if (x.count >= cap_) {
      ++dropped_full_;
      return false;
    }
    pts[x.count++] = p;
    ++points_;
    return true;
  }
  const bool new_wins = box_centre_sq_dist(p, box, box_side_) < d_best;
  if (!new_wins && in_box == 1) {
    return false;
  }
  const Point kept = new_wins ? p : pts[best];
  // Drop every point of the box, then put the winner back (the voxel's order is unspecified).
  std::uint32_t w = 0;
  if (boxes_per_side_ != 1) {  // with one box per voxel, every point is in p's box
    for (std::uint32_t i = 0; i < x.count; ++i) {
      if (!box_index(pts[i], b) || b != box) {
        pts[w++] = pts[i];
      }
    }
  }
  points_ -= x.count - w;
  x.count = w;
  pts[x.count++] = kept;
  ++points_;
  return new_wins;
}

std::size_t VoxelHashMap::add_points(std::span<const Point> points, bool downsample) {
  std::size_t added = 0;
  Key box{};
  for (const Point& p : points) {
    if (!box_index(p, box)) {
      ++dropped_invalid_;
      continue;
    }
    const Key vkey = voxel_of_box(box);
    added += static_cast<std::size_t>(downsample ? insert_downsampled(p, box, vkey)
                                                 : insert_plain(p, vkey));
  }
  return added;
}

template <typename Fn>
void VoxelHashMap::for_each_voxel_in_box(const Aabb3f& box, Fn&& fn) const {
  // The voxel index range the box spans (one voxel of margin for the rounding of the key).
  std::array<double, 3> lo{};
  std::array<double, 3> hi{};
  double spanned = 1.0;
  const double side = static_cast<double>(side_);
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    lo[u] = std::max(std::floor(static_cast<double>(box.min[i]) / side) - 1.0, -kMaxBoxIndex);
    hi[u] = std::min(std::floor(static_cast<double>(box.max[i]) / side) + 1.0, kMaxBoxIndex);
    spanned *= std::max(0.0, hi[u] - lo[u] + 1.0);
  }
  if (spanned <= static_cast<double>(live_voxels_)) {
    Key k{};
    for (double x = lo[0]; x <= hi[0]; x += 1.0) {
      for (double y = lo[1]; y <= hi[1]; y += 1.0) {
        for (double z = lo[2]; z <= hi[2]; z += 1.0) {
          k = Key{static_cast<std::int32_t>(x), static_cast<std::int32_t>(y),
                  static_cast<std::int32_t>(z)};
          if (const std::uint32_t v = find(k); v != kNone) {
            fn(v);
          }
        }
      }
    }
    return;
  }
  for (std::uint32_t v = 0; v < voxels_.size(); ++v) {
    const Voxel& x = voxels_[v];
    if (x.count == kNone) {
      continue;
    }
    bool disjoint = false;
    for (int i = 0; i < 3; ++i) {
      const double k = x.key[static_cast<std::size_t>(i)];
      disjoint =
          disjoint || k < lo[static_cast<std::size_t>(i)] || k > hi[static_cast<std::size_t>(i)];
    }
    if (!disjoint) {
      fn(v);
    }
  }
}

namespace {
bool usable_box(const Aabb3f& box) {
  return finite(box.min) && finite(box.max) && !(box.min.array() > box.max.array()).any();
}
}  // namespace

template <typename Pred>
void VoxelHashMap::remove_if(std::uint32_t v, Pred&& doomed) {
  const Point* pts = slot(v);
  for (std::uint32_t i = 0; i < voxels_[v].count;) {
    if (doomed(pts[i])) {
      remove_point(v, i);
    } else {
      ++i;
    }
  }
  if (voxels_[v].count == 0) {
    free_voxel(v);
  }
}

std::size_t VoxelHashMap::delete_box(const Aabb3f& box) {
  if (!usable_box(box)) {
    return 0;
  }
  const std::size_t before = points_;
  for_each_voxel_in_box(
      box, [&](std::uint32_t v) { remove_if(v, [&](const Point& p) { return box.contains(p); }); });
  return before - points_;
}

std::size_t VoxelHashMap::box_search(const Aabb3f& box, std::vector<Point>& out) const {
  out.clear();
  if (!usable_box(box)) {
    return 0;
  }
  for_each_voxel_in_box(box, [&](std::uint32_t v) {
    const Point* pts = slot(v);
    for (std::uint32_t i = 0; i < voxels_[v].count; ++i) {
      if (box.contains(pts[i])) {
        out.push_back(pts[i]);
      }
    }
  });
  return out.size();
}

std::size_t VoxelHashMap::delete_points(std::span<const Point> points) {
  const std::size_t before = points_;
  Key box{};
  for (const Point& p : points) {
    if (!box_index(p, box)) {
      continue;
    }
    if (const std::uint32_t v = find(voxel_of_box(box)); v != kNone) {
      remove_if(v, [&](const Point& q) { return q == p; });
    }
  }
  return before - points_;
}

std::size_t VoxelHashMap::knn(const Point& query, std::size_t k, float max_dist_m,
                              std::vector<Point>& out_points,
                              std::vector<float>& out_sq_dists) const {
  out_points.clear();
  out_sq_dists.clear();
  Key box{};
  if (k == 0 || !(max_dist_m >= 0.0F) || !box_index(query, box) || points_ == 0) {
    return 0;
  }
  k = std::min(k, points_);  // bounds the output buffers for an absurd k
  const Key centre = voxel_of_box(box);
  const float max_d2 = max_dist_m * max_dist_m;
  const float margin = kPruneMargin * side_;
  // Distance from the query to the lower and upper faces of its voxel, per axis [m].
  std::array<float, 3> to_lo{};
  std::array<float, 3> to_hi{};
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const float lo = static_cast<float>(centre[u]) * side_;
    to_lo[u] = std::max(0.0F, query[i] - lo - margin);
    to_hi[u] = std::max(0.0F, lo + side_ - query[i] - margin);
  }
  out_points.resize(k);
  out_sq_dists.resize(k);
  std::size_t n = 0;
  for (const Key& off : offsets_) {
    float bound = 0.0F;
    for (std::size_t u = 0; u < 3; ++u) {
      const float d = off[u] < 0 ? to_lo[u] : off[u] > 0 ? to_hi[u] : 0.0F;
      bound += d * d;
    }
    const float limit = n == k ? out_sq_dists[k - 1] : max_d2;
    if (bound > limit) {
      continue;
    }
    const std::uint32_t v = find(Key{centre[0] + off[0], centre[1] + off[1], centre[2] + off[2]});
    if (v == kNone) {
      continue;
    }
    const Point* pts = slot(v);
    const std::uint32_t count = voxels_[v].count;
    for (std::uint32_t i = 0; i < count; ++i) {
      const float d2 = sq_dist(pts[i], query);
      if (d2 > max_d2 || (n == k && d2 >= out_sq_dists[k - 1])) {
        continue;
      }
      insert_sorted_top_k(out_sq_dists.data(), out_points.data(), n, k, d2, pts[i]);
    }
  }
  out_points.resize(n);
  out_sq_dists.resize(n);
  return n;
}

float VoxelHashMap::guaranteed_radius() const {
  return cfg_.neighborhood == VoxelNeighborhood::kCube27 ? side_ : 0.0F;
}

float VoxelHashMap::voxel_side() const {
  return side_;
}

std::size_t VoxelHashMap::max_points_per_voxel() const {
  return cap_;
}

std::size_t VoxelHashMap::size() const {
  return points_;
}

std::size_t VoxelHashMap::voxel_count() const {
  return live_voxels_;
}

void VoxelHashMap::flatten(std::vector<Point>& out) const {
  out.clear();
  out.reserve(points_);
  for (std::uint32_t v = 0; v < voxels_.size(); ++v) {
    const std::uint32_t count = voxels_[v].count;
    if (count != kNone) {
      out.insert(out.end(), slot(v), slot(v) + count);
    }
  }
}

std::size_t VoxelHashMap::memory_bytes() const {
  std::size_t bytes = sizeof(*this) + offsets_.capacity() * sizeof(Key) +
                      voxels_.capacity() * sizeof(Voxel) + table_.capacity() * sizeof(TableSlot) +
                      free_.capacity() * sizeof(std::uint32_t) +
                      pool_.capacity() * sizeof(std::vector<Point>);
  for (const std::vector<Point>& chunk : pool_) {
    bytes += chunk.capacity() * sizeof(Point);
  }
  return bytes;
}

VoxelHashMapStats VoxelHashMap::stats() const {
  VoxelHashMapStats s;
  s.points = points_;
  s.voxels = live_voxels_;
  s.slot_points = (pool_.size() << kChunkShift) * cap_;
  s.table_slots = table_.size();
  s.dropped_full = dropped_full_;
  s.dropped_invalid = dropped_invalid_;
  s.evicted_voxels = evicted_voxels_;
  s.evicted_points = evicted_points_;
  s.memory_bytes = memory_bytes();
  return s;
}

const VoxelHashMapConfig& VoxelHashMap::config() const {
  return cfg_;
}

std::expected<void, std::string> VoxelHashMap::check_invariants(bool downsampled) const {
  std::size_t live = 0;
  std::size_t points = 0;
  Key box{};
  for (std::uint32_t v = 0; v < voxels_.size(); ++v) {
    const Voxel& x = voxels_[v];
    if (x.count == kNone) {
      continue;
    }
    ++live;
    points += x.count;
    if (x.count == 0 || x.count > cap_) {
      return std::unexpected("voxel " + std::to_string(v) + " holds " + std::to_string(x.count) +
                             " points (must be 1 to " + std::to_string(cap_) + ")");
    }
    if (find(x.key) != v) {
      return std::unexpected("voxel " + std::to_string(v) + " is not found at its key");
    }
    const Point* pts = slot(v);
    for (std::uint32_t i = 0; i < x.count; ++i) {
      if (!box_index(pts[i], box) || voxel_of_box(box) != x.key) {
        return std::unexpected("a point of voxel " + std::to_string(v) + " lies outside it");
      }
      if (!downsampled) {
        continue;
      }
      Key other{};
      for (std::uint32_t j = i + 1; j < x.count; ++j) {
        if (box_index(pts[j], other) && other == box) {
          return std::unexpected("voxel " + std::to_string(v) +
                                 " holds two points of one downsample box");
        }
      }
    }
  }
  if (live != live_voxels_ || points != points_) {
    return std::unexpected("counts: " + std::to_string(live) + " voxels and " +
                           std::to_string(points) + " points found, " +
                           std::to_string(live_voxels_) + " and " + std::to_string(points_) +
                           " counted");
  }
  if (table_used_ != live || live + free_.size() != voxels_.size()) {
    return std::unexpected("table or free list out of step with the voxel records");
  }
  if (cfg_.capacity_voxels != 0) {
    std::size_t linked = 0;
    std::uint32_t prev = kNone;
    for (std::uint32_t v = lru_head_; v != kNone; v = voxels_[v].lru_next) {
      if (voxels_[v].lru_prev != prev || voxels_[v].count == kNone || ++linked > live) {
        return std::unexpected("LRU list broken at voxel " + std::to_string(v));
      }
      prev = v;
    }
    if (linked != live || prev != lru_tail_ || live > cfg_.capacity_voxels) {
      return std::unexpected("LRU list holds " + std::to_string(linked) + " of " +
                             std::to_string(live) + " voxels");
    }
  }
  return {};
}

}  // namespace liod
