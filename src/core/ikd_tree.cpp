#include "liod/core/ikd_tree.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <span>
#include <tuple>
#include <utility>

#include "liod/core/buffer.hpp"
#include "liod/core/map_voxel.hpp"
#include "liod/core/sorted_top_k.hpp"

namespace liod {
namespace {

using Point = IkdTree::Point;

constexpr int kDims = 3;
/// Depth the path buffers are reserved for (a tree this deep is far out of balance).
constexpr std::size_t kReservedDepth = 128;
/// Operations the background-rebuild log is reserved for when the tree has a reservation.
constexpr std::size_t kReservedLogOps = 16384;
/// Replaced subtrees of at least this many nodes are sorted by pool position (one bit per
/// touched node), smaller ones by a comparison sort.
constexpr std::size_t kSortByPositionMinNodes = 1024;
/// Largest IkdTreeConfig::reserve_nodes accepted (2^28 nodes, 16 GiB of address space).
constexpr std::size_t kMaxReserveNodes = std::size_t{1} << 28;
constexpr float kInf = std::numeric_limits<float>::infinity();
/// Largest squared distance a search accepts; keeps empty boxes (distance +inf) pruned.
constexpr float kMaxSqDist = std::numeric_limits<float>::max();

/// One tree node: a point plus the bookkeeping of its subtree ([ikd] Sec. III-A). Exactly one
/// cache line; the fields searches read come first.
struct alignas(64) Node {
  float lo[kDims];  ///< box of the subtree's valid points [m]; empty = (+inf, -inf)
  float hi[kDims];
  float p[kDims];  ///< the node's point [m]
  std::uint8_t axis;
  bool point_deleted;    ///< this node's point is deleted
  bool tree_deleted;     ///< every point of the subtree is deleted; children may be stale
  bool on_rebuild_path;  ///< root or ancestor of the subtree being rebuilt in the background
  Node* left;
  Node* right;
  std::uint32_t size;     ///< nodes in the subtree, deleted ones included
  std::uint32_t invalid;  ///< deleted nodes in the subtree
};
static_assert(sizeof(Node) == 64, "Node must fill exactly one cache line");

struct Box {
  float lo[kDims];
  float hi[kDims];
};

Box to_box(const Aabb3f& b) {
  return Box{{b.min.x(), b.min.y(), b.min.z()}, {b.max.x(), b.max.y(), b.max.z()}};
}

Box point_box(const float* p) {
  return Box{{p[0], p[1], p[2]}, {p[0], p[1], p[2]}};
}

bool finite(const Point& p) {
  return p.allFinite();
}

bool has_nan(const Aabb3f& b) {
  return b.min.hasNaN() || b.max.hasNaN();
}

/// Squared distance in float, (dx*dx + dy*dy) + dz*dz as documented in the header.
inline float sq_dist(const float* a, const float* b) {
  const float dx = a[0] - b[0];
  const float dy = a[1] - b[1];
  const float dz = a[2] - b[2];
  return dx * dx + dy * dy + dz * dz;
}

/// Squared distance from q to the node's subtree box; +inf for an empty box.
/// Branch-free: whether q lies inside the box on an axis is as good as random for the branch
/// predictor, and 0.5 (g + |g|) is max(g, 0) exactly in floating point.
inline float box_sq_dist(const Node* n, const float* q) {
  float d = 0.0F;
  for (int i = 0; i < kDims; ++i) {
    const float gap = std::max(n->lo[i] - q[i], q[i] - n->hi[i]);
    const float e = 0.5F * (gap + std::fabs(gap));
    d += e * e;
  }
  return d;
}

inline bool intersects(const Node* n, const Box& b) {
  for (int i = 0; i < kDims; ++i) {
    if (n->lo[i] > b.hi[i] || n->hi[i] < b.lo[i]) {
      return false;
    }
  }
  return true;
}

/// True when the (non-empty) subtree box of n lies inside b.
inline bool contains(const Box& b, const Node* n) {
  for (int i = 0; i < kDims; ++i) {
    if (n->lo[i] < b.lo[i] || n->hi[i] > b.hi[i]) {
      return false;
    }
  }
  return true;
}

inline bool in_box(const Box& b, const float* p) {
  for (int i = 0; i < kDims; ++i) {
    if (p[i] < b.lo[i] || p[i] > b.hi[i]) {
      return false;
    }
  }
  return true;
}

inline void set_empty_box(Node* n) {
  for (int i = 0; i < kDims; ++i) {
    n->lo[i] = kInf;
    n->hi[i] = -kInf;
  }
}

inline std::uint32_t size_of(const Node* n) {
  return n != nullptr ? n->size : 0U;
}

/// Marks the whole subtree of n deleted, lazily: only n is written ([ikd] "TreeDeleted" label).
inline void mark_tree_deleted(Node* n) {
  n->tree_deleted = true;
  n->point_deleted = true;
  n->invalid = n->size;
  set_empty_box(n);
}

/// Hands a pending lazy deletion of n down to its children ([ikd] Alg. 3 "Pushdown").
inline void pushdown(Node* n) {
  if (!n->tree_deleted) {
    return;
  }
  for (Node* c : {n->left, n->right}) {
    if (c != nullptr && !c->tree_deleted) {
      mark_tree_deleted(c);
    }
  }
}

/// Recomputes size, deleted count, labels and box of n from its (accurate) children
/// ([ikd] Alg. 3 "Pullup").
inline void pullup(Node* n) {
  std::uint32_t size = 1;
  std::uint32_t invalid = n->point_deleted ? 1U : 0U;
  for (int i = 0; i < kDims; ++i) {
    n->lo[i] = n->point_deleted ? kInf : n->p[i];
    n->hi[i] = n->point_deleted ? -kInf : n->p[i];
  }
  for (const Node* c : {n->left, n->right}) {
    if (c == nullptr) {
      continue;
    }
    size += c->size;
    invalid += c->invalid;
    for (int i = 0; i < kDims; ++i) {
      n->lo[i] = std::min(n->lo[i], c->lo[i]);
      n->hi[i] = std::max(n->hi[i], c->hi[i]);
    }
  }
  n->size = size;
  n->invalid = invalid;
  n->tree_deleted = invalid == size;
}

/// Appends the valid points of an accurate subtree.
void collect_valid(const Node* n, std::vector<Point>& out) {
  if (n == nullptr || n->tree_deleted) {
    return;
  }
  if (!n->point_deleted) {
    out.emplace_back(n->p[0], n->p[1], n->p[2]);
  }
  collect_valid(n->left, out);
  collect_valid(n->right, out);
}

/// Nodes collect_subtree() looks ahead in its queue to prefetch.
constexpr std::size_t kCollectPrefetchDistance = 48;

/// collect_valid() for a rebuild, which also needs the subtree's nodes. Fills `nodes` with every
/// node of the subtree at `root` (accurate: no lazy label above it), those under a lazy label
/// included, and `points` with its valid points, both breadth-first; point_slots[i] is the
/// position points[i] has in collect_valid()'s order (pre-order), see permute_to_preorder().
/// Breadth-first, the nodes to visit are known well ahead, so they are prefetched: a subtree
/// rebuilt in the background is tens of thousands of nodes scattered over the pool, and a
/// depth-first walk waits for one cache miss per node. The pre-order positions follow from the
/// valid counts (size - invalid) of the accurate nodes: a node's left child starts right after
/// the node's own point, its right child after the left child's valid points. The loop has no
/// data-dependent branches (whether a child exists or a point is valid is a coin flip for the
/// branch predictor). `node_slots` is scratch.
void collect_subtree(Node* root, std::vector<Point>& points,
                     std::vector<std::uint32_t>& point_slots, std::vector<Node*>& nodes,
                     std::vector<std::uint32_t>& node_slots) {
  // Slot of a node under a lazy label (no points), and of a right child whose position waits
  // for its left sibling (queued just before it) to be visited.
  constexpr std::uint32_t kStale = std::numeric_limits<std::uint32_t>::max();
  constexpr std::uint32_t kAfterSibling = kStale - 1;
  const std::size_t valid = root->size - root->invalid;
  // One spare element each: children and points are written before the count says whether
  // they exist.
  nodes.resize(std::size_t{root->size} + 2);
  node_slots.resize(std::size_t{root->size} + 2);
  points.resize(valid + 1);
  point_slots.resize(valid + 1);
  Node** queue = nodes.data();
  std::uint32_t* qslot = node_slots.data();
  queue[0] = root;
  qslot[0] = 0;
  std::size_t tail = 1;
  std::size_t out = 0;
  for (std::size_t q = 0; q < tail; ++q) {
    if (q + kCollectPrefetchDistance < tail) {
      __builtin_prefetch(queue[q + kCollectPrefetchDistance]);
    }
    const Node* n = queue[q];
    std::uint32_t slot = qslot[q];
    if (q + 1 < tail && qslot[q + 1] == kAfterSibling) {
      qslot[q + 1] = slot + (n->size - n->invalid);  // 0 for a tree_deleted node
    }
    const bool stale = slot == kStale || n->tree_deleted;
    const bool emit = !stale && !n->point_deleted;
    points[out] = Point(n->p[0], n->p[1], n->p[2]);
    point_slots[out] = slot;
    out += emit ? 1U : 0U;
    slot += emit ? 1U : 0U;
    Node* left = n->left;
    Node* right = n->right;
    queue[tail] = left;
    qslot[tail] = stale ? kStale : slot;
    tail += left != nullptr ? 1U : 0U;
    queue[tail] = right;
    qslot[tail] = stale ? kStale : (left != nullptr ? kAfterSibling : slot);
    tail += right != nullptr ? 1U : 0U;
  }
  nodes.resize(tail);
  points.resize(out);
  point_slots.resize(out);
}

/// Puts the points collect_subtree() gave into collect_valid()'s order, in place (point_slots
/// is consumed): the rebuilt tree must be the one a rebuild from that order gives, since
/// order_range() splits equal coordinates by their order.
void permute_to_preorder(std::vector<Point>& points, std::vector<std::uint32_t>& point_slots) {
  for (std::uint32_t i = 0; i < point_slots.size(); ++i) {
    while (point_slots[i] != i) {
      const std::uint32_t j = point_slots[i];
      std::swap(points[i], points[j]);
      std::swap(point_slots[i], point_slots[j]);
    }
  }
}

/// First half of [ikd] Alg. 1 "Build": permutes [begin, end) into the implicit layout of a
/// balanced tree (median split on the axis of largest spread; the range's node is its middle
/// element, begin + (end - begin) / 2, its subtrees the halves either side) and stores each
/// node's split axis at the same offset in `axes` (axes[0] belongs to *base). Touches nothing but
/// the points and the axes, so a background rebuild runs it on the executor's lane; link_range()
/// turns the layout into nodes.
void order_range(Point* base, Point* begin, Point* end, std::uint8_t* axes) {
  if (end - begin <= 1) {
    if (begin != end) {
      axes[begin - base] = 0;
    }
    return;
  }
  float lo[kDims] = {kInf, kInf, kInf};
  float hi[kDims] = {-kInf, -kInf, -kInf};
  for (const Point* it = begin; it != end; ++it) {
    for (int i = 0; i < kDims; ++i) {
      lo[i] = std::min(lo[i], (*it)[i]);
      hi[i] = std::max(hi[i], (*it)[i]);
    }
  }
  int axis = 0;
  for (int i = 1; i < kDims; ++i) {
    if (hi[i] - lo[i] > hi[axis] - lo[axis]) {
      axis = i;
    }
  }
  Point* mid = begin + (end - begin) / 2;
  std::nth_element(begin, mid, end,
                   [axis](const Point& a, const Point& b) { return a[axis] < b[axis]; });
  axes[mid - base] = static_cast<std::uint8_t>(axis);
  order_range(base, begin, mid, axes);
  order_range(base, mid + 1, end, axes);
}

/// Chunked node pool with an intrusive free list (a free node's `left` links the next one), so
/// releasing never allocates; chunks never move, so node pointers stay valid. Chunk memory is
/// left uninitialised: pages of a reserved but unused chunk are never touched, so a large
/// reservation costs address space, not resident memory.
class NodePool {
 public:
  static constexpr std::size_t kChunkNodes = 8192;
  /// Chunk slots reserved at construction: growing by a chunk allocates only the chunk.
  static constexpr std::size_t kReservedChunks = 512;

