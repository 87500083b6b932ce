// ikd-Tree against a static nanoflann k-d tree on a synthetic street map, in the spirit of
// Table III of FAST-LIO2 (arXiv 2107.06829): build, 5-NN batch of one scan, downsampled insert of
// one scan, box delete. Run the binary by hand with --benchmark_repetitions=5 for medians.

// GCC 12 reports a spurious null dereference inside std::vector code that nanoflann's
// buildIndex() inlines into this file; silence that one warning for this translation unit.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <nanoflann.hpp>
#include <optional>
#include <random>
#include <span>
#include <unordered_set>
#include <utility>
#include <vector>

#include "liod/core/bucket_kd_tree.hpp"
#include "liod/core/ikd_tree.hpp"
#include "liod/core/point_to_plane.hpp"
#include "liod/core/voxel_hash_map.hpp"
#include "liod/runtime/thread_executor.hpp"
#include "liod/sim/simulation.hpp"

namespace {

using liod::IkdTree;
using Point = IkdTree::Point;

constexpr std::size_t kMapPoints = 200000;
constexpr std::size_t kScanPoints = 8000;
constexpr std::size_t kScans = 16;
constexpr float kVoxelM = 0.15F;  // map resolution [m]
constexpr float kStreetHalfLengthM = 50.0F;
constexpr float kStreetHalfWidthM = 10.0F;
constexpr float kFacadeHeightM = 15.0F;
constexpr float kSlabM = 1.0F;  // x-extent of one deleted box [m]
constexpr int kSlabsPerMap = 40;

/// A point on a street: ground plane, two facades and a few parked-car boxes, with noise [m].
Point street_point(std::mt19937& rng, float noise_m) {
  std::uniform_real_distribution<float> u(0.0F, 1.0F);
  std::normal_distribution<float> n(0.0F, noise_m);
  const float x = (2.0F * u(rng) - 1.0F) * kStreetHalfLengthM;
  const float surface = u(rng);
  Point p;
  if (surface < 0.4F) {
    p = {x, (2.0F * u(rng) - 1.0F) * kStreetHalfWidthM, 0.0F};
  } else if (surface < 0.9F) {
    const float side = surface < 0.65F ? -1.0F : 1.0F;
    p = {x, side * kStreetHalfWidthM, u(rng) * kFacadeHeightM};
  } else {
    // Car flanks: 1.5 m tall boxes every 6 m along y = -6 m.
    const float car_x = std::round(x / 6.0F) * 6.0F + (u(rng) - 0.5F) * 4.0F;
    p = {car_x, -6.0F + (u(rng) < 0.5F ? 0.0F : 1.8F), u(rng) * 1.5F};
  }
  return p + Point(n(rng), n(rng), n(rng));
}

/// Range [m] along unit direction d from `origin` to the street's ground (z = 0) or a facade
/// (y = +-kStreetHalfWidthM, up to kFacadeHeightM); +inf when the ray leaves the street.
float street_range(const Point& origin, const Point& d) {
  float t = std::numeric_limits<float>::infinity();
  if (d.z() < 0.0F) {
    t = -origin.z() / d.z();
  }
  if (d.y() != 0.0F) {
    const float wall = d.y() > 0.0F ? kStreetHalfWidthM : -kStreetHalfWidthM;
    const float tw = (wall - origin.y()) / d.y();
    const float z = origin.z() + tw * d.z();
    if (tw > 0.0F && tw < t && z >= 0.0F && z <= kFacadeHeightM) {
      t = tw;
    }
  }
  const Point hit = origin + t * d;
  return std::abs(hit.x()) <= kStreetHalfLengthM ? t : std::numeric_limits<float>::infinity();
}

struct KeyHash {
  std::size_t operator()(const std::array<std::int64_t, 3>& k) const {
    return static_cast<std::size_t>(k[0] * 73856093LL ^ k[1] * 19349663LL ^ k[2] * 83492791LL);
  }
};

struct Data {
  std::vector<Point> map;                 ///< one point per kVoxelM voxel
  std::vector<Point> queries;             ///< one scan's points
  std::vector<std::vector<Point>> scans;  ///< new scans to insert
  /// One 64-beam, 1024-column sweep ray-cast from 1.8 m above the street centre, column by
  /// column (rings bottom to top), downsampled to the first point of every 0.5 m voxel: the order
  /// and spacing of the odometry's queries.
  std::vector<Point> lidar_scan;

  Data() {
    std::mt19937 rng(7);
    std::unordered_set<std::array<std::int64_t, 3>, KeyHash> seen;
    while (map.size() < kMapPoints) {
      const Point p = street_point(rng, 0.02F);
      const std::array<std::int64_t, 3> key = {
          static_cast<std::int64_t>(std::floor(p.x() / kVoxelM)),
          static_cast<std::int64_t>(std::floor(p.y() / kVoxelM)),
          static_cast<std::int64_t>(std::floor(p.z() / kVoxelM))};
      if (seen.insert(key).second) {
        map.push_back(p);
      }
    }
    for (std::size_t i = 0; i < kScanPoints; ++i) {
      queries.push_back(street_point(rng, 0.05F));
    }
    sweep_order(queries);
    scans.resize(kScans);
    for (auto& s : scans) {
      for (std::size_t i = 0; i < kScanPoints; ++i) {
        s.push_back(street_point(rng, 0.03F));
      }
      sweep_order(s);
    }
    make_lidar_scan(rng);
  }

