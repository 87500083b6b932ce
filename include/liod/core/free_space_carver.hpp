#pragma once
/// @file free_space_carver.hpp
/// Map hygiene against moving objects: map points that a later scan's rays pass through are
/// deleted (free-space carving).
///
/// Each call takes one scan at its final pose: its deskewed points (LiDAR frame at the scan end)
/// are binned into a spherical range image (azimuth x elevation bins of bin_deg), keeping the
/// nearest return per bin, and that image is min-filtered over each bin's 3x3 neighbourhood.
/// Every valid map point within `range` of the sensor is projected into the image: it is "seen
/// through" (a miss) when it lies more than `margin` in front of every return of its bin's
/// neighbourhood, i.e. the rays of this scan went on past it in every direction around it (a
/// car that drove away, a pedestrian gone); it is "seen" (a hit, its count forgotten) when it
/// lies within `margin` of its own bin's nearest return. Bins without returns give no evidence
/// (sky, out of the vertical field of view, blind zone), and a point behind the returns is
/// occluded, not missed. After `misses` misses a point is deleted from the map (ikd-Tree
/// point-wise delete). The neighbourhood minimum keeps points on edges, thin structures and
/// grazing surfaces (whose own bin may hold a far return through a gap) from counting as
/// missed: a static wall or pole is seen in its neighbourhood on every scan.
///
/// Miss counts live in a fixed-capacity open-addressing table keyed by the point's exact
/// coordinates (allocated once); when it fills to half, it is cleared (partial counts are
/// forgotten, counted in table_resets). With the scratch buffers at their high-water marks a
/// call allocates nothing. Cost per call: O(image bins + scan points + map points in range).
/// Not thread-safe; no I/O.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "liod/core/local_map.hpp"
#include "liod/types/point.hpp"

namespace liod {

struct CarveConfig {
  int misses = 5;        ///< misses before a map point is deleted; 0: carving off
  double range = 30.0;   ///< map points within this of the sensor are tested [m]
  double margin = 0.5;   ///< in front of the returns by more than this is a miss [m]
  double bin_deg = 1.0;  ///< range image bin, azimuth and elevation [deg]
  double blind = 0.5;    ///< map points nearer than this to the sensor are not tested [m]
  double voxel_m = 0.5;  ///< the map's voxel (filter_size_map) [m], for the reservations
  /// Slots of the miss table (a power of two is used, at least this).
  std::size_t table_slots = 1U << 16;
};

/// Counters of one carve() call.
struct CarveStats {
  std::size_t tested = 0;   ///< map points projected into the image
  std::size_t missed = 0;   ///< of them, seen through by this scan
  std::size_t deleted = 0;  ///< deleted from the map by this call
};

class FreeSpaceCarver {
 public:
  explicit FreeSpaceCarver(const CarveConfig& config);

  bool enabled() const { return config_.misses > 0; }

  /// One scan: `points_lidar` in the LiDAR frame at the scan end, the LiDAR's pose in the map's
  /// frame (p_map = R p_lidar + t). Deletes the map points that reached `misses`.
  CarveStats carve(LocalMap& map, const Eigen::Matrix3d& R_map_lidar,
                   const Eigen::Vector3d& t_map_lidar, std::span<const LidarPoint> points_lidar);

  /// Times the miss table was full and cleared since construction.
  std::size_t table_resets() const { return table_resets_; }
  /// Points with a pending miss count.
  std::size_t pending() const { return used_slots_; }

 private:
  struct Slot {
    Eigen::Vector3f p = Eigen::Vector3f::Zero();
    std::uint32_t scan = 0;  ///< the call that last counted it (a point counts once a call)
    std::uint8_t misses = 0;
    bool used = false;
  };
  /// The slot of p (found or newly claimed), or nullptr when the probe finds no room.
  Slot* slot_of(const Eigen::Vector3f& p, bool claim);
  /// Image bin of a LiDAR-frame direction, or -1 outside the image.
  int bin_of(const Eigen::Vector3f& p, float& range) const;

  CarveConfig config_;
  int n_az_ = 0;
  int n_el_ = 0;
  float inv_bin_rad_ = 0.0F;
  std::vector<float> nearest_;  ///< per bin, the nearest return [m] (inf: none)
  std::vector<float> dilated_;  ///< nearest_ min-filtered over 3x3 bins
  std::vector<float> row_min_;  ///< nearest_ min-filtered over 3 azimuth bins (scratch)
  /// Elevation rows [lo, hi) of nearest_ and of dilated_ the last call wrote (the rest is inf).
  std::size_t rows_lo_ = 0;
  std::size_t rows_hi_ = 0;
  std::size_t dilated_lo_ = 0;
  std::size_t dilated_hi_ = 0;
  std::vector<Slot> table_;
  std::size_t used_slots_ = 0;
  std::size_t table_resets_ = 0;
  std::uint32_t scan_ = 0;  ///< calls so far
  std::vector<Eigen::Vector3f> candidates_;
  std::vector<Eigen::Vector3f> to_delete_;
};

}  // namespace liod
