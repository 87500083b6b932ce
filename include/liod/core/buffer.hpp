#pragma once
/// @file buffer.hpp

#include <bit>
#include <cstddef>
#include <vector>

namespace liod {

/// Makes room for n elements in a reused scratch vector, growing to twice the next power of two
/// when it must grow, so that a buffer which tracks a slowly rising high-water mark (the largest
/// scan so far) reallocates a handful of times in a run instead of on every new maximum.
template <typename T, typename A>
void reserve_scratch(std::vector<T, A>& v, std::size_t n) {
  if (v.capacity() < n) v.reserve(2 * std::bit_ceil(n));
}

}  // namespace liod