  /// A change of membership of a node set: `node` joins it (member) or leaves it.
  struct Membership {
    Node* node;
    bool member;
  };

  NodePool() {
    chunks_.reserve(kReservedChunks);
    by_address_.reserve(kReservedChunks);
  }

  /// Makes room for `nodes` nodes in total (one chunk for the shortfall).
  void reserve(std::size_t nodes) {
    if (nodes > capacity_) add_chunk(nodes - capacity_);
  }

  Node* allocate() {
    if (free_head_ != nullptr) {
      Node* n = free_head_;
      free_head_ = n->left;
      --free_count_;
      return n;
    }
    for (;;) {
      if (chunk_ < chunks_.size()) {
        Chunk& c = chunks_[chunk_];
        if (used_ < c.size) {
          ++bumped_;
          return &c.nodes[used_++];
        }
        ++chunk_;
        used_ = 0;
        continue;
      }
      add_chunk(kChunkNodes);
    }
  }
  /// Puts n on the free list; the last node released is the first handed out again.
  void release(Node* n) {
    n->left = free_head_;
    free_head_ = n;
    ++free_count_;
  }
  /// Forgets every node (the tree must be dropped too); chunks are kept for reuse.
  void reset() {
    free_head_ = nullptr;
    free_count_ = 0;
    chunk_ = 0;
    used_ = 0;
    bumped_ = 0;
  }
  std::size_t free_count() const { return free_count_; }
  std::size_t capacity() const { return capacity_; }
  std::size_t in_use() const { return bumped_ - free_count_; }
  /// Nodes ever handed out by the bump allocator since reset(): the pool's high-water mark (the
  /// nodes whose memory has been touched).
  std::size_t touched() const { return bumped_; }
  std::size_t bytes() const {
    return capacity_ * sizeof(Node) + chunks_.capacity() * sizeof(Chunk) +
           by_address_.capacity() * sizeof(std::size_t) + marks_.capacity() * sizeof(std::uint64_t);
  }