  void make_lidar_scan(std::mt19937& rng) {
    constexpr int kColumns = 1024;
    constexpr int kRings = 64;
    constexpr float kHalfFovRad = 16.6F * 3.14159265F / 180.0F;  // OS1-64 vertical field of view
    constexpr float kScanVoxelM = 0.5F;
    const Point origin(0.0F, 0.0F, 1.8F);
    std::normal_distribution<float> noise(0.0F, 0.02F);
    std::unordered_set<std::array<std::int64_t, 3>, KeyHash> seen;
    for (int c = 0; c < kColumns; ++c) {
      const float az = 2.0F * 3.14159265F * static_cast<float>(c) / kColumns;
      for (int r = 0; r < kRings; ++r) {
        const float el = -kHalfFovRad + 2.0F * kHalfFovRad * static_cast<float>(r) / (kRings - 1);
        const Point d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
        const float t = street_range(origin, d);
        if (!std::isfinite(t)) {
          continue;
        }
        const Point p = origin + (t + noise(rng)) * d;
        const std::array<std::int64_t, 3> key = {
            static_cast<std::int64_t>(std::floor(p.x() / kScanVoxelM)),
            static_cast<std::int64_t>(std::floor(p.y() / kScanVoxelM)),
            static_cast<std::int64_t>(std::floor(p.z() / kScanVoxelM))};
        if (seen.insert(key).second) {
          lidar_scan.push_back(p);
        }
      }
    }
  }

