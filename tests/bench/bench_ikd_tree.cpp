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
#include <limits>
#include <nanoflann.hpp>
#include <random>
#include <unordered_set>
#include <vector>

#include "liod/core/ikd_tree.hpp"
#include "liod/runtime/thread_executor.hpp"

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
IkdTree make_tree() {
  static liod::runtime::ThreadExecutor lane({.pool_threads = 0, .background_lane = true});
  auto t = IkdTree::create(ikd_config(), lane);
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
void BM_IkdKnn5LidarScan(benchmark::State& state) {
  IkdTree tree = make_tree();
  tree.build(data().map);
  std::vector<Point> pts;
  std::vector<float> d2;
  const float unlimited = std::numeric_limits<float>::infinity();
  for (auto _ : state) {
    for (const Point& q : data().lidar_scan) {
      benchmark::DoNotOptimize(tree.knn(q, 5, unlimited, pts, d2));
    }
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * data().lidar_scan.size()));
  state.counters["queries"] = static_cast<double>(data().lidar_scan.size());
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
void BM_IkdInsertDownsampled(benchmark::State& state) {
  const Data& d = data();
  IkdTree tree = make_tree();
  tree.build(d.map);
  std::size_t s = 0;
  std::size_t added = 0;
  for (auto _ : state) {
    added += tree.add_points(d.scans[s], true);
    s = (s + 1) % kScans;
  }
  state.counters["added_per_scan"] =
      static_cast<double>(added) / static_cast<double>(state.iterations());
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
void BM_IkdDeleteBox(benchmark::State& state) {
  const Data& d = data();
  IkdTree tree = make_tree();
  tree.build(d.map);
  int slab = 0;
  std::size_t deleted = 0;
  for (auto _ : state) {
    const float x0 = -kStreetHalfLengthM + static_cast<float>(slab) * kSlabM;
    const liod::Aabb3f box{Point(x0, -100.0F, -100.0F), Point(x0 + kSlabM, 100.0F, 100.0F)};
    deleted += tree.delete_box(box);
    if (++slab == kSlabsPerMap) {
      state.PauseTiming();
      tree.build(d.map);
      slab = 0;
      state.ResumeTiming();
    }
  }
  state.counters["deleted_per_box"] =
      static_cast<double>(deleted) / static_cast<double>(state.iterations());
}
BENCHMARK(BM_IkdDeleteBox)->Unit(benchmark::kMicrosecond);

}  // namespace