  /// Makes room for a sort_by_position() over a pool of up to `nodes` touched nodes.
  void reserve_marks(std::size_t nodes) { marks_.reserve(nodes / kMarkBits + 1); }

  /// Replaces `nodes` (distinct nodes handed out by this pool) by the same set with `changes`
  /// applied in order, sorted by position in the pool (ascending address within a chunk, chunks
  /// in the order they were added). O(nodes + changes + touched() / 64), no comparison sort: one
  /// bit per touched node.
  void sort_by_position(std::vector<Node*>& nodes, std::span<const Membership> changes) {
    marks_.assign(bumped_ / kMarkBits + 1, 0);
    for (const Node* n : nodes) {
      const std::size_t i = index_of(n);
      marks_[i / kMarkBits] |= std::uint64_t{1} << (i % kMarkBits);
    }
    for (const Membership& m : changes) {
      const std::size_t i = index_of(m.node);
      const std::uint64_t bit = std::uint64_t{1} << (i % kMarkBits);
      marks_[i / kMarkBits] = m.member ? marks_[i / kMarkBits] | bit : marks_[i / kMarkBits] & ~bit;
    }
    nodes.clear();
    std::size_t c = 0;
    for (std::size_t w = 0; w < marks_.size(); ++w) {
      for (std::uint64_t bits = marks_[w]; bits != 0; bits &= bits - 1) {
        const std::size_t i = w * kMarkBits + static_cast<std::size_t>(std::countr_zero(bits));
        while (i >= chunks_[c].first + chunks_[c].size) {
          ++c;
        }
        nodes.push_back(&chunks_[c].nodes[i - chunks_[c].first]);
      }
    }
  }

 private:
  static constexpr std::size_t kMarkBits = 64;

  struct Chunk {
    std::unique_ptr<Node[]> nodes;
    std::size_t size;
    std::size_t first;  ///< position (see index_of) of nodes[0]
  };
  void add_chunk(std::size_t nodes) {
    chunks_.push_back(Chunk{std::make_unique_for_overwrite<Node[]>(nodes), nodes, capacity_});
    capacity_ += nodes;
    const auto lower = [this](std::size_t a, std::size_t b) {
      return std::less<const Node*>{}(chunks_[a].nodes.get(), chunks_[b].nodes.get());
    };
    by_address_.insert(
        std::upper_bound(by_address_.begin(), by_address_.end(), chunks_.size() - 1, lower),
        chunks_.size() - 1);
  }
  /// Position of a node handed out by this pool: the nodes of all earlier chunks plus its offset
  /// in its chunk. The bump allocator hands positions out in increasing order, so the touched
  /// nodes are exactly the positions below touched().
  std::size_t index_of(const Node* n) const {
    // The last chunk (by address) that starts at or below n holds it.
    const auto it = std::upper_bound(by_address_.begin(), by_address_.end(), n,
                                     [this](const Node* p, std::size_t c) {
                                       return std::less<const Node*>{}(p, chunks_[c].nodes.get());
                                     });
    const Chunk& c = chunks_[*(it - 1)];
    return c.first + static_cast<std::size_t>(n - c.nodes.get());
  }

  std::vector<Chunk> chunks_;
  std::vector<std::size_t> by_address_;  ///< chunk indices sorted by chunk address
  std::vector<std::uint64_t> marks_;     ///< sort_by_position's bit per touched node
  std::size_t capacity_ = 0;             ///< nodes in all chunks
  std::size_t chunk_ = 0;                ///< chunk being bump-allocated
  std::size_t used_ = 0;                 ///< nodes handed out from chunks_[chunk_]
  std::size_t bumped_ = 0;               ///< nodes handed out by the bump allocator since reset()
  Node* free_head_ = nullptr;
  std::size_t free_count_ = 0;
};

/// Where link_range() takes its nodes from: the given ones in order (a rebuilt subtree's own
/// nodes, sorted by address), then the pool.
struct NodeSource {
  Node* const* next;
  Node* const* end;
  NodePool* pool;

  Node* take() { return next != end ? *next++ : pool->allocate(); }
};

/// Second half of [ikd] Alg. 1 "Build": links the layout order_range() left in [begin, end) into
/// nodes taken from `src` in pre-order (with nodes in increasing address order, a parent and its
/// left child are neighbours in memory), boxes and sizes filled bottom-up. The tree equals the
/// one a median-split build gives.
Node* link_range(const Point* base, const Point* begin, const Point* end, const std::uint8_t* axes,
                 NodeSource& src) {
  if (begin == end) {
    return nullptr;
  }
  const Point* mid = begin + (end - begin) / 2;
  Node* n = src.take();
  for (int i = 0; i < kDims; ++i) {
    n->p[i] = (*mid)[i];
  }
  n->axis = axes[mid - base];
  n->point_deleted = false;
  n->tree_deleted = false;
  n->on_rebuild_path = false;
  n->left = link_range(base, begin, mid, axes, src);
  n->right = link_range(base, mid + 1, end, axes, src);
  pullup(n);
  return n;
}

/// order_range() over all of `points` (permuted), their split axes in `axes` (resized).
void order_points(std::vector<Point>& points, std::vector<std::uint8_t>& axes) {
  axes.resize(points.size());
  Point* b = points.data();
  order_range(b, b, b + points.size(), axes.data());
}

using VoxelKey = map_voxel::Key;

VoxelKey voxel_key(const float* p, double side) {
  return map_voxel::key_of(p, side);
}

Box voxel_search_box(const VoxelKey& key, double side) {
  return to_box(map_voxel::search_box(key, side));
}

/// k-NN result kept sorted in the caller's output arrays.
struct KnnState {
  float q[kDims];
  std::size_t k;
  std::size_t count;
  /// Strict bound: a point (or a box) can still enter the result iff its squared distance is
  /// below it. While fewer than k are found it is just above max_dist^2 (max_dist is inclusive).
  float bound;
  float* sq;
  Point* pts;

  void push(float d2, const float* p) {
    insert_sorted_top_k(sq, pts, count, k, d2, Point(p[0], p[1], p[2]));
    if (count == k) {
      bound = sq[k - 1];
    }
  }

