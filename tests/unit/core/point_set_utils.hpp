#pragma once
/// Helpers shared by the map tests (IkdTree, VoxelHashMap, BucketKdTree): point sets compared as
/// sorted vectors, the squared distance formula the maps' knn documents and k-NN hints for the
/// trees' hinted inserts.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <tuple>
#include <vector>

namespace liod::test_support {

inline bool less_xyz(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return std::tie(a.x(), a.y(), a.z()) < std::tie(b.x(), b.y(), b.z());
}

inline std::vector<Eigen::Vector3f> sorted(std::vector<Eigen::Vector3f> v) {
  std::sort(v.begin(), v.end(), less_xyz);
  return v;
}

/// (dx*dx + dy*dy) + dz*dz in float, as IkdTree::knn and VoxelHashMap::knn document.
inline float sq_dist(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const float dx = a.x() - b.x();
  const float dy = a.y() - b.y();
  const float dz = a.z() - b.z();
  return (dx * dx + dy * dy) + dz * dz;
}

/// Downsample box (voxel) index floor(p / side) per axis in double, as the maps document.
inline std::array<std::int64_t, 3> voxel_of(const Eigen::Vector3f& p, double side) {
  return {static_cast<std::int64_t>(std::floor(static_cast<double>(p.x()) / side)),
          static_cast<std::int64_t>(std::floor(static_cast<double>(p.y()) / side)),
          static_cast<std::int64_t>(std::floor(static_cast<double>(p.z()) / side))};
}

/// Squared distance [m^2] in double from p to the centre of box `k` of side `side`.
inline double centre_sq_dist(const Eigen::Vector3f& p, const std::array<std::int64_t, 3>& k,
                             double side) {
  double d = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double c = (static_cast<double>(k[static_cast<std::size_t>(i)]) + 0.5) * side;
    const double e = static_cast<double>(p[i]) - c;
    d += e * e;
  }
  return d;
}

/// k-NN hints for `batch` from queries made near each point (as an IEKF iteration leaves them).
struct Hints {
  std::vector<Eigen::Vector3f> queries;
  std::vector<Eigen::Vector3f> neighbors;
  std::vector<std::uint8_t> counts;
};

/// The hints of `tree` (any map with IkdTree::knn's call) for `batch`: each query is the point
/// plus N(0, jitter_m) per axis; neighbour slots beyond the count are padded with the query.
template <class Tree>
Hints make_hints(const Tree& tree, const std::vector<Eigen::Vector3f>& batch, std::size_t k,
                 float max_dist_m, float jitter_m, std::mt19937& rng) {
  std::normal_distribution<float> n(0.0F, jitter_m);
  Hints h;
  std::vector<Eigen::Vector3f> out;
  std::vector<float> sq;
  for (const Eigen::Vector3f& p : batch) {
    const Eigen::Vector3f q = p + Eigen::Vector3f(n(rng), n(rng), n(rng));
    tree.knn(q, k, max_dist_m, out, sq);
    h.queries.push_back(q);
    h.counts.push_back(static_cast<std::uint8_t>(out.size()));
    for (std::size_t j = 0; j < k; ++j) h.neighbors.push_back(j < out.size() ? out[j] : q);
  }
  return h;
}

}  // namespace liod::test_support