  /// A spinning LiDAR delivers its points in azimuth order around the sensor (here at the
  /// origin), and the odometry queries and inserts them in that order.
  static void sweep_order(std::vector<Point>& scan) {
    std::sort(scan.begin(), scan.end(), [](const Point& a, const Point& b) {
      return std::atan2(a.y(), a.x()) < std::atan2(b.y(), b.x());
    });
  }
};

const Data& data() {
  static const Data d;
  return d;
}

liod::IkdTreeConfig ikd_config() {
  liod::IkdTreeConfig c;
  c.downsample_side_m = kVoxelM;
  return c;
}

/// The trees' background rebuilds run on a lane thread, as in the daemon.
IkdTree make_tree(const liod::IkdTreeConfig& config = ikd_config()) {
  static liod::runtime::ThreadExecutor lane({.pool_threads = 0, .background_lane = true});
  auto t = IkdTree::create(config, lane);
  return std::move(*t);
}

struct Cloud {
  const std::vector<Point>* pts;
  std::size_t kdtree_get_point_count() const { return pts->size(); }
  float kdtree_get_pt(std::size_t i, std::size_t dim) const {
    return (*pts)[i][static_cast<Eigen::Index>(dim)];
  }
  template <class Bbox>
  bool kdtree_get_bbox(Bbox& /*bb*/) const {
    return false;
  }
};

using NanoTree =
    nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, Cloud>, Cloud, 3>;

void BM_IkdBuild(benchmark::State& state) {
  const Data& d = data();
  IkdTree tree = make_tree();
  for (auto _ : state) {
    tree.build(d.map);
    benchmark::DoNotOptimize(tree.size());
  }
  state.counters["depth"] = static_cast<double>(tree.max_depth());
}
BENCHMARK(BM_IkdBuild)->Unit(benchmark::kMillisecond);

void BM_NanoflannBuild(benchmark::State& state) {
  const Data& d = data();
  const Cloud cloud{&d.map};
  for (auto _ : state) {
    NanoTree index(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    benchmark::DoNotOptimize(&index);
  }
}
BENCHMARK(BM_NanoflannBuild)->Unit(benchmark::kMillisecond);

void run_ikd_knn(benchmark::State& state, const IkdTree& tree) {
  const Data& d = data();
  std::vector<Point> pts;
  std::vector<float> d2;
  const float unlimited = std::numeric_limits<float>::infinity();
  for (auto _ : state) {
    for (const Point& q : d.queries) {
      benchmark::DoNotOptimize(tree.knn(q, 5, unlimited, pts, d2));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * d.queries.size()));
}

void BM_IkdKnn5(benchmark::State& state) {
  IkdTree tree = make_tree();
  tree.build(data().map);
  run_ikd_knn(state, tree);
}
BENCHMARK(BM_IkdKnn5)->Unit(benchmark::kMillisecond);

/// 5-NN of the ray-cast LiDAR scan in its delivery order (Data::lidar_scan): consecutive queries
/// are neighbours in space, as in the odometry, and the map's 0.15 m voxels are finer than the
/// scan's 0.5 m ones.
/// 5-NN (unlimited distance) of the ray-cast LiDAR scan in any map with IkdTree's knn().
template <class Map>
void run_knn_lidar_scan(benchmark::State& state, const Map& map) {
  std::vector<Point> pts;
  std::vector<float> d2;
  const float unlimited = std::numeric_limits<float>::infinity();
  for (auto _ : state) {
    for (const Point& q : data().lidar_scan) {
      benchmark::DoNotOptimize(map.knn(q, 5, unlimited, pts, d2));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * data().lidar_scan.size()));
  state.counters["queries"] = static_cast<double>(data().lidar_scan.size());
}

void BM_IkdKnn5LidarScan(benchmark::State& state) {
  IkdTree tree = make_tree();
  tree.build(data().map);
  run_knn_lidar_scan(state, tree);
}
BENCHMARK(BM_IkdKnn5LidarScan)->Unit(benchmark::kMillisecond);

/// 5-NN of every query in a static nanoflann tree of the map (built once, outside the timing).
void run_nanoflann_knn(benchmark::State& state, const std::vector<Point>& queries) {
  const Cloud cloud{&data().map};
  NanoTree index(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  std::array<std::uint32_t, 5> idx{};
  std::array<float, 5> d2{};
  for (auto _ : state) {
    for (const Point& q : queries) {
      benchmark::DoNotOptimize(index.knnSearch(q.data(), 5, idx.data(), d2.data()));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * queries.size()));
}

void BM_NanoflannKnn5LidarScan(benchmark::State& state) {
  run_nanoflann_knn(state, data().lidar_scan);
}
BENCHMARK(BM_NanoflannKnn5LidarScan)->Unit(benchmark::kMillisecond);

/// The same batch on a map that has absorbed 8 scans of downsampled inserts (rebuilds included).
void BM_IkdKnn5AfterUpdates(benchmark::State& state) {
  IkdTree tree = make_tree();
  tree.build(data().map);
  for (std::size_t s = 0; s < kScans / 2; ++s) {
    tree.add_points(data().scans[s], true);
  }
  tree.sync_rebuild();
  run_ikd_knn(state, tree);
  state.counters["depth"] = static_cast<double>(tree.max_depth());
}
BENCHMARK(BM_IkdKnn5AfterUpdates)->Unit(benchmark::kMillisecond);

void BM_NanoflannKnn5(benchmark::State& state) {
  run_nanoflann_knn(state, data().queries);
}
BENCHMARK(BM_NanoflannKnn5)->Unit(benchmark::kMillisecond);

/// One scan of 8000 points inserted with on-tree downsampling, cycling through 16 scans: the map
/// evolves as in a running odometry.
/// The map built from Data::map, then one scan inserted with downsampling per iteration,
/// cycling through the 16 scans.
template <class Map>
void run_insert_downsampled(benchmark::State& state, Map& map) {
  const Data& d = data();
  map.build(d.map);
  std::size_t s = 0;
  std::size_t added = 0;
  for (auto _ : state) {
    added += map.add_points(d.scans[s], true);
    s = (s + 1) % kScans;
  }
  state.counters["added_per_scan"] =
      static_cast<double>(added) / static_cast<double>(state.iterations());
}

void BM_IkdInsertDownsampled(benchmark::State& state) {
  IkdTree tree = make_tree();
  run_insert_downsampled(state, tree);
  state.counters["map_points"] = static_cast<double>(tree.valid_size());
}
BENCHMARK(BM_IkdInsertDownsampled)->Unit(benchmark::kMillisecond);

/// The same inserts with the 5-NN results of each scan's points as hints (what the odometry
/// passes from its last filter iteration); the k-NN queries themselves are not timed.
void BM_IkdInsertDownsampledHinted(benchmark::State& state) {
  const Data& d = data();
  IkdTree tree = make_tree();
  tree.build(d.map);
  constexpr std::size_t kK = 5;
  constexpr float kMaxDistM = 5.0F;
  std::vector<Point> neighbors;
  std::vector<std::uint8_t> counts;
  std::vector<Point> out;
  std::vector<float> sq;
  std::size_t s = 0;
  std::size_t added = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const std::vector<Point>& scan = d.scans[s];
    neighbors.assign(scan.size() * kK, Point::Zero());
    counts.assign(scan.size(), 0);
    for (std::size_t i = 0; i < scan.size(); ++i) {
      tree.knn(scan[i], kK, kMaxDistM, out, sq);
      counts[i] = static_cast<std::uint8_t>(out.size());
      std::copy(out.begin(), out.end(), neighbors.begin() + static_cast<std::ptrdiff_t>(i * kK));
    }
    liod::KnnHints hints;
    hints.queries = scan;
    hints.neighbors = neighbors;
    hints.counts = counts;
    hints.k = kK;
    hints.max_dist_m = kMaxDistM;
    hints.tree_version = tree.version();
    state.ResumeTiming();
    added += tree.add_points_downsampled(scan, hints);
    s = (s + 1) % kScans;
  }
  state.counters["added_per_scan"] =
      static_cast<double>(added) / static_cast<double>(state.iterations());
  state.counters["map_points"] = static_cast<double>(tree.valid_size());
}
BENCHMARK(BM_IkdInsertDownsampledHinted)->Unit(benchmark::kMillisecond);

void BM_IkdInsertPlain(benchmark::State& state) {
  const Data& d = data();
  IkdTree tree = make_tree();
  tree.build(d.map);
  std::size_t s = 0;
  for (auto _ : state) {
    tree.add_points(d.scans[s], false);
    s = (s + 1) % kScans;
    if (tree.size() > 2 * kMapPoints) {
      state.PauseTiming();
      tree.build(d.map);
      state.ResumeTiming();
    }
  }
}
BENCHMARK(BM_IkdInsertPlain)->Unit(benchmark::kMillisecond);

/// Box delete of a 1 m slab across the street (about 4000 points), sliding along x as the map
/// moves with the vehicle; rebuilds triggered by alpha_del are part of the cost.
template <class Map>
void run_delete_box(benchmark::State& state, Map& map) {
  const Data& d = data();
  map.build(d.map);
  int slab = 0;
  std::size_t deleted = 0;
  for (auto _ : state) {
    const float x0 = -kStreetHalfLengthM + static_cast<float>(slab) * kSlabM;
    const liod::Aabb3f box{Point(x0, -100.0F, -100.0F), Point(x0 + kSlabM, 100.0F, 100.0F)};
    deleted += map.delete_box(box);
    if (++slab == kSlabsPerMap) {
      state.PauseTiming();
      map.build(d.map);
      slab = 0;
      state.ResumeTiming();
    }
  }
  state.counters["deleted_per_box"] =
      static_cast<double>(deleted) / static_cast<double>(state.iterations());
}

void BM_IkdDeleteBox(benchmark::State& state) {
  IkdTree tree = make_tree();
  run_delete_box(state, tree);
}
BENCHMARK(BM_IkdDeleteBox)->Unit(benchmark::kMicrosecond);

// ---- Issue 16: a voxel-hash map of the iVox kind (liod::VoxelHashMap) beside the trees --------
// The same workloads as above for VoxelHashMap with the 7-, 19- and 27-voxel k-NN patterns, a
// 200k-point downsampled insert into an empty map for both structures, and memory per point as a
// counter. The k-NN benchmarks also give the approximation's cost against the exact k-NN of the
// same points (nanoflann, distances recomputed with the maps' formula): recall (share of the exact
// neighbours returned), differ_pct (queries whose 5 distances are not the exact ones) and
// short_pct (queries with fewer than 5 neighbours although 5 exist within the distance limit: no
// plane for that point in the odometry). BM_SimKnn5 repeats this at the odometry's settings
// (filter_size_map 0.5 m, k = 5, max_neighbor_distance 5 m) on maps built from simulated sweeps
// at their true poses.

using liod::VoxelHashMap;
using liod::VoxelNeighborhood;

/// num / den, 0 for an empty structure (per-point and per-voxel counters).
double ratio(std::size_t num, std::size_t den) {
  return static_cast<double>(num) / static_cast<double>(std::max<std::size_t>(1, den));
}

/// The bench map's 0.15 m resolution in voxels of three boxes (0.45 m, the multiple nearest
/// Faster-LIO's 0.5 m), 27 point places each, so that no downsampled insert is dropped.
VoxelHashMap make_vox(std::int64_t pattern, float downsample_m = kVoxelM, int boxes = 3) {
  liod::VoxelHashMapConfig c;
  c.downsample_side_m = downsample_m;
  c.voxel_side_m = downsample_m * static_cast<float>(boxes);
  c.neighborhood = static_cast<VoxelNeighborhood>(pattern);
  auto m = VoxelHashMap::create(c);
  return std::move(*m);
}

/// The memory counters every map structure reports: bytes per held point, and the points held.
void set_memory_counters(benchmark::State& state, std::size_t memory_bytes, std::size_t points) {
  state.counters["bytes_per_point"] = ratio(memory_bytes, points);
  state.counters["map_points"] = static_cast<double>(points);
}

void set_vox_counters(benchmark::State& state, const VoxelHashMap& m) {
  const liod::VoxelHashMapStats s = m.stats();
  set_memory_counters(state, s.memory_bytes, s.points);
  state.counters["points_per_voxel"] = ratio(s.points, s.voxels);
  state.counters["dropped_full"] = static_cast<double>(s.dropped_full);
}

void set_ikd_memory(benchmark::State& state, const IkdTree& t) {
  const liod::IkdTreeStats s = t.stats();
  set_memory_counters(state, s.pool_bytes, s.valid_points);
}

/// Exact 5-NN of one query: squared distances ascending (the maps' formula) and the points.
struct Exact5 {
  std::array<float, 5> d2{};
  std::array<Point, 5> pts{};
  std::size_t n = 0;
};

/// Exact 5-NN within max_dist of every query over `pts`.
std::vector<Exact5> exact_knn5(const std::vector<Point>& pts, const std::vector<Point>& queries,
                               float max_dist) {
  const Cloud cloud{&pts};
  NanoTree index(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
  std::vector<Exact5> out(queries.size());
  std::array<std::uint32_t, 5> idx{};
  std::array<float, 5> nd2{};
  std::vector<std::pair<float, Point>> d;
  for (std::size_t i = 0; i < queries.size(); ++i) {
    const std::size_t n = index.knnSearch(queries[i].data(), 5, idx.data(), nd2.data());
    d.clear();
    for (std::size_t j = 0; j < n; ++j) {
      const Point e = pts[idx[j]] - queries[i];
      const float s = (e.x() * e.x() + e.y() * e.y()) + e.z() * e.z();
      if (s <= max_dist * max_dist) d.emplace_back(s, pts[idx[j]]);
    }
    std::sort(d.begin(), d.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    for (const auto& [s, p] : d) {
      out[i].d2[out[i].n] = s;
      out[i].pts[out[i].n++] = p;
    }
  }
  return out;
}

/// Whether 5 neighbours make a plane for the odometry (PointToPlaneModel: all 5 found, within
/// update.plane_thickness 0.1 m of their total-least-squares plane).
bool odometry_plane(std::span<const Point> nb) {
  liod::Plane plane;
  return nb.size() == 5 && liod::fit_plane(nb, 0.1, plane);
}

/// The approximation's cost of a k-NN against the exact 5-NN within max_dist, summed over query
/// batches.
struct RecallTally {
  std::size_t queries = 0;
  std::size_t expected = 0;      ///< exact neighbours
  std::size_t found = 0;         ///< of them returned
  std::size_t differ = 0;        ///< queries whose result is not the exact one
  std::size_t short_of_k = 0;    ///< queries with < 5 returned although 5 exist
  std::size_t planes = 0;        ///< queries whose returned neighbours make a plane
  std::size_t exact_planes = 0;  ///< queries whose exact neighbours make a plane
  std::size_t planes_lost = 0;   ///< ... and the returned ones do not

  /// Adds the queries of one batch; `search` is a knn of the map holding `pts`.
  template <class Search>
  void add(const std::vector<Point>& pts, const std::vector<Point>& batch, float max_dist,
           Search search) {
    const std::vector<Exact5> exact = exact_knn5(pts, batch, max_dist);
    std::vector<Point> got;
    std::vector<float> d2;
    for (std::size_t i = 0; i < batch.size(); ++i) {
      search(batch[i], max_dist, got, d2);
      const Exact5& e = exact[i];
      // Multiset intersection of the sorted distance lists (ties make the points ambiguous).
      std::size_t a = 0;
      std::size_t b = 0;
      std::size_t common = 0;
      while (a < e.n && b < d2.size()) {
        if (e.d2[a] == d2[b]) {
          ++common, ++a, ++b;
        } else if (e.d2[a] < d2[b]) {
          ++a;
        } else {
          ++b;
        }
      }
      expected += e.n;
      found += common;
      differ += (common != e.n || d2.size() != e.n) ? 1 : 0;
      short_of_k += (d2.size() < 5 && e.n == 5) ? 1 : 0;
      const bool plane = odometry_plane(got);
      const bool exact_plane = odometry_plane(std::span<const Point>(e.pts.data(), e.n));
      planes += plane ? 1 : 0;
      exact_planes += exact_plane ? 1 : 0;
      planes_lost += (exact_plane && !plane) ? 1 : 0;
    }
    queries += batch.size();
  }

  void report(benchmark::State& state) const {
    const auto n = static_cast<double>(std::max<std::size_t>(1, queries));
    state.counters["recall"] =
        static_cast<double>(found) / static_cast<double>(std::max<std::size_t>(1, expected));
    state.counters["differ_pct"] = 100.0 * static_cast<double>(differ) / n;
    state.counters["short_pct"] = 100.0 * static_cast<double>(short_of_k) / n;
    state.counters["plane_pct"] = 100.0 * static_cast<double>(planes) / n;
    state.counters["exact_plane_pct"] = 100.0 * static_cast<double>(exact_planes) / n;
    state.counters["plane_lost_pct"] = 100.0 * static_cast<double>(planes_lost) / n;
    state.counters["recall_queries"] = static_cast<double>(queries);
  }
};

template <class Search>
void set_recall_counters(benchmark::State& state, const std::vector<Point>& pts,
                         const std::vector<Point>& queries, float max_dist, Search search) {
  RecallTally t;
  t.add(pts, queries, max_dist, search);
  t.report(state);
}

void BM_VoxBuild(benchmark::State& state) {
  const Data& d = data();
  VoxelHashMap m = make_vox(27);
  for (auto _ : state) {
    m.build(d.map);
    benchmark::DoNotOptimize(m.size());
  }
  set_vox_counters(state, m);
}
BENCHMARK(BM_VoxBuild)->Unit(benchmark::kMillisecond);

void BM_IkdBuildMemory(benchmark::State& state) {
  IkdTree tree = make_tree();
  for (auto _ : state) {
    tree.build(data().map);
    benchmark::DoNotOptimize(tree.size());
  }
  set_ikd_memory(state, tree);
}
BENCHMARK(BM_IkdBuildMemory)->Unit(benchmark::kMillisecond);

void BM_NanoflannBuildMemory(benchmark::State& state) {
  const Cloud cloud{&data().map};
  double bytes = 0.0;
  for (auto _ : state) {
    NanoTree index(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(10));
    bytes = static_cast<double>(index.usedMemory(index));
  }
  // The index (nodes and the permutation) plus the points it refers to.
  const auto n = static_cast<double>(data().map.size());
  state.counters["bytes_per_point"] = (bytes + n * sizeof(Point)) / n;
}
BENCHMARK(BM_NanoflannBuildMemory)->Unit(benchmark::kMillisecond);

/// The 200k-point map inserted with downsampling into an empty structure (the map's points are
/// one per 0.15 m box already, so almost all enter).
void BM_IkdInsertMap200k(benchmark::State& state) {
  std::optional<IkdTree> tree;
  for (auto _ : state) {
    state.PauseTiming();
    tree.reset();  // the previous map's teardown is not timed
    tree.emplace(make_tree());
    state.ResumeTiming();
    benchmark::DoNotOptimize(tree->add_points(data().map, true));
  }
  tree->sync_rebuild();
  set_ikd_memory(state, *tree);
}
BENCHMARK(BM_IkdInsertMap200k)->Unit(benchmark::kMillisecond);

void BM_VoxInsertMap200k(benchmark::State& state) {
  std::optional<VoxelHashMap> m;
  for (auto _ : state) {
    state.PauseTiming();
    m.reset();
    m.emplace(make_vox(27));
    state.ResumeTiming();
    benchmark::DoNotOptimize(m->add_points(data().map, true));
  }
  set_vox_counters(state, *m);
}
BENCHMARK(BM_VoxInsertMap200k)->Unit(benchmark::kMillisecond);

/// BM_IkdKnn5LidarScan's workload on the voxel map; the argument is the pattern (7, 19, 27).
void BM_VoxKnn5LidarScan(benchmark::State& state) {
  VoxelHashMap m = make_vox(state.range(0));
  m.build(data().map);
  run_knn_lidar_scan(state, m);
  std::vector<Point> content;
  m.flatten(content);
  set_recall_counters(state, content, data().lidar_scan, 5.0F,
                      [&m](const Point& q, float r, std::vector<Point>& o, std::vector<float>& s) {
                        m.knn(q, 5, r, o, s);
                      });
}
BENCHMARK(BM_VoxKnn5LidarScan)->Arg(7)->Arg(19)->Arg(27)->Unit(benchmark::kMillisecond);

/// BM_IkdInsertDownsampled's workload (16 scans cycled into the 200k map).
void BM_VoxInsertDownsampled(benchmark::State& state) {
  VoxelHashMap m = make_vox(27);
  run_insert_downsampled(state, m);
  set_vox_counters(state, m);
}
BENCHMARK(BM_VoxInsertDownsampled)->Unit(benchmark::kMillisecond);

/// BM_IkdDeleteBox's workload (1 m slabs across the street, the map rebuilt every 40 slabs).
void BM_VoxDeleteBox(benchmark::State& state) {
  VoxelHashMap m = make_vox(27);
  run_delete_box(state, m);
}
BENCHMARK(BM_VoxDeleteBox)->Unit(benchmark::kMicrosecond);

// ---- Issue 16: the k-d tree with leaf buckets (liod::BucketKdTree) on the same workloads -------
// The argument is the leaf size (points per bucket). Exact like the ikd-Tree: the recall
// counters of BM_BucketKnn5LidarScan are a check (1, 0 % differing).

using liod::BucketKdTree;

BucketKdTree make_bucket(std::int64_t leaf, float downsample_m = kVoxelM) {
  liod::BucketKdTreeConfig c;
  c.downsample_side_m = downsample_m;
  c.leaf_size = static_cast<std::size_t>(leaf);
  auto t = BucketKdTree::create(c);
  return std::move(*t);
}

void set_bucket_counters(benchmark::State& state, const BucketKdTree& t) {
  const liod::BucketKdTreeStats s = t.stats();
  set_memory_counters(state, s.memory_bytes, s.points);
  state.counters["points_per_leaf"] = ratio(s.points, s.leaves);
  state.counters["depth"] = static_cast<double>(t.max_depth());
  state.counters["rebuilds"] = static_cast<double>(s.rebuilds);
}

void BM_BucketBuild(benchmark::State& state) {
  BucketKdTree t = make_bucket(state.range(0));
  for (auto _ : state) {
    t.build(data().map);
    benchmark::DoNotOptimize(t.size());
  }
  set_bucket_counters(state, t);
}
BENCHMARK(BM_BucketBuild)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

void BM_BucketKnn5LidarScan(benchmark::State& state) {
  BucketKdTree t = make_bucket(state.range(0));
  t.build(data().map);
  run_knn_lidar_scan(state, t);
  std::vector<Point> content;
  t.flatten(content);
  set_recall_counters(state, content, data().lidar_scan, 5.0F,
                      [&t](const Point& q, float r, std::vector<Point>& o, std::vector<float>& s) {
                        t.knn(q, 5, r, o, s);
                      });
}
BENCHMARK(BM_BucketKnn5LidarScan)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

void BM_BucketInsertMap200k(benchmark::State& state) {
  std::optional<BucketKdTree> t;
  for (auto _ : state) {
    state.PauseTiming();
    t.reset();
    t.emplace(make_bucket(state.range(0)));
    state.ResumeTiming();
    benchmark::DoNotOptimize(t->add_points(data().map, true));
  }
  set_bucket_counters(state, *t);
}
BENCHMARK(BM_BucketInsertMap200k)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

void BM_BucketInsertDownsampled(benchmark::State& state) {
  BucketKdTree t = make_bucket(state.range(0));
  run_insert_downsampled(state, t);
  set_bucket_counters(state, t);
}
BENCHMARK(BM_BucketInsertDownsampled)->Arg(16)->Arg(32)->Unit(benchmark::kMillisecond);

void BM_BucketDeleteBox(benchmark::State& state) {
  BucketKdTree t = make_bucket(state.range(0));
  run_delete_box(state, t);
}
BENCHMARK(BM_BucketDeleteBox)->Arg(16)->Arg(32)->Unit(benchmark::kMicrosecond);

// ---- At the odometry's settings, on simulated sweeps ------------------------------------------

constexpr float kOdoMapM = 0.5F;      // mapping.filter_size_map
constexpr float kOdoMaxDistM = 5.0F;  // update.max_neighbor_distance

/// Sweeps of a simulated sequence in the world frame at their true poses (per-point time), each
/// downsampled to the first point of every 0.5 m box (filter_size_surf): all but the last are
/// the map's inserts, the last is the query scan.
struct SimData {
  std::vector<std::vector<Point>> inserts;
  std::vector<Point> queries;
  std::vector<std::vector<Point>> sweeps;  ///< all of them, inserts then queries
};

SimData simulate_world_sweeps(liod::sim::SceneKind scene, liod::sim::MotionKind motion,
                              double duration_s) {
  liod::sim::SimulationConfig c;
  c.seed = 5;
  c.scene = scene;
  c.motion.kind = motion;
  c.motion.seed = 5;
  c.motion.duration_s = duration_s;
  c.rest_s = 0.0;
  c.lidar = "OS1-64";
  c.lidar_mode = "1024x10";
  SimData out;
  auto sim = liod::sim::Simulation::create(c);
  if (!sim) {
    std::fprintf(stderr, "bench_ikd_tree: simulation failed: %s\n", sim.error().c_str());
    return out;
  }
  const Eigen::Isometry3d T_imu_lidar = c.T_imu_lidar;
  for (std::size_t k = 0; k < sim->lidar().num_sweeps(); ++k) {
    const liod::LidarScan scan = sim->lidar().sweep(k);
    std::unordered_set<std::array<std::int64_t, 3>, KeyHash> seen;
    std::vector<Point> world;
    for (const liod::LidarPoint& p : scan.points) {
      const liod::sim::KinematicState s =
          sim->trajectory().evaluate(scan.start_ns + static_cast<liod::StampNs>(p.offset_ns));
      const Eigen::Vector3d w =
          s.q_world_body * (T_imu_lidar * Eigen::Vector3d(p.x, p.y, p.z)) + s.p_world;
      const Point wf = w.cast<float>();
      const std::array<std::int64_t, 3> key = {
          static_cast<std::int64_t>(std::floor(wf.x() / kOdoMapM)),
          static_cast<std::int64_t>(std::floor(wf.y() / kOdoMapM)),
          static_cast<std::int64_t>(std::floor(wf.z() / kOdoMapM))};
      if (seen.insert(key).second) world.push_back(wf);
    }
    out.inserts.push_back(std::move(world));
  }
  out.sweeps = out.inserts;
  if (!out.inserts.empty()) {
    out.queries = std::move(out.inserts.back());
    out.inserts.pop_back();
  }
  return out;
}

const SimData& sim_data(std::int64_t scene) {
  using liod::sim::MotionKind;
  using liod::sim::SceneKind;
  static const SimData street = simulate_world_sweeps(SceneKind::kStreet, MotionKind::kDrive, 4.0);
  static const SimData room = simulate_world_sweeps(SceneKind::kRoom, MotionKind::kHandheld, 3.0);
  static const SimData corridor =
      simulate_world_sweeps(SceneKind::kCorridor, MotionKind::kWalk, 4.0);
  return scene == 0 ? street : scene == 1 ? room : corridor;
}

/// Structure s of the BM_Sim benchmarks other than 0 (IkdTree): a VoxelHashMap with 0.5 m boxes,
/// the pattern s % 100 and voxels of 1 + s / 100 boxes (7/19/27: 0.5 m voxels, 107/127: 1 m).
VoxelHashMap make_sim_vox(std::int64_t structure) {
  return structure == 0
             ? make_vox(27, kOdoMapM, 1)
             : make_vox(structure % 100, kOdoMapM, 1 + static_cast<int>(structure / 100));
}

/// Structure codes of the BM_Sim benchmarks from 1000 on: a BucketKdTree of leaves of code - 1000
/// points (1016, 1032).
constexpr std::int64_t kSimBucket = 1000;

/// One of the structures the BM_Sim benchmarks compare (their second argument): IkdTree (0; 0.5 m
/// downsampling, background rebuilds on the lane as in the daemon), a BucketKdTree (kSimBucket +
/// leaf size) or make_sim_vox(structure).
class SimMap {
  enum class Kind : std::uint8_t { kIkd, kVox, kBucket };
  // The calls below go to the structure in use (defined first: their return type is deduced).
  template <class Fn>
  decltype(auto) visit(Fn&& fn) {
    return kind_ == Kind::kIkd ? fn(tree_) : kind_ == Kind::kBucket ? fn(bucket_) : fn(vox_);
  }
  template <class Fn>
  decltype(auto) visit(Fn&& fn) const {
    return kind_ == Kind::kIkd ? fn(tree_) : kind_ == Kind::kBucket ? fn(bucket_) : fn(vox_);
  }

 public:
  explicit SimMap(std::int64_t structure)
      : kind_(structure == 0           ? Kind::kIkd
              : structure > kSimBucket ? Kind::kBucket
                                       : Kind::kVox),
        tree_(make_tree(sim_ikd_config())),
        vox_(make_sim_vox(kind_ == Kind::kVox ? structure : 0)),
        bucket_(make_bucket(kind_ == Kind::kBucket ? structure - kSimBucket : 32, kOdoMapM)) {}

  void build(std::span<const Point> pts) {
    visit([&](auto& m) { m.build(pts); });
    if (kind_ == Kind::kIkd) tree_.sync_rebuild();
  }
  std::size_t add_points(std::span<const Point> pts) {
    return visit([&](auto& m) { return m.add_points(pts, true); });
  }
  std::size_t delete_box(const liod::Aabb3f& box) {
    return visit([&](auto& m) { return m.delete_box(box); });
  }
  std::size_t knn(const Point& q, float max_dist, std::vector<Point>& out,
                  std::vector<float>& d2) const {
    return visit([&](const auto& m) { return m.knn(q, 5, max_dist, out, d2); });
  }
  void flatten(std::vector<Point>& out) const {
    visit([&](const auto& m) { m.flatten(out); });
  }
  void set_memory_counters(benchmark::State& state) {
    if (kind_ == Kind::kIkd) {
      tree_.sync_rebuild();
      set_ikd_memory(state, tree_);
    } else if (kind_ == Kind::kBucket) {
      set_bucket_counters(state, bucket_);
    } else {
      set_vox_counters(state, vox_);
    }
  }

 private:
  static liod::IkdTreeConfig sim_ikd_config() {
    liod::IkdTreeConfig c;
    c.downsample_side_m = kOdoMapM;
    c.swap_only_on_sync = true;
    return c;
  }
  Kind kind_;
  IkdTree tree_;
  VoxelHashMap vox_;
  BucketKdTree bucket_;
};

/// 5-NN of the last sweep's points (max 5 m) in the map the earlier sweeps built by downsampled
/// inserts at 0.5 m. Arguments: scene (0 street drive, 1 room hand-held, 2 corridor walk) and
/// structure (0 IkdTree, 1016/1032 BucketKdTree, else make_sim_vox's code).
void BM_SimKnn5(benchmark::State& state) {
  const SimData& d = sim_data(state.range(0));
  SimMap map(state.range(1));
  for (const auto& s : d.inserts) map.add_points(s);
  std::vector<Point> pts;
  std::vector<float> d2;
  for (auto _ : state) {
    for (const Point& q : d.queries) {
      benchmark::DoNotOptimize(map.knn(q, kOdoMaxDistM, pts, d2));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * d.queries.size()));
  map.set_memory_counters(state);
  state.counters["queries"] = static_cast<double>(d.queries.size());
  std::vector<Point> content;
  map.flatten(content);
  set_recall_counters(state, content, d.queries, kOdoMaxDistM,
                      [&map](const Point& q, float r, std::vector<Point>& o,
                             std::vector<float>& s) { map.knn(q, r, o, s); });
}
BENCHMARK(BM_SimKnn5)
    ->ArgsProduct({{0, 1, 2}, {0, 7, 19, 27, 107, 119, 127, 1016, 1032}})
    ->Unit(benchmark::kMillisecond);

/// The map of BM_SimKnn5 (the ikd-Tree's content after the inserts; every structure keeps the
/// same points).
std::vector<Point> sim_base_map(const SimData& d) {
  SimMap m(0);
  for (const auto& s : d.inserts) m.add_points(s);
  std::vector<Point> base;
  m.flatten(base);
  return base;
}

/// Downsampled insert of the last sweep into the map of BM_SimKnn5 (the map restored, untimed,
/// before each insert). Arguments as BM_SimKnn5.
void BM_SimInsert(benchmark::State& state) {
  const SimData& d = sim_data(state.range(0));
  const std::vector<Point> base = sim_base_map(d);
  SimMap map(state.range(1));
  std::size_t added = 0;
  for (auto _ : state) {
    state.PauseTiming();
    map.build(base);
    state.ResumeTiming();
    added += map.add_points(d.queries);
  }
  state.counters["added_per_scan"] =
      static_cast<double>(added) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SimInsert)
    ->ArgsProduct({{0, 1, 2}, {0, 27, 127, 1016, 1032}})
    ->Unit(benchmark::kMillisecond);

/// Box deletes on the map of BM_SimKnn5: slabs of 1 m across the map (all y and z) sliding along
/// x from the map's start, the map restored (untimed) when they have swept it, as the map's cube
/// moving with the sensor and the free-space carver delete. Arguments as BM_SimKnn5.
void BM_SimDeleteBox(benchmark::State& state) {
  const SimData& d = sim_data(state.range(0));
  const std::vector<Point> base = sim_base_map(d);
  float x_min = std::numeric_limits<float>::infinity();
  float x_max = -x_min;
  for (const Point& p : base) {
    x_min = std::min(x_min, p.x());
    x_max = std::max(x_max, p.x());
  }
  SimMap map(state.range(1));
  map.build(base);
  float x = x_min;
  std::size_t deleted = 0;
  for (auto _ : state) {
    deleted += map.delete_box(liod::Aabb3f{Point(x, -1e4F, -1e4F), Point(x + kSlabM, 1e4F, 1e4F)});
    x += kSlabM;
    if (x > x_max) {
      state.PauseTiming();
      map.build(base);
      x = x_min;
      state.ResumeTiming();
    }
  }
  state.counters["deleted_per_box"] =
      static_cast<double>(deleted) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_SimDeleteBox)
    ->ArgsProduct({{0, 1, 2}, {0, 27, 127, 1016, 1032}})
    ->Unit(benchmark::kMicrosecond);

/// The recall of BM_SimKnn5 as the odometry meets it: every sweep after the first is queried
/// against the map of the sweeps before it (true poses), then inserted. Not a timing (one pass).
/// Arguments as BM_SimKnn5.
void BM_SimRecall(benchmark::State& state) {
  const SimData& d = sim_data(state.range(0));
  for (auto _ : state) {
    SimMap map(state.range(1));
    RecallTally tally;
    std::vector<Point> content;
    for (std::size_t i = 0; i < d.sweeps.size(); ++i) {
      if (i > 0) {
        map.flatten(content);
        tally.add(content, d.sweeps[i], kOdoMaxDistM,
                  [&map](const Point& q, float r, std::vector<Point>& o, std::vector<float>& s) {
                    map.knn(q, r, o, s);
                  });
      }
      map.add_points(d.sweeps[i]);
    }
    tally.report(state);
  }
}
BENCHMARK(BM_SimRecall)
    ->ArgsProduct({{0, 1, 2}, {0, 7, 19, 27, 107, 119, 127, 1016, 1032}})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