  void offer(const Node* n) {
    if (!n->point_deleted) {
      const float d2 = sq_dist(n->p, q);
      if (d2 < bound) {
        push(d2, n->p);
      }
    }
  }
};

/// Depth of the explicit stack of deferred far children; deeper trees fall back to recursion.
constexpr int kKnnStackDepth = 96;

/// Walks the near side of every split down to a leaf, deferring far children with the distance
/// to their split plane as a lower bound; a visited subtree is pruned by its own box. Left
/// subtrees hold points <= the split coordinate, right ones >= it.
void knn_search(const Node* start, KnnState& s) {
  struct Deferred {
    const Node* node;
    float lower_bound;
  };
  std::array<Deferred, kKnnStackDepth> stack;
  int top = 0;
  const Node* n = start;
  float lower_bound = 0.0F;
  for (;;) {
    if (n != nullptr && lower_bound < s.bound) {
      // Both children are requested now, while the box test runs: the descent is a chain of
      // dependent loads and most of the search time is spent waiting for the next node.
      __builtin_prefetch(n->left);
      __builtin_prefetch(n->right);
      if (n->left == nullptr && n->right == nullptr) {
        // A leaf's box is its point (or empty), so the box test would repeat the point test.
        s.offer(n);
      } else if (box_sq_dist(n, s.q) < s.bound) {
        s.offer(n);
        const float diff = s.q[n->axis] - n->p[n->axis];
        // Both children loaded first so that the (unpredictable) side choice is a select.
        const Node* left = n->left;
        const Node* right = n->right;
        const bool query_left = diff < 0.0F;
        const Node* near_child = query_left ? left : right;
        const Node* far_child = query_left ? right : left;
        if (far_child != nullptr && diff * diff < s.bound) {
          if (top < kKnnStackDepth) {
            stack[static_cast<std::size_t>(top++)] = {far_child, diff * diff};
          } else {
            knn_search(far_child, s);
          }
        }
        n = near_child;
        lower_bound = 0.0F;
        continue;
      }
    }
    if (top == 0) {
      return;
    }
    const Deferred& d = stack[static_cast<std::size_t>(--top)];
    n = d.node;
    lower_bound = d.lower_bound;
  }
}

void radius_rec(const Node* n, const float* c, float r2, std::vector<Point>& out) {
  if (box_sq_dist(n, c) > r2) {
    return;
  }
  if (!n->point_deleted && sq_dist(n->p, c) <= r2) {
    out.emplace_back(n->p[0], n->p[1], n->p[2]);
  }
  const float diff = c[n->axis] - n->p[n->axis];
  const bool both = diff * diff <= r2;
  if (n->left != nullptr && (diff < 0.0F || both)) {
    radius_rec(n->left, c, r2, out);
  }
  if (n->right != nullptr && (diff >= 0.0F || both)) {
    radius_rec(n->right, c, r2, out);
  }
}

/// Valid points inside `box` that satisfy `pred`; with allow_contains, subtrees whose box lies
/// inside `box` are taken whole (pred must then be "inside box").
template <class Pred>
void search_rec(const Node* n, const Box& box, const Pred& pred, bool allow_contains,
                std::vector<Point>& out) {
  if (n == nullptr || !intersects(n, box)) {
    return;
  }
  if (allow_contains && contains(box, n)) {
    collect_valid(n, out);
    return;
  }
  if (!n->point_deleted && pred(n->p)) {
    out.emplace_back(n->p[0], n->p[1], n->p[2]);
  }
  if (box.lo[n->axis] <= n->p[n->axis]) {
    search_rec(n->left, box, pred, allow_contains, out);
  }
  if (box.hi[n->axis] >= n->p[n->axis]) {
    search_rec(n->right, box, pred, allow_contains, out);
  }
}

std::size_t depth_of(const Node* n) {
  if (n == nullptr) {
    return 0;
  }
  return 1 + std::max(depth_of(n->left), depth_of(n->right));
}

std::string fmt_node(const Node* n) {
  return "node at (" + std::to_string(n->p[0]) + ", " + std::to_string(n->p[1]) + ", " +
         std::to_string(n->p[2]) + ")";
}

}  // namespace

struct IkdTree::Impl {
  enum class OpKind : std::uint8_t { kInsert, kDeleteBox, kDeletePoint, kDeleteVoxel };
  /// A primitive update logged while a background rebuild runs ([ikd] Sec. III-C,
  /// "operation logger"); replayed onto the rebuilt subtree before the swap.
  struct Op {
    OpKind kind;
    Point p;
    Box box;
    VoxelKey key;
  };
  /// kHeld: started while hold_background_rebuilds_for_testing() held it, not yet posted;
  /// kPending: posted to the executor's background lane; kDone: ordered, waiting for the swap.
  enum class JobState : std::uint8_t { kIdle, kHeld, kPending, kDone };

  /// The rebuild job the tree posts to its executor's background lane.
  struct RebuildTask final : BackgroundTask {
    explicit RebuildTask(Impl& m) : impl(m) {}
    void run() noexcept override { impl.run_job(); }
    Impl& impl;
  };

  /// The reservation covers the nodes and every buffer that grows with the tree (a rebuild of the
  /// whole tree collects every point); capacities survive the swaps with the job.
  Impl(const IkdTreeConfig& c, Executor& e) : cfg(c), executor(&e), task(*this) {
    pool.reserve(c.reserve_nodes);
    flat_buf.reserve(c.reserve_nodes);
    axes_buf.reserve(c.reserve_nodes);
    bg_points.reserve(c.reserve_nodes);
    bg_axes.reserve(c.reserve_nodes);
    bg_nodes.reserve(c.reserve_nodes);
    bg_point_slots.reserve(c.reserve_nodes);
    job_point_slots.reserve(c.reserve_nodes);
    rebuild_nodes.reserve(c.reserve_nodes);
    flat_slots.reserve(c.reserve_nodes);
    node_slots.reserve(c.reserve_nodes);
    pool.reserve_marks(c.reserve_nodes);
    path.reserve(kReservedDepth);
    bg_path.reserve(kReservedDepth);
    bg_log.reserve(c.reserve_nodes > 0 ? kReservedLogOps : 0);
    bg_changes.reserve(c.reserve_nodes > 0 ? kReservedLogOps : 0);
  }

  /// A job posted to the lane refers to this tree: wait until it has run (it cannot be taken
  /// back; it is one subtree's ordering, bounded work).
  ~Impl() {
    std::unique_lock lock(mtx);
    cv.wait(lock, [this] { return job_state != JobState::kPending; });
  }

  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  IkdTreeConfig cfg;
  Executor* executor;  ///< runs the background rebuilds (never null)
  RebuildTask task;
  Node* root = nullptr;
  NodePool pool;
  std::vector<Point> flat_buf;
  std::vector<Point> voxel_buf;
  std::vector<std::uint8_t> axes_buf;     ///< split axes of an in-place build (order_range)
  std::vector<std::uint32_t> flat_slots;  ///< pre-order positions of flat_buf (collect_subtree)
  std::vector<Node*> rebuild_nodes;       ///< nodes of the subtree an in-place rebuild replaces
  std::vector<std::uint32_t> node_slots;  ///< collect_subtree scratch
  std::vector<Node*> path;  ///< ancestors of the node the current recursion is at, root first
  bool replaying = false;
  std::uint64_t version = 0;  ///< see IkdTree::version()
  /// Points of a hinted batch whose voxel the hints proved empty, or proved to hold one point
  /// farther from the centre (add_points_downsampled).
  std::vector<map_voxel::HintedCandidate> plain_buf;
  std::vector<std::size_t> full_buf;
  std::size_t rebuilds_in_place = 0;
  std::size_t rebuilds_background = 0;
  std::size_t replayed_ops = 0;

  // Background rebuild, caller's thread only.
  bool bg_active = false;
  Node* bg_root = nullptr;     ///< root of the old subtree being rebuilt
  Node** bg_slot = nullptr;    ///< the link that holds bg_root (parent's child or root)
  std::vector<Node*> bg_path;  ///< ancestors of bg_root, root first
  std::vector<Op> bg_log;
  std::vector<Point> bg_points;
  std::vector<std::uint8_t> bg_axes;
  /// Every node of the old subtree when the rebuild started; with bg_changes (nodes that joined
  /// or left it since, in order) the nodes it holds at the swap, which the rebuilt subtree reuses
  /// without walking the old one again.
  std::vector<Node*> bg_nodes;
  std::vector<NodePool::Membership> bg_changes;
  std::vector<std::uint32_t> bg_point_slots;  ///< pre-order positions of bg_points
  bool inserting_below_bg_root = false;       ///< insert_rec has passed bg_root

