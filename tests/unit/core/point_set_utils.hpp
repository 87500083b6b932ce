#pragma once
/// Helpers shared by the map tests (IkdTree, VoxelHashMap): point sets compared as sorted
/// vectors and the squared distance formula the maps' knn documents.

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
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

}  // namespace liod::test_support
