#pragma once
/// @file point_filter.hpp
/// Scan preprocessing: range ("blind") filter with point_filter_num decimation, and a hash-based
/// O(n) voxel-grid downsampler. Both reuse their buffers: no heap allocation once warmed up.

#include <cstdint>
#include <span>
#include <vector>

#include "liod/core/odometry_config.hpp"
#include "liod/types/point.hpp"

namespace liod {

/// The decimation step for a sweep of `sweep_points` points: point_filter_num when it is >= 1,
/// else round(sweep_points / target_points), at least 1 (at most 1000).
int decimation_step(const PreprocessConfig& config, std::size_t sweep_points);

/// Keeps the points of a sweep whose range from the LiDAR origin lies in [blind, max_range], that
/// are finite, and that are every decimation_step()-th of those (counting from the first kept one).
/// `out` is cleared first. Returns the number of points rejected by range or as non-finite.
std::size_t range_filter(std::span<const LidarPoint> in, const PreprocessConfig& config,
                         std::vector<LidarPoint>& out);

/// Voxel-grid downsampling: one point per occupied cube of side `voxel_m`, at the centroid of the
/// cube's points; intensity is averaged; offset_ns and ring are those of the cube's first point.
/// Cubes are keyed by floor(coordinate / voxel_m) with 21 bits per axis (+-1M cells, so e.g.
/// +-500 km at 0.5 m). Output order: the order in which cubes are first seen (deterministic).
/// Not thread-safe (it owns scratch buffers); one instance per thread.
class VoxelFilter {
 public:
  void filter(std::span<const LidarPoint> in, double voxel_m, std::vector<LidarPoint>& out);

 private:
  struct Cell {
    std::uint64_t key;
    std::uint32_t index;  // into sums_
  };
  struct Sum {
    double x, y, z, intensity;
    std::uint32_t count;
    std::uint32_t first;  // index of the first point in the input
  };
  std::vector<Cell> table_;  // open addressing, linear probing; key 0 = empty (keys are offset)
  std::vector<Sum> sums_;
};

}  // namespace liod