  bool hold = false;      ///< test hook: a job started meanwhile is not posted (kHeld)
  bool job_held = false;  ///< job_state is kHeld (this thread's copy, read without the lock)

  // Shared with the job on the executor's lane; guarded by mtx (the job_* buffers belong to the
  // job from the post until it sets kDone).
  std::mutex mtx;
  std::condition_variable cv;
  JobState job_state = JobState::kIdle;
  std::vector<Point> job_points;
  std::vector<std::uint32_t> job_point_slots;
  std::vector<std::uint8_t> job_axes;

  // ---- criteria and rebuilds ------------------------------------------------------------------

  /// [ikd] Eq. 1 (alpha_bal, beyond a median split) or Eq. 2 (alpha_del) violated.
  bool violates(const Node* n) const { return violates(n, size_of(n->left), size_of(n->right)); }

  /// Same, with the children's sizes given (saves touching a child's cache line).
  bool violates(const Node* n, std::uint32_t left_size, std::uint32_t right_size) const {
    if (n->size < cfg.min_check_size) {
      return false;
    }
    const std::uint32_t larger = std::max(left_size, right_size);
    if (larger > n->size / 2 &&
        static_cast<float>(larger) > cfg.alpha_bal * static_cast<float>(n->size - 1)) {
      return true;
    }
    return static_cast<float>(n->invalid) > cfg.alpha_del * static_cast<float>(n->size);
  }

  /// Links `points` (laid out by order_range, split axes in `axes`) into `nodes` (a replaced
  /// subtree's nodes, sorted by address, so that the new subtree lies in memory in pre-order)
  /// and, if they do not suffice, nodes from the pool. The nodes left over go back to the pool,
  /// the highest address first, so that it hands them out again in increasing order; with
  /// `log_leaving` they are logged in bg_changes as leaving the subtree under background rebuild.
  Node* link_into(const std::vector<Point>& points, const std::vector<std::uint8_t>& axes,
                  std::span<Node* const> nodes, bool log_leaving) {
    NodeSource src{nodes.data(), nodes.data() + nodes.size(), &pool};
    const Point* b = points.data();
    Node* sub = link_range(b, b, b + points.size(), axes.data(), src);
    for (Node* const* it = src.end; it != src.next;) {
      Node* n = *--it;
      if (log_leaving) {
        bg_changes.push_back({n, false});
      }
      pool.release(n);
    }
    return sub;
  }

  /// Sorts the nodes of a replaced subtree by address (by pool position when there are many).
  void sort_nodes(std::vector<Node*>& nodes) {
    if (nodes.size() >= kSortByPositionMinNodes) {
      pool.sort_by_position(nodes, {});
    } else {
      std::sort(nodes.begin(), nodes.end(), std::less<Node*>{});
    }
  }

  /// Rebuilds the subtree at `slot` from its valid points into its own nodes. `inside`: the
  /// subtree lies inside the one being rebuilt in the background.
  void rebuild_in_place(Node*& slot, bool inside) {
    collect_subtree(slot, flat_buf, flat_slots, rebuild_nodes, node_slots);
    permute_to_preorder(flat_buf, flat_slots);
    sort_nodes(rebuild_nodes);
    order_points(flat_buf, axes_buf);
    slot = link_into(flat_buf, axes_buf, rebuild_nodes, inside);
    ++rebuilds_in_place;
  }

  /// Rebuilds the subtree at `slot` (which violates a criterion) in place or in the background,
  /// or leaves it when it belongs to the subtree being rebuilt in the background.
  /// Precondition: `path` holds the ancestors of *slot.
  void maybe_rebuild(Node*& slot) {
    Node* c = slot;
    if (c == nullptr) {
      return;
    }
    const bool large = c->size >= cfg.background_rebuild_min_size;
    bool inside = false;
    if (bg_active) {
      if (c->on_rebuild_path) {
        return;  // the subtree being rebuilt, or one of its ancestors
      }
      inside = std::find(path.begin(), path.end(), bg_root) != path.end();
      if (inside && large) {
        return;  // will be replaced by the background result anyway
      }
    }
    if (cfg.background_rebuild && large && !bg_active && !replaying && c->invalid < c->size) {
      start_background(slot);
      return;
    }
    rebuild_in_place(slot, inside);
  }

  /// Hands the valid points of *slot to a job on the executor's background lane, which puts them
  /// in pre-order and orders them (order_range); the old subtree stays live until
  /// finish_background() links the result into its nodes, so a background rebuild needs no pool
  /// nodes beyond the tree's own ([ikd] Alg. 4 "ParRebuild" with the node creation moved to the
  /// swap: the pool's high-water mark is the tree's largest size, not the tree plus a copy of the
  /// rebuilt subtree). The old subtree's nodes are collected here, in the same walk as its
  /// points; the writes until the swap log the nodes that join or leave it (bg_changes), so the
  /// swap walks no tree.
  void start_background(Node*& slot) {
    Node* c = slot;
    collect_subtree(c, bg_points, bg_point_slots, bg_nodes, node_slots);
    bg_changes.clear();
    bg_axes.resize(bg_points.size());
    bg_active = true;
    bg_root = c;
    bg_slot = &slot;
    bg_path.assign(path.begin(), path.end());
    c->on_rebuild_path = true;
    for (Node* a : bg_path) {
      a->on_rebuild_path = true;
    }
    bg_log.clear();
    {
      const std::lock_guard lock(mtx);
      job_points.swap(bg_points);
      job_point_slots.swap(bg_point_slots);
      job_axes.swap(bg_axes);
      job_state = JobState::kHeld;
    }
    job_held = true;
    if (!hold) {
      post_job();
    }
  }

  /// Posts the held job to the executor's lane (an inline executor runs it here).
  void post_job() {
    job_held = false;
    {
      const std::lock_guard lock(mtx);
      job_state = JobState::kPending;
    }
    executor->post(task);
  }

  /// The job, on the executor's lane. kDone is set and notified under the lock, so the tree (and
  /// this task) may be destroyed as soon as a waiter sees it.
  void run_job() noexcept {
    permute_to_preorder(job_points, job_point_slots);
    order_points(job_points, job_axes);  // axes already sized by start_background: no allocation
    const std::lock_guard lock(mtx);
    job_state = JobState::kDone;
    cv.notify_all();
  }

  /// Swaps in a finished background rebuild; with `wait`, blocks until it is finished (posting
  /// a held job first).
  void poll_background(bool wait) {
    if (!bg_active) {
      return;
    }
    if (wait && job_held) {
      post_job();
    }
    {
      std::unique_lock lock(mtx);
      if (wait) {
        cv.wait(lock, [this] { return job_state == JobState::kDone; });
      } else if (cfg.swap_only_on_sync || job_state != JobState::kDone) {
        return;
      }
      job_state = JobState::kIdle;
      bg_points.swap(job_points);
      bg_axes.swap(job_axes);
    }
    finish_background();
  }

