/// @file map_voxel.cpp
/// The downsampling voxel of the exact maps (map_voxel.hpp).

#include "liod/core/map_voxel.hpp"

#include <algorithm>
#include <cmath>
#include <tuple>

namespace liod::map_voxel {

namespace {

/// Voxel indices are clamped to this magnitude before the integer conversion.
constexpr double kMaxVoxelIndex = 1e15;
/// The voxel search box is grown by this fraction of the side so that rounding in
/// floor(x / side) never hides a point of the voxel; the exact test is on the index.
constexpr float kVoxelSearchMargin = 0.01F;
/// Slack [m] (plus kHintRelativeMargin of the query's magnitude) added to the reach a k-NN hint
/// must cover before it proves a voxel empty, for the float rounding of stored distances.
constexpr double kHintMargin_m = 1e-3;
constexpr double kHintRelativeMargin = 1e-6;

}  // namespace

Key key_of(const float* p, double side) {
  Key key{};
  for (int i = 0; i < 3; ++i) {
    const double v = std::floor(static_cast<double>(p[i]) / side);
    key[static_cast<std::size_t>(i)] =
        static_cast<std::int64_t>(std::clamp(v, -kMaxVoxelIndex, kMaxVoxelIndex));
  }
  return key;
}

Aabb3f search_box(const Key& key, double side) {
  Aabb3f b;
  const double margin = kVoxelSearchMargin * side;
  for (int i = 0; i < 3; ++i) {
    const double lo = static_cast<double>(key[static_cast<std::size_t>(i)]) * side;
    b.min[i] = static_cast<float>(lo - margin);
    b.max[i] = static_cast<float>(lo + side + margin);
  }
  return b;
}

double centre_sq_dist(const float* p, const Key& key, double side) {
  double d = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double c = (static_cast<double>(key[static_cast<std::size_t>(i)]) + 0.5) * side;
    const double e = static_cast<double>(p[i]) - c;
    d += e * e;
  }
  return d;
}

std::size_t nearest_to_centre(std::span<const Eigen::Vector3f> pts, const Key& key, double side,
                              double& d_best) {
  std::size_t best = 0;
  d_best = centre_sq_dist(pts[0].data(), key, side);
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double d = centre_sq_dist(pts[i].data(), key, side);
    if (d < d_best || (d == d_best && lexicographic_less(pts[i], pts[best]))) {
      best = i;
      d_best = d;
    }
  }
  return best;
}

bool hints_usable(std::size_t n, const KnnHints& hints, std::uint64_t version) {
  return hints.tree_version == version && hints.k > 0 && hints.queries.size() == n &&
         hints.counts.size() == n && hints.neighbors.size() == n * hints.k;
}

void plan_hinted_insert(std::span<const Eigen::Vector3f> points, const KnnHints& hints, double side,
                        std::vector<HintedCandidate>& plain, std::vector<std::size_t>& full) {
  plain.clear();
  full.clear();
  const double max_dist = static_cast<double>(hints.max_dist_m);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    if (!p.allFinite()) {
      continue;
    }
    const Key key = key_of(p.data(), side);
    // Every point of the voxel lies in this box, so the exact (double) key test runs only for
    // neighbours inside it.
    const Aabb3f voxel_box = search_box(key, side);
    const double d_new = centre_sq_dist(p.data(), key, side);
    const std::size_t found = std::min<std::size_t>(hints.counts[i], hints.k);
    const Eigen::Vector3f* nb = hints.neighbors.data() + i * hints.k;
    std::size_t in_voxel = 0;
    std::size_t existing = 0;
    bool existing_wins = false;
    for (std::size_t j = 0; j < found; ++j) {
      if (voxel_box.contains(nb[j]) && key_of(nb[j].data(), side) == key) {
        ++in_voxel;
        existing = j;
        existing_wins = existing_wins || centre_sq_dist(nb[j].data(), key, side) <= d_new;
      }
    }
    if (existing_wins) {
      continue;  // the voxel keeps its (single) point, as the full insert would
    }
    if (in_voxel == 1) {
      // A downsampled map holds at most one point per voxel: this one, which p beats.
      plain.push_back({key, d_new, i, true, nb[existing]});
      continue;
    }
    bool proven_empty = false;
    const Eigen::Vector3f& q = hints.queries[i];
    if (in_voxel == 0 && q.allFinite()) {
      // Every point of V lies within |p - q| + (p's farthest corner of V) of q.
      double corner_sq = 0.0;
      for (int a = 0; a < 3; ++a) {
        const double lo = static_cast<double>(key[static_cast<std::size_t>(a)]) * side;
        const double pa = static_cast<double>(p[a]);
        const double e = std::max(std::abs(pa - lo), std::abs(lo + side - pa));
        corner_sq += e * e;
      }
      const double reach = (p - q).cast<double>().norm() + std::sqrt(corner_sq) + kHintMargin_m +
                           kHintRelativeMargin * q.cast<double>().norm();
      if (found == hints.k) {
        proven_empty = (nb[found - 1] - q).cast<double>().norm() > reach;
      } else {
        proven_empty = reach < max_dist;
      }
    }
    if (proven_empty) {
      plain.push_back({key, d_new, i, false, Eigen::Vector3f::Zero()});
    } else {
      full.push_back(i);
    }
  }
  // One point per voxel: the nearest its centre, the earliest of equals (as sequential
  // downsampled inserts keep the first of equally near points).
  std::sort(plain.begin(), plain.end(), [](const auto& a, const auto& b) {
    return std::tie(a.key, a.centre_sq_dist, a.index) < std::tie(b.key, b.centre_sq_dist, b.index);
  });
  plain.erase(std::unique(plain.begin(), plain.end(),
                          [](const auto& a, const auto& b) { return a.key == b.key; }),
              plain.end());
}

}  // namespace liod::map_voxel
