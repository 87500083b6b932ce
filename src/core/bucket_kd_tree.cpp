/// @file bucket_kd_tree.cpp
/// The incremental k-d tree with leaf buckets (bucket_kd_tree.hpp).

#include "liod/core/bucket_kd_tree.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <tuple>

#include "liod/core/map_voxel.hpp"
#include "liod/core/sorted_top_k.hpp"

namespace liod {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
/// Largest squared distance a search accepts.
constexpr float kMaxSqDist = std::numeric_limits<float>::max();
constexpr std::size_t kMaxLeaf = 64;
/// Deferred subtrees a k-NN keeps on its own stack; deeper searches recurse.
constexpr int kKnnStackDepth = 64;

using Point = BucketKdTree::Point;

bool finite(const Point& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

/// Squared distance from q to the box (0 inside); never above the distance of a point in it.
inline float box_sq_dist(const float* lo, const float* hi, const float* q) {
  float d = 0.0F;
  for (int i = 0; i < 3; ++i) {
    const float gap = std::max(lo[i] - q[i], q[i] - hi[i]);
    const float e = 0.5F * (gap + std::fabs(gap));
    d += e * e;
  }
  return d;
}

}  // namespace

// ---- construction ---------------------------------------------------------------------------

std::expected<void, std::string> BucketKdTree::validate(const BucketKdTreeConfig& c) {
  if (!std::isfinite(c.downsample_side_m) || c.downsample_side_m <= 0.0F) {
    return std::unexpected("BucketKdTreeConfig.downsample_side_m must be finite and > 0, got " +
                           std::to_string(c.downsample_side_m));
  }
  if (c.leaf_size < 4 || c.leaf_size > kMaxLeaf) {
    return std::unexpected("BucketKdTreeConfig.leaf_size must lie in [4, 64], got " +
                           std::to_string(c.leaf_size));
  }
  if (!(c.alpha_bal > 0.5F && c.alpha_bal < 1.0F)) {
    return std::unexpected("BucketKdTreeConfig.alpha_bal must lie in (0.5, 1), got " +
                           std::to_string(c.alpha_bal));
  }
  return {};
}

std::expected<BucketKdTree, std::string> BucketKdTree::create(const BucketKdTreeConfig& config) {
  if (auto ok = validate(config); !ok) {
    return std::unexpected(ok.error());
  }
  return BucketKdTree(config);
}

BucketKdTree::BucketKdTree() : BucketKdTree(BucketKdTreeConfig{}) {}

BucketKdTree::BucketKdTree(const BucketKdTreeConfig& config)
    : cfg_(config), leaf_(config.leaf_size), stride_(3 * config.leaf_size) {}

// ---- storage --------------------------------------------------------------------------------

std::uint32_t BucketKdTree::new_node() {
  if (!free_nodes_.empty()) {
    const std::uint32_t n = free_nodes_.back();
    free_nodes_.pop_back();
    return n;
  }
  nodes_.emplace_back();
  return static_cast<std::uint32_t>(nodes_.size() - 1);
}

std::uint32_t BucketKdTree::new_bucket() {
  if (!free_buckets_.empty()) {
    const std::uint32_t b = free_buckets_.back();
    free_buckets_.pop_back();
    return b;
  }
  const auto b = static_cast<std::uint32_t>(coords_.size() / stride_);
  coords_.resize(coords_.size() + stride_);
  return b;
}

void BucketKdTree::free_subtree(std::uint32_t n) {
  const Node& nd = nodes_[n];
  if (nd.left == kNone) {
    free_buckets_.push_back(nd.right);
  } else {
    free_subtree(nd.left);
    free_subtree(nd.right);
  }
  free_nodes_.push_back(n);
}

void BucketKdTree::leaf_box(std::uint32_t n) {
  Node& nd = nodes_[n];
  const float* c = bucket(nd.right);
  for (std::size_t a = 0; a < 3; ++a) {
    const float* v = c + a * leaf_;
    float lo = v[0];
    float hi = v[0];
    for (std::uint32_t i = 1; i < nd.count; ++i) {
      lo = std::min(lo, v[i]);
      hi = std::max(hi, v[i]);
    }
    nd.lo[a] = lo;
    nd.hi[a] = hi;
  }
}

void BucketKdTree::inner_box(std::uint32_t n) {
  Node& nd = nodes_[n];
  const Node& l = nodes_[nd.left];
  const Node& r = nodes_[nd.right];
  for (int a = 0; a < 3; ++a) {
    nd.lo[a] = std::min(l.lo[a], r.lo[a]);
    nd.hi[a] = std::max(l.hi[a], r.hi[a]);
  }
}

void BucketKdTree::make_leaf(std::uint32_t n, const Point* b, const Point* e) {
  const std::uint32_t bk = new_bucket();
  float* c = bucket(bk);
  const auto count = static_cast<std::uint32_t>(e - b);
  for (std::uint32_t i = 0; i < count; ++i) {
    c[i] = b[i].x();
    c[leaf_ + i] = b[i].y();
    c[2 * leaf_ + i] = b[i].z();
  }
  Node& nd = nodes_[n];
  nd.left = kNone;
  nd.right = bk;
  nd.count = count;
  nd.split = 0.0F;
  nd.axis = 0;
  leaf_box(n);
}

/// Node n (storage taken) becomes a balanced subtree of [b, e): leaves while they fit, else a
/// median split on the axis of largest extent.
void BucketKdTree::build_into(std::uint32_t n, Point* b, Point* e, bool force_split) {
  const auto count = static_cast<std::size_t>(e - b);
  if (count <= leaf_ && !force_split) {
    make_leaf(n, b, e);
    return;
  }
  Eigen::Vector3f lo = *b;
  Eigen::Vector3f hi = *b;
  for (const Point* p = b + 1; p != e; ++p) {
    lo = lo.cwiseMin(*p);
    hi = hi.cwiseMax(*p);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  Point* mid = b + count / 2;
  std::nth_element(b, mid, e, [axis](const Point& u, const Point& v) { return u[axis] < v[axis]; });
  const std::uint32_t left = new_node();
  const std::uint32_t right = new_node();
  build_into(left, b, mid);
  build_into(right, mid, e);
  Node& nd = nodes_[n];
  nd.left = left;
  nd.right = right;
  nd.count = static_cast<std::uint32_t>(count);
  nd.split = (*mid)[axis];
  nd.axis = static_cast<std::uint8_t>(axis);
  inner_box(n);
}

void BucketKdTree::gather(std::uint32_t n, std::vector<Point>& out) const {
  const Node& nd = nodes_[n];
  if (nd.left == kNone) {
    const float* c = bucket(nd.right);
    for (std::uint32_t i = 0; i < nd.count; ++i) {
      out.emplace_back(c[i], c[leaf_ + i], c[2 * leaf_ + i]);
    }
    return;
  }
  gather(nd.left, out);
  gather(nd.right, out);
}

void BucketKdTree::rebuild(std::uint32_t n) {
  scratch_.clear();
  gather(n, scratch_);
  free_subtree(nodes_[n].left);
  free_subtree(nodes_[n].right);
  build_into(n, scratch_.data(), scratch_.data() + scratch_.size());
  ++rebuilds_;
  rebuilt_points_ += scratch_.size();
}

bool BucketKdTree::unbalanced(std::uint32_t n) const {
  const Node& nd = nodes_[n];
  if (nd.left == kNone || nd.count < 4 * leaf_) {
    return false;
  }
  const std::uint32_t larger = std::max(nodes_[nd.left].count, nodes_[nd.right].count);
  return static_cast<float>(larger) > cfg_.alpha_bal * static_cast<float>(nd.count);
}

void BucketKdTree::finish_write() {
  for (std::size_t i = 0; i < pending_.size(); ++i) {
    rebuild(pending_[i]);
  }
  pending_.clear();
}

// ---- insert ---------------------------------------------------------------------------------

void BucketKdTree::split_leaf(std::uint32_t n) {
  scratch_.clear();
  gather(n, scratch_);
  free_buckets_.push_back(nodes_[n].right);
  // Two leaves of leaf_ / 2 points each (identical points split by index).
  build_into(n, scratch_.data(), scratch_.data() + scratch_.size(), true);
}

void BucketKdTree::insert_rec(std::uint32_t n, const Point& p) {
  if (nodes_[n].left == kNone && nodes_[n].count == leaf_) {
    split_leaf(n);
  }
  const std::size_t mark = pending_.size();
  Node& nd = nodes_[n];
  for (int a = 0; a < 3; ++a) {
    nd.lo[a] = std::min(nd.lo[a], p[a]);
    nd.hi[a] = std::max(nd.hi[a], p[a]);
  }
  if (nd.left == kNone) {
    float* c = bucket(nd.right);
    c[nd.count] = p.x();
    c[leaf_ + nd.count] = p.y();
    c[2 * leaf_ + nd.count] = p.z();
    ++nd.count;
    return;
  }
  ++nd.count;
  insert_rec(p[nd.axis] < nd.split ? nd.left : nd.right, p);
  if (unbalanced(n)) {
    pending_.resize(mark);
    pending_.push_back(n);
  }
}

void BucketKdTree::insert(const Point& p) {
  if (root_ == kNone) {
    root_ = new_node();
    make_leaf(root_, &p, &p + 1);
    return;
  }
  insert_rec(root_, p);
  finish_write();
}

// ---- delete ---------------------------------------------------------------------------------

namespace {

bool intersects(const float* lo, const float* hi, const Aabb3f& b) {
  for (int a = 0; a < 3; ++a) {
    if (lo[a] > b.max[a] || hi[a] < b.min[a]) {
      return false;
    }
  }
  return true;
}

bool contains(const Aabb3f& b, const float* lo, const float* hi) {
  for (int a = 0; a < 3; ++a) {
    if (lo[a] < b.min[a] || hi[a] > b.max[a]) {
      return false;
    }
  }
  return true;
}

bool has_nan(const Aabb3f& b) {
  return b.min.hasNaN() || b.max.hasNaN();
}

}  // namespace

/// Removes the points of the subtree at `slot` inside `region` for which doomed(p) holds
/// (with whole_ok, subtrees inside region go whole: doomed must then be "inside region").
/// An emptied subtree is freed and `slot` set to kNone; an inner node left with one child is
/// replaced by it; one left with at most half a leaf collapses into a leaf. Deletes check no
/// balance: they make no path longer, and the next insert into a thinned subtree rebalances it
/// (rebuilding on deletes cost the slab sweep of BM_BucketDeleteBox half its time).
template <class Pred>
std::size_t BucketKdTree::delete_rec(std::uint32_t& slot, const Aabb3f& region, bool whole_ok,
                                     const Pred& doomed) {
  const std::uint32_t n = slot;
  Node& nd = nodes_[n];
  if (!intersects(nd.lo, nd.hi, region)) {
    return 0;
  }
  if (whole_ok && contains(region, nd.lo, nd.hi)) {
    const std::size_t c = nd.count;
    free_subtree(n);
    slot = kNone;
    return c;
  }
  if (nd.left == kNone) {
    float* c = bucket(nd.right);
    std::uint32_t j = 0;
    for (std::uint32_t i = 0; i < nd.count; ++i) {
      const Point p(c[i], c[leaf_ + i], c[2 * leaf_ + i]);
      if (!doomed(p)) {
        c[j] = p.x();
        c[leaf_ + j] = p.y();
        c[2 * leaf_ + j] = p.z();
        ++j;
      }
    }
    const std::size_t removed = nd.count - j;
    nd.count = j;
    if (j == 0) {
      free_subtree(n);
      slot = kNone;
    } else if (removed > 0) {
      leaf_box(n);
    }
    return removed;
  }
  std::size_t removed = delete_rec(nodes_[n].left, region, whole_ok, doomed);
  removed += delete_rec(nodes_[n].right, region, whole_ok, doomed);
  if (removed == 0) {
    return 0;
  }
  Node& after = nodes_[n];
  if (after.left == kNone || after.right == kNone) {
    slot = after.left == kNone ? after.right : after.left;
    free_nodes_.push_back(n);
    return removed;
  }
  after.count -= static_cast<std::uint32_t>(removed);
  if (after.count <= leaf_ / 2) {
    scratch_.clear();
    gather(n, scratch_);
    free_subtree(after.left);
    free_subtree(after.right);
    make_leaf(n, scratch_.data(), scratch_.data() + scratch_.size());
    return removed;
  }
  inner_box(n);
  return removed;
}

template <class Pred>
std::size_t BucketKdTree::delete_where(const Aabb3f& region, bool whole_ok, const Pred& doomed) {
  if (root_ == kNone) {
    return 0;
  }
  return delete_rec(root_, region, whole_ok, doomed);
}

std::size_t BucketKdTree::delete_box(const Aabb3f& box) {
  if (has_nan(box)) {
    return 0;
  }
  const std::size_t count =
      delete_where(box, true, [&box](const Point& p) { return box.contains(p); });
  version_ += count > 0 ? 1U : 0U;
  return count;
}

std::size_t BucketKdTree::delete_points(std::span<const Point> points) {
  std::size_t count = 0;
  for (const Point& p : points) {
    if (finite(p)) {
      count += delete_where(Aabb3f{p, p}, false, [&p](const Point& q) { return q == p; });
    }
  }
  version_ += count > 0 ? 1U : 0U;
  return count;
}

// ---- downsampled insert ---------------------------------------------------------------------

bool BucketKdTree::replace_rec(std::uint32_t n, const Point& old_p, const Point& new_p) {
  Node& nd = nodes_[n];
  if (!intersects(nd.lo, nd.hi, Aabb3f{old_p, old_p})) {
    return false;
  }
  if (nd.left == kNone) {
    float* c = bucket(nd.right);
    for (std::uint32_t i = 0; i < nd.count; ++i) {
      if (c[i] == old_p.x() && c[leaf_ + i] == old_p.y() && c[2 * leaf_ + i] == old_p.z()) {
        c[i] = new_p.x();
        c[leaf_ + i] = new_p.y();
        c[2 * leaf_ + i] = new_p.z();
        leaf_box(n);
        return true;
      }
    }
    return false;
  }
  if (replace_rec(nd.left, old_p, new_p) || replace_rec(nd.right, old_p, new_p)) {
    inner_box(n);
    return true;
  }
  return false;
}

/// IkdTree's on-tree downsampling (see add_points); the voxel's single point, when the new one
/// beats it, is overwritten in place.
bool BucketKdTree::downsample_insert(const Point& p) {
  const double side = cfg_.downsample_side_m;
  const map_voxel::Key key = map_voxel::key_of(p.data(), side);
  const Aabb3f search = map_voxel::search_box(key, side);
  const auto in_voxel = [&key, &search, side](const Point& q) {
    return search.contains(q) && map_voxel::key_of(q.data(), side) == key;
  };
  voxel_buf_.clear();
  if (root_ != kNone) {
    search_rec(root_, search, false, in_voxel, voxel_buf_);
  }
  if (voxel_buf_.empty()) {
    insert(p);
    return true;
  }
  double d_best = 0.0;
  const std::size_t best = map_voxel::nearest_to_centre(voxel_buf_, key, side, d_best);
  const bool new_wins = map_voxel::centre_sq_dist(p.data(), key, side) < d_best;
  if (voxel_buf_.size() == 1) {
    if (new_wins) {
      replace_rec(root_, voxel_buf_[0], p);
    }
    return new_wins;
  }
  const Point kept = new_wins ? p : voxel_buf_[best];
  delete_where(search, false, in_voxel);
  insert(kept);
  return new_wins;
}

void BucketKdTree::build(std::span<const Point> points) {
  ++version_;
  nodes_.clear();
  coords_.clear();
  free_nodes_.clear();
  free_buckets_.clear();
  pending_.clear();
  root_ = kNone;
  scratch_.clear();
  for (const Point& p : points) {
    if (finite(p)) {
      scratch_.push_back(p);
    }
  }
  if (!scratch_.empty()) {
    root_ = new_node();
    build_into(root_, scratch_.data(), scratch_.data() + scratch_.size());
  }
}

std::size_t BucketKdTree::add_points(std::span<const Point> points, bool downsample) {
  ++version_;
  std::size_t added = 0;
  for (const Point& p : points) {
    if (!finite(p)) {
      continue;
    }
    if (downsample) {
      added += downsample_insert(p) ? 1U : 0U;
    } else {
      insert(p);
      ++added;
    }
  }
  return added;
}

std::size_t BucketKdTree::add_points_downsampled(std::span<const Point> points,
                                                 const KnnHints& hints) {
  if (!map_voxel::hints_usable(points.size(), hints, version_)) {
    return add_points(points, true);
  }
  ++version_;
  map_voxel::plan_hinted_insert(points, hints, cfg_.downsample_side_m, plain_buf_, full_buf_);
  std::size_t added = 0;
  for (const map_voxel::HintedCandidate& c : plain_buf_) {
    const Point& p = points[c.index];
    // The voxel's one point, which p beats, is overwritten where it lies.
    if (!c.replaces || root_ == kNone || !replace_rec(root_, c.replaced, p)) {
      insert(p);
    }
    ++added;
  }
  for (const std::size_t i : full_buf_) {
    added += downsample_insert(points[i]) ? 1U : 0U;
  }
  return added;
}

// ---- queries --------------------------------------------------------------------------------

/// The k-NN state: result arrays sorted ascending, `bound` strict (a point or box enters iff its
/// squared distance is below it; max_dist inclusive while fewer than k are found).
struct BucketKdTree::KnnState {
  float q[3];
  std::size_t k;
  std::size_t count;
  float bound;
  float* sq;
  Point* pts;
};

/// Searches the subtree at `start` (its box at squared distance lb): the nearer child first, the
/// farther deferred with its box distance as a lower bound; leaves are scanned whole.
void BucketKdTree::knn_search(std::uint32_t start, float lb, KnnState& s) const {
  struct Deferred {
    std::uint32_t node;
    float lower_bound;
  };
  std::array<Deferred, kKnnStackDepth> stack;
  std::array<float, kMaxLeaf> d2;
  int top = 0;
  std::uint32_t n = start;
  for (;;) {
    if (lb < s.bound) {
      const Node& nd = nodes_[n];
      if (nd.left == kNone) {
        const float* xs = bucket(nd.right);
        const float* ys = xs + leaf_;
        const float* zs = ys + leaf_;
        const std::uint32_t c = nd.count;
        for (std::uint32_t i = 0; i < c; ++i) {
          const float dx = xs[i] - s.q[0];
          const float dy = ys[i] - s.q[1];
          const float dz = zs[i] - s.q[2];
          d2[i] = dx * dx + dy * dy + dz * dz;
        }
        for (std::uint32_t i = 0; i < c; ++i) {
          if (d2[i] < s.bound) {
            insert_sorted_top_k(s.sq, s.pts, s.count, s.k, d2[i], Point(xs[i], ys[i], zs[i]));
            if (s.count == s.k) {
              s.bound = s.sq[s.k - 1];
            }
          }
        }
      } else {
        const Node& l = nodes_[nd.left];
        const Node& r = nodes_[nd.right];
        const float dl = box_sq_dist(l.lo, l.hi, s.q);
        const float dr = box_sq_dist(r.lo, r.hi, s.q);
        const bool left_first = dl <= dr;
        const std::uint32_t far = left_first ? nd.right : nd.left;
        const float d_far = left_first ? dr : dl;
        if (d_far < s.bound) {
          if (top < kKnnStackDepth) {
            stack[static_cast<std::size_t>(top++)] = {far, d_far};
          } else {
            knn_search(far, d_far, s);
          }
        }
        n = left_first ? nd.left : nd.right;
        lb = left_first ? dl : dr;
        continue;
      }
    }
    if (top == 0) {
      return;
    }
    const Deferred& d = stack[static_cast<std::size_t>(--top)];
    n = d.node;
    lb = d.lower_bound;
  }
}

std::size_t BucketKdTree::knn(const Point& query, std::size_t k, float max_dist_m,
                              std::vector<Point>& out_points,
                              std::vector<float>& out_sq_dists) const {
  k = std::min(k, size());
  out_points.resize(k);
  out_sq_dists.resize(k);
  std::size_t found = 0;
  if (k > 0 && finite(query) && max_dist_m >= 0.0F) {
    const float max_sq = std::min(max_dist_m * max_dist_m, kMaxSqDist);
    KnnState s{{query.x(), query.y(), query.z()},
               k,
               0,
               std::nextafter(max_sq, kInf),
               out_sq_dists.data(),
               out_points.data()};
    knn_search(root_, box_sq_dist(nodes_[root_].lo, nodes_[root_].hi, s.q), s);
    found = s.count;
  }
  out_points.resize(found);
  out_sq_dists.resize(found);
  return found;
}

template <class Pred>
void BucketKdTree::search_rec(std::uint32_t n, const Aabb3f& region, bool whole_ok,
                              const Pred& pred, std::vector<Point>& out) const {
  const Node& nd = nodes_[n];
  if (!intersects(nd.lo, nd.hi, region)) {
    return;
  }
  if (whole_ok && contains(region, nd.lo, nd.hi)) {
    gather(n, out);
    return;
  }
  if (nd.left == kNone) {
    const float* c = bucket(nd.right);
    for (std::uint32_t i = 0; i < nd.count; ++i) {
      const Point p(c[i], c[leaf_ + i], c[2 * leaf_ + i]);
      if (pred(p)) {
        out.push_back(p);
      }
    }
    return;
  }
  search_rec(nd.left, region, whole_ok, pred, out);
  search_rec(nd.right, region, whole_ok, pred, out);
}

std::size_t BucketKdTree::box_search(const Aabb3f& box, std::vector<Point>& out) const {
  out.clear();
  if (root_ != kNone && !has_nan(box)) {
    search_rec(
        root_, box, true, [&box](const Point& p) { return box.contains(p); }, out);
  }
  return out.size();
}

std::size_t BucketKdTree::size() const {
  return root_ == kNone ? 0U : nodes_[root_].count;
}

void BucketKdTree::flatten(std::vector<Point>& out) const {
  out.clear();
  if (root_ != kNone) {
    gather(root_, out);
  }
}

std::size_t BucketKdTree::memory_bytes() const {
  return nodes_.capacity() * sizeof(Node) + coords_.capacity() * sizeof(float) +
         (free_nodes_.capacity() + free_buckets_.capacity() + pending_.capacity()) *
             sizeof(std::uint32_t);
}

BucketKdTreeStats BucketKdTree::stats() const {
  BucketKdTreeStats s;
  s.points = size();
  s.pool_nodes = nodes_.size();
  s.pool_buckets = coords_.size() / stride_;
  s.leaves = s.pool_buckets - free_buckets_.size();
  s.inner_nodes = s.pool_nodes - free_nodes_.size() - s.leaves;
  s.rebuilds = rebuilds_;
  s.rebuilt_points = rebuilt_points_;
  s.memory_bytes = memory_bytes();
  return s;
}

std::size_t BucketKdTree::max_depth() const {
  if (root_ == kNone) {
    return 0;
  }
  std::size_t deepest = 0;
  std::vector<std::pair<std::uint32_t, std::size_t>> stack{{root_, 1}};
  while (!stack.empty()) {
    const auto [n, d] = stack.back();
    stack.pop_back();
    deepest = std::max(deepest, d);
    if (nodes_[n].left != kNone) {
      stack.emplace_back(nodes_[n].left, d + 1);
      stack.emplace_back(nodes_[n].right, d + 1);
    }
  }
  return deepest;
}

// ---- checks ---------------------------------------------------------------------------------

std::expected<std::size_t, std::string> BucketKdTree::check_rec(std::uint32_t n, std::size_t& nodes,
                                                                std::size_t& buckets) const {
  if (n >= nodes_.size()) {
    return std::unexpected("node index " + std::to_string(n) + " out of range");
  }
  ++nodes;
  const Node& nd = nodes_[n];
  float lo[3] = {kInf, kInf, kInf};
  float hi[3] = {-kInf, -kInf, -kInf};
  std::size_t count = 0;
  if (nd.left == kNone) {
    ++buckets;
    if (nd.count == 0 || nd.count > leaf_) {
      return std::unexpected("leaf " + std::to_string(n) + " holds " + std::to_string(nd.count) +
                             " points (1 to " + std::to_string(leaf_) + " allowed)");
    }
    const float* c = bucket(nd.right);
    for (std::uint32_t i = 0; i < nd.count; ++i) {
      for (std::size_t a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], c[a * leaf_ + i]);
        hi[a] = std::max(hi[a], c[a * leaf_ + i]);
      }
    }
    count = nd.count;
  } else {
    if (nd.right == kNone) {
      return std::unexpected("inner node " + std::to_string(n) + " lacks its right child");
    }
    for (const std::uint32_t child : {nd.left, nd.right}) {
      auto c = check_rec(child, nodes, buckets);
      if (!c) {
        return c;
      }
      count += *c;
      for (int a = 0; a < 3; ++a) {
        lo[a] = std::min(lo[a], nodes_[child].lo[a]);
        hi[a] = std::max(hi[a], nodes_[child].hi[a]);
      }
    }
  }
  if (count != nd.count) {
    return std::unexpected("node " + std::to_string(n) + " counts " + std::to_string(nd.count) +
                           " points, holds " + std::to_string(count));
  }
  for (int a = 0; a < 3; ++a) {
    if (lo[a] != nd.lo[a] || hi[a] != nd.hi[a]) {
      return std::unexpected("node " + std::to_string(n) + "'s box is not the box of its points");
    }
  }
  return count;
}

std::expected<void, std::string> BucketKdTree::check_invariants() const {
  std::size_t nodes = 0;
  std::size_t buckets = 0;
  if (root_ != kNone) {
    auto c = check_rec(root_, nodes, buckets);
    if (!c) {
      return std::unexpected(c.error());
    }
  }
  if (nodes + free_nodes_.size() != nodes_.size()) {
    return std::unexpected(std::to_string(nodes) + " nodes in the tree and " +
                           std::to_string(free_nodes_.size()) + " free of " +
                           std::to_string(nodes_.size()));
  }
  if (buckets + free_buckets_.size() != coords_.size() / stride_) {
    return std::unexpected(std::to_string(buckets) + " buckets in the tree and " +
                           std::to_string(free_buckets_.size()) + " free of " +
                           std::to_string(coords_.size() / stride_));
  }
  return {};
}

}  // namespace liod