  /// Links the background job's ordered points into the old subtree's nodes (the ones collected at
  /// the start with bg_changes applied, sorted by address; those left over go back to the pool),
  /// replays the logged operations onto the rebuilt subtree, swaps it in and refreshes the
  /// ancestors ([ikd] Alg. 4, "ParRebuild", last steps).
  void finish_background() {
    bg_active = false;
    // Lazy labels of the ancestors reach the old subtree before its nodes are reused, never a
    // node of the rebuilt one.
    for (Node* a : bg_path) {
      pushdown(a);
    }
    pool.sort_by_position(bg_nodes, bg_changes);
    bg_changes.clear();
    Node* sub = link_into(bg_points, bg_axes, bg_nodes, false);
    replaying = true;
    path.clear();
    for (const Op& op : bg_log) {
      apply_op(sub, op);
    }
    replaying = false;
    replayed_ops += bg_log.size();
    bg_log.clear();
    *bg_slot = sub;
    for (Node* a : bg_path) {
      a->on_rebuild_path = false;
    }
    for (auto it = bg_path.rbegin(); it != bg_path.rend(); ++it) {
      pullup(*it);
    }
    bg_root = nullptr;
    bg_slot = nullptr;
    bg_path.clear();
    ++rebuilds_background;
  }

  // ---- updates ------------------------------------------------------------------------------

  Node* new_leaf(const float* p) {
    Node* n = pool.allocate();
    for (int i = 0; i < kDims; ++i) {
      n->lo[i] = p[i];
      n->hi[i] = p[i];
      n->p[i] = p[i];
    }
    n->axis = 0;
    n->point_deleted = false;
    n->tree_deleted = false;
    n->on_rebuild_path = false;
    n->left = nullptr;
    n->right = nullptr;
    n->size = 1;
    n->invalid = 0;
    return n;
  }

  struct InsertResult {
    bool violates;      ///< the subtree at the slot violates a criterion
    bool restructured;  ///< a rebuild below changed subtree sizes (ancestors need a full pullup)
  };

  /// [ikd] Alg. 2. Violating children are rebuilt here unless this node violates too (then the
  /// topmost violating node on the path is rebuilt by its parent). Without a rebuild below, the
  /// node is updated from the new point alone, so the sibling subtree is never touched.
  InsertResult insert_rec(Node*& slot, const float* p) {
    Node* n = slot;
    if (n == nullptr) {
      slot = new_leaf(p);
      if (inserting_below_bg_root) {
        bg_changes.push_back({slot, true});
      }
      return {false, false};
    }
    const bool at_bg_root = bg_active && n == bg_root;
    if (at_bg_root) {
      bg_log.push_back(Op{OpKind::kInsert, Point(p[0], p[1], p[2]), Box{}, VoxelKey{}});
      inserting_below_bg_root = true;
    }
    pushdown(n);
    path.push_back(n);
    Node*& child = p[n->axis] < n->p[n->axis] ? n->left : n->right;
    const InsertResult below = insert_rec(child, p);
    if (at_bg_root) {
      inserting_below_bg_root = false;
    }
    bool restructured = below.restructured;
    if (restructured) {
      pullup(n);
    } else {
      ++n->size;
      for (int i = 0; i < kDims; ++i) {
        n->lo[i] = std::min(n->lo[i], p[i]);
        n->hi[i] = std::max(n->hi[i], p[i]);
      }
      n->tree_deleted = false;
    }
    const std::uint32_t child_size = child->size;
    const bool v = violates(n, child_size, n->size - 1 - child_size);
    if (below.violates && !v) {
      maybe_rebuild(child);
      pullup(n);
      restructured = true;
    }
    path.pop_back();
    return {v, restructured};
  }

  void insert_at(Node*& slot, const float* p) {
    if (insert_rec(slot, p).violates) {
      maybe_rebuild(slot);
    }
  }

  /// [ikd] Alg. 3: deletes valid points in `search` that satisfy `pred`; a subtree whose box lies
  /// inside *shortcut is marked deleted whole. Returns whether the subtree now violates.
  template <class Pred>
  bool delete_rec(Node*& slot, const Box& search, const Box* shortcut, const Pred& pred,
                  std::size_t& count) {
    Node* n = slot;
    if (n == nullptr || !intersects(n, search)) {
      return false;
    }
    if (shortcut != nullptr && contains(*shortcut, n)) {
      count += n->size - n->invalid;
      mark_tree_deleted(n);
      return violates(n);
    }
    path.push_back(n);
    if (!n->point_deleted && pred(n->p)) {
      n->point_deleted = true;
      ++count;
    }
    // Left subtrees hold points <= the split coordinate, right ones >= it.
    const bool left_violates =
        search.lo[n->axis] <= n->p[n->axis] && delete_rec(n->left, search, shortcut, pred, count);
    const bool right_violates =
        search.hi[n->axis] >= n->p[n->axis] && delete_rec(n->right, search, shortcut, pred, count);
    pullup(n);
    const bool v = violates(n);
    if (!v && (left_violates || right_violates)) {
      if (left_violates) {
        maybe_rebuild(n->left);
      }
      if (right_violates) {
        maybe_rebuild(n->right);
      }
      pullup(n);
    }
    path.pop_back();
    return v;
  }

  template <class Pred>
  std::size_t delete_at(Node*& slot, const Box& search, const Box* shortcut, const Pred& pred) {
    std::size_t count = 0;
    if (delete_rec(slot, search, shortcut, pred, count)) {
      maybe_rebuild(slot);
    }
    return count;
  }

  std::size_t delete_box_at(Node*& slot, const Box& box) {
    return delete_at(slot, box, &box, [&box](const float* q) { return in_box(box, q); });
  }

  std::size_t delete_point_at(Node*& slot, const float* p) {
    const Box box = point_box(p);
    return delete_at(slot, box, &box,
                     [p](const float* q) { return q[0] == p[0] && q[1] == p[1] && q[2] == p[2]; });
  }

  std::size_t delete_voxel_at(Node*& slot, const VoxelKey& key, const Box& search) {
    const double side = cfg.downsample_side_m;
    return delete_at(slot, search, nullptr, [&key, &search, side](const float* q) {
      return in_box(search, q) && voxel_key(q, side) == key;
    });
  }

  void apply_op(Node*& slot, const Op& op) {
    switch (op.kind) {
      case OpKind::kInsert:
        insert_at(slot, op.p.data());
        break;
      case OpKind::kDeleteBox:
        delete_box_at(slot, op.box);
        break;
      case OpKind::kDeletePoint:
        delete_point_at(slot, op.p.data());
        break;
      case OpKind::kDeleteVoxel:
        delete_voxel_at(slot, op.key, op.box);
        break;
    }
  }

  /// Logs a delete whose region may touch the subtree under background rebuild. The stored box
  /// of bg_root can only be larger than the truth (stale under a lazy label), so this never
  /// misses one; a logged delete that touches nothing is harmless.
  void log_delete(OpKind kind, const Point& p, const Box& box, const VoxelKey& key) {
    if (bg_active && intersects(bg_root, box)) {
      bg_log.push_back(Op{kind, p, box, key});
    }
  }

