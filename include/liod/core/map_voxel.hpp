#pragma once
/// @file map_voxel.hpp
/// The on-tree downsampling voxel that the exact map structures share (ikd_tree.hpp,
/// bucket_kd_tree.hpp): its index, its search box, the distance to its centre, which of its points
/// stays, and the plan of a downsampled insert with k-NN hints (IkdTree::add_points_downsampled's
/// rule). The voxel of side `side` [m] containing p has the index floor(p / side) per axis,
/// computed in double (clamped to +-1e15).

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "liod/core/ikd_tree.hpp"  // Aabb3f, KnnHints

namespace liod::map_voxel {

using Key = std::array<std::int64_t, 3>;

Key key_of(const float* p, double side);
/// A box holding every point of voxel `key` (its bounds grown by 1 % of the side, so that the
/// rounding of floor(x / side) never hides one); the exact membership test is key_of(p) == key.
Aabb3f search_box(const Key& key, double side);
/// Squared distance [m^2] in double from p to the centre of voxel `key`.
double centre_sq_dist(const float* p, const Key& key, double side);
/// The order of (x, y, z) that breaks ties between points equally near a voxel's centre.
inline bool lexicographic_less(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  return a.x() != b.x() ? a.x() < b.x() : (a.y() != b.y() ? a.y() < b.y() : a.z() < b.z());
}
/// Index of the point of `pts` (non-empty) nearest the centre of voxel `key`, the lexicographically
/// smallest (x, y, z) among equally near ones; its centre distance in d_best.
std::size_t nearest_to_centre(std::span<const Eigen::Vector3f> pts, const Key& key, double side,
                              double& d_best);

/// A point of a hinted batch whose voxel the hints proved empty, or proved to hold one point
/// farther from the centre (`replaced`, which the point replaces).
struct HintedCandidate {
  Key key;
  double centre_sq_dist;
  std::size_t index;  ///< in the batch
  bool replaces;
  Eigen::Vector3f replaced;
};

/// Whether `hints` belong to a batch of n points on a map at `version`.
bool hints_usable(std::size_t n, const KnnHints& hints, std::uint64_t version);

/// Sorts a usable hinted batch (see IkdTree::add_points_downsampled): points whose hint shows their
/// voxel keeping its own point are dropped; `plain` gets, per voxel, the one point to insert
/// without a voxel search (the nearest the centre, the earliest of equals), sorted by voxel;
/// `full` the indices of the points that need the full downsampled insert, in batch order. Both
/// are cleared first.
void plan_hinted_insert(std::span<const Eigen::Vector3f> points, const KnnHints& hints, double side,
                        std::vector<HintedCandidate>& plain, std::vector<std::size_t>& full);

}  // namespace liod::map_voxel
