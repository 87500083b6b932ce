#pragma once
/// @file sorted_top_k.hpp
/// The k nearest so far, kept sorted in the caller's arrays: the insertion step that the maps'
/// k-NN searches share (ikd_tree.cpp, voxel_hash_map.cpp).

#include <cstddef>

namespace liod {

/// Inserts the candidate (d2, p) into sq[0, count) / pts[0, count), ascending in sq: count grows
/// up to k, and when it is k already the farthest entry drops out. The caller has checked that d2
/// belongs in the result (below sq[k - 1] once count == k).
template <typename P>
inline void insert_sorted_top_k(float* sq, P* pts, std::size_t& count, std::size_t k, float d2,
                                const P& p) {
  std::size_t i = count < k ? count++ : k - 1;
  while (i > 0 && sq[i - 1] > d2) {
    sq[i] = sq[i - 1];
    pts[i] = pts[i - 1];
    --i;
  }
  sq[i] = d2;
  pts[i] = p;
}

}  // namespace liod