  void insert_point(const float* p) { insert_at(root, p); }

  /// On-tree downsampling of [ikd] Sec. III-B. Returns whether p itself was added.
  bool downsample_insert(const Point& pt) {
    const double side = cfg.downsample_side_m;
    const VoxelKey key = voxel_key(pt.data(), side);
    const Box search = voxel_search_box(key, side);
    voxel_buf.clear();
    search_rec(
        root, search,
        [&key, &search, side](const float* q) {
          return in_box(search, q) && voxel_key(q, side) == key;
        },
        false, voxel_buf);
    const double d_new = map_voxel::centre_sq_dist(pt.data(), key, side);
    if (!voxel_buf.empty()) {
      double d_best = 0.0;
      const Point kept = voxel_buf[map_voxel::nearest_to_centre(voxel_buf, key, side, d_best)];
      const bool new_wins = d_new < d_best;
      if (!new_wins && voxel_buf.size() == 1) {
        return false;
      }
      log_delete(OpKind::kDeleteVoxel, Point::Zero(), search, key);
      delete_voxel_at(root, key, search);
      if (!new_wins) {
        insert_point(kept.data());
        return false;
      }
    }
    insert_point(pt.data());
    return true;
  }

  // ---- checks -------------------------------------------------------------------------------

  struct Summary {
    std::size_t size = 0;
    std::size_t invalid = 0;
    Box valid{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
    Box all{{kInf, kInf, kInf}, {-kInf, -kInf, -kInf}};
  };

  static void grow(Box& b, const float* p) {
    for (int i = 0; i < kDims; ++i) {
      b.lo[i] = std::min(b.lo[i], p[i]);
      b.hi[i] = std::max(b.hi[i], p[i]);
    }
  }
  static void grow(Box& b, const Box& o) {
    for (int i = 0; i < kDims; ++i) {
      b.lo[i] = std::min(b.lo[i], o.lo[i]);
      b.hi[i] = std::max(b.hi[i], o.hi[i]);
    }
  }

  /// `stale`: an ancestor carries tree_deleted, so this node's stored fields may be outdated.
  std::expected<Summary, std::string> check_rec(const Node* n, bool stale) const {
    Summary s;
    if (n == nullptr) {
      return s;
    }
    const bool children_stale = stale || n->tree_deleted;
    auto l = check_rec(n->left, children_stale);
    if (!l) {
      return l;
    }
    auto r = check_rec(n->right, children_stale);
    if (!r) {
      return r;
    }
    const bool deleted = stale || n->point_deleted;
    s.size = 1 + l->size + r->size;
    s.invalid = (deleted ? 1U : 0U) + l->invalid + r->invalid;
    if (!deleted) {
      grow(s.valid, n->p);
    }
    grow(s.valid, l->valid);
    grow(s.valid, r->valid);
    grow(s.all, n->p);
    grow(s.all, l->all);
    grow(s.all, r->all);
    if (n->axis >= kDims) {
      return std::unexpected(fmt_node(n) + ": split axis " + std::to_string(n->axis));
    }
    if (n->left != nullptr && l->all.hi[n->axis] > n->p[n->axis]) {
      return std::unexpected(fmt_node(n) + ": left subtree reaches past the split");
    }
    if (n->right != nullptr && r->all.lo[n->axis] < n->p[n->axis]) {
      return std::unexpected(fmt_node(n) + ": right subtree reaches below the split");
    }
    if (n->on_rebuild_path && !bg_active) {
      return std::unexpected(fmt_node(n) + ": rebuild-path label without a rebuild");
    }
    if (stale) {
      return s;
    }
    if (n->size != s.size) {
      return std::unexpected(fmt_node(n) + ": size " + std::to_string(n->size) + ", counted " +
                             std::to_string(s.size));
    }
    if (n->invalid != s.invalid) {
      return std::unexpected(fmt_node(n) + ": deleted count " + std::to_string(n->invalid) +
                             ", counted " + std::to_string(s.invalid));
    }
    if (n->tree_deleted != (s.invalid == s.size)) {
      return std::unexpected(fmt_node(n) + ": tree_deleted label disagrees with the counts");
    }
    for (int i = 0; i < kDims; ++i) {
      if (n->lo[i] != s.valid.lo[i] || n->hi[i] != s.valid.hi[i]) {
        return std::unexpected(fmt_node(n) + ": box differs from its valid points on axis " +
                               std::to_string(i));
      }
    }
    return s;
  }

  std::size_t count_unbalanced(const Node* n) const {
    if (n == nullptr || n->size < cfg.min_check_size) {
      return 0;
    }
    const std::uint32_t larger = std::max(size_of(n->left), size_of(n->right));
    const bool bad = larger > n->size / 2 &&
                     static_cast<float>(larger) > cfg.alpha_bal * static_cast<float>(n->size - 1);
    return (bad ? 1U : 0U) + count_unbalanced(n->left) + count_unbalanced(n->right);
  }
};

// ---- public API ---------------------------------------------------------------------------

std::expected<void, std::string> IkdTree::validate(const IkdTreeConfig& c) {
  if (!std::isfinite(c.downsample_side_m) || c.downsample_side_m <= 0.0F) {
    return std::unexpected("IkdTreeConfig.downsample_side_m must be finite and > 0, got " +
                           std::to_string(c.downsample_side_m));
  }
  if (!(c.alpha_bal >= 0.5F && c.alpha_bal < 1.0F)) {
    return std::unexpected("IkdTreeConfig.alpha_bal must lie in [0.5, 1), got " +
                           std::to_string(c.alpha_bal));
  }
  if (!(c.alpha_del > 0.0F && c.alpha_del < 1.0F)) {
    return std::unexpected("IkdTreeConfig.alpha_del must lie in (0, 1), got " +
                           std::to_string(c.alpha_del));
  }
  if (c.min_check_size < 3) {
    return std::unexpected("IkdTreeConfig.min_check_size must be >= 3, got " +
                           std::to_string(c.min_check_size));
  }
  if (c.reserve_nodes > kMaxReserveNodes) {
    return std::unexpected(
        "IkdTreeConfig.reserve_nodes must be <= " + std::to_string(kMaxReserveNodes) + ", got " +
        std::to_string(c.reserve_nodes));
  }
  if (c.background_rebuild_min_size < 1) {
    return std::unexpected("IkdTreeConfig.background_rebuild_min_size must be >= 1, got " +
                           std::to_string(c.background_rebuild_min_size));
  }
  return {};
}

std::expected<IkdTree, std::string> IkdTree::create(const IkdTreeConfig& config,
                                                    Executor& executor) {
  if (auto ok = validate(config); !ok) {
    return std::unexpected(ok.error());
  }
  return IkdTree(config, executor);
}

IkdTree::IkdTree() : IkdTree(IkdTreeConfig{}, inline_executor()) {}
IkdTree::IkdTree(const IkdTreeConfig& config, Executor& executor)
    : impl_(std::make_unique<Impl>(config, executor)) {}
IkdTree::~IkdTree() = default;
IkdTree::IkdTree(IkdTree&& other) noexcept = default;
IkdTree& IkdTree::operator=(IkdTree&& other) noexcept = default;

void IkdTree::build(std::span<const Point> points) {
  Impl& m = *impl_;
  sync_rebuild();
  m.flat_buf.clear();
  for (const Point& p : points) {
    if (finite(p)) {
      m.flat_buf.push_back(p);
    }
  }
  m.root = nullptr;
  m.pool.reset();
  order_points(m.flat_buf, m.axes_buf);
  m.root = m.link_into(m.flat_buf, m.axes_buf, {}, false);
  ++m.version;
}

std::size_t IkdTree::add_points(std::span<const Point> points, bool downsample) {
  Impl& m = *impl_;
  m.poll_background(false);
  ++m.version;
  std::size_t added = 0;
  for (const Point& p : points) {
    if (!finite(p)) {
      continue;
    }
    if (downsample) {
      added += m.downsample_insert(p) ? 1U : 0U;
    } else {
      m.insert_point(p.data());
      ++added;
    }
  }
  return added;
}

void IkdTree::reserve_insert_scratch(std::size_t points) {
  reserve_scratch(impl_->plain_buf, points);
  reserve_scratch(impl_->full_buf, points);
}

std::size_t IkdTree::add_points_downsampled(std::span<const Point> points, const KnnHints& hints) {
  Impl& m = *impl_;
  const std::size_t n = points.size();
  if (!map_voxel::hints_usable(n, hints, m.version)) {
    return add_points(points, true);
  }
  m.poll_background(false);
  ++m.version;
  reserve_scratch(m.plain_buf, n);
  reserve_scratch(m.full_buf, n);
  map_voxel::plan_hinted_insert(points, hints, m.cfg.downsample_side_m, m.plain_buf, m.full_buf);
  std::size_t added = 0;
  for (const map_voxel::HintedCandidate& c : m.plain_buf) {
    if (c.replaces) {
      m.log_delete(Impl::OpKind::kDeletePoint, c.replaced, point_box(c.replaced.data()),
                   VoxelKey{});
      m.delete_point_at(m.root, c.replaced.data());
    }
    m.insert_point(points[c.index].data());
    ++added;
  }
  for (const std::size_t i : m.full_buf) {
    added += m.downsample_insert(points[i]) ? 1U : 0U;
  }
  return added;
}

std::uint64_t IkdTree::version() const {
  return impl_->version;
}

std::size_t IkdTree::delete_box(const Aabb3f& box) {
  Impl& m = *impl_;
  m.poll_background(false);
  if (has_nan(box)) {
    return 0;
  }
  const Box b = to_box(box);
  m.log_delete(Impl::OpKind::kDeleteBox, Point::Zero(), b, VoxelKey{});
  const std::size_t count = m.delete_box_at(m.root, b);
  m.version += count > 0 ? 1U : 0U;
  return count;
}

std::size_t IkdTree::delete_points(std::span<const Point> points) {
  Impl& m = *impl_;
  m.poll_background(false);
  std::size_t count = 0;
  for (const Point& p : points) {
    if (!finite(p)) {
      continue;
    }
    m.log_delete(Impl::OpKind::kDeletePoint, p, point_box(p.data()), VoxelKey{});
    count += m.delete_point_at(m.root, p.data());
  }
  m.version += count > 0 ? 1U : 0U;
  return count;
}

std::size_t IkdTree::knn(const Point& query, std::size_t k, float max_dist_m,
                         std::vector<Point>& out_points, std::vector<float>& out_sq_dists) const {
  const Impl& m = *impl_;
  k = std::min(k, valid_size());
  out_points.resize(k);
  out_sq_dists.resize(k);
  std::size_t found = 0;
  if (k > 0 && m.root != nullptr && finite(query) && max_dist_m >= 0.0F) {
    const float max_sq = std::min(max_dist_m * max_dist_m, kMaxSqDist);
    KnnState s{{query.x(), query.y(), query.z()},
               k,
               0,
               std::nextafter(max_sq, kInf),
               out_sq_dists.data(),
               out_points.data()};
    knn_search(m.root, s);
    found = s.count;
  }
  out_points.resize(found);
  out_sq_dists.resize(found);
  return found;
}

std::size_t IkdTree::box_search(const Aabb3f& box, std::vector<Point>& out) const {
  out.clear();
  if (has_nan(box)) {
    return 0;
  }
  const Box b = to_box(box);
  search_rec(
      impl_->root, b, [&b](const float* q) { return in_box(b, q); }, true, out);
  return out.size();
}

std::size_t IkdTree::radius_search(const Point& center, float radius_m,
                                   std::vector<Point>& out) const {
  out.clear();
  if (!finite(center) || !(radius_m >= 0.0F)) {
    return 0;
  }
  const float r2 = std::min(radius_m * radius_m, kMaxSqDist);
  if (impl_->root != nullptr) {
    radius_rec(impl_->root, center.data(), r2, out);
  }
  return out.size();
}

std::size_t IkdTree::size() const {
  return size_of(impl_->root);
}

std::size_t IkdTree::valid_size() const {
  const Node* r = impl_->root;
  return r != nullptr ? r->size - r->invalid : 0U;
}

void IkdTree::flatten(std::vector<Point>& out) const {
  out.clear();
  collect_valid(impl_->root, out);
}

IkdTreeStats IkdTree::stats() const {
  const Impl& m = *impl_;
  IkdTreeStats s;
  s.tree_nodes = size();
  s.valid_points = valid_size();
  s.deleted_points = s.tree_nodes - s.valid_points;
  s.pool_nodes = m.pool.capacity();
  s.free_nodes = m.pool.free_count();
  s.touched_nodes = m.pool.touched();
  s.pool_bytes = m.pool.bytes();
  s.rebuilds_in_place = m.rebuilds_in_place;
  s.rebuilds_background = m.rebuilds_background;
  s.replayed_ops = m.replayed_ops;
  s.rebuild_in_progress = m.bg_active;
  return s;
}

const IkdTreeConfig& IkdTree::config() const {
  return impl_->cfg;
}

void IkdTree::sync_rebuild() {
  hold_background_rebuilds_for_testing(false);
  impl_->poll_background(true);
}

void IkdTree::hold_background_rebuilds_for_testing(bool hold) {
  Impl& m = *impl_;
  m.hold = hold;
  if (!hold && m.job_held) {
    m.post_job();
  }
}

bool IkdTree::rebuild_in_progress() const {
  return impl_->bg_active;
}

std::expected<void, std::string> IkdTree::check_invariants() const {
  const Impl& m = *impl_;
  auto s = m.check_rec(m.root, false);
  if (!s) {
    return std::unexpected(s.error());
  }
  const std::size_t expected_in_use = s->size;
  if (m.pool.in_use() != expected_in_use) {
    return std::unexpected("pool has " + std::to_string(m.pool.in_use()) +
                           " nodes in use, the tree holds " + std::to_string(expected_in_use));
  }
  if (m.bg_active && (m.bg_slot == nullptr || *m.bg_slot != m.bg_root)) {
    return std::unexpected("background rebuild lost its subtree");
  }
  return {};
}

std::size_t IkdTree::max_depth() const {
  return depth_of(impl_->root);
}

std::size_t IkdTree::unbalanced_nodes() const {
  return impl_->count_unbalanced(impl_->root);
}

}  // namespace liod
