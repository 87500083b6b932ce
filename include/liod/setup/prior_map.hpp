#pragma once
/// @file prior_map.hpp
/// The prior map around the estimator (issue 17), shared by liod-replay and the daemon: with
/// mapping.mode localization or mapping_on_prior, the tiles of mapping.prior_map (map_file.hpp)
/// within mapping.prior_tile_radius of the sensor are kept in the estimator's map
/// (Odometry::add_map_points) and the ones left behind dropped from it (remove_map_box), so a
/// prior map far larger than the local window costs memory only for the tiles in range. The
/// caller runs update() between scans (it reads the file: not on a hard real-time path).
///
/// In mapping_on_prior the scans add to the map too; a dropped tile takes those additions with
/// it (they are not written back to the file).

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "liod/config/app_config.hpp"
#include "liod/core/odometry.hpp"
#include "liod/core/odometry_config.hpp"
#include "liod/dataset/map_file.hpp"

namespace liod::setup {

class PriorMapKeeper {
 public:
  /// nullopt in mapping.mode odometry; an error when a prior mode has no readable prior_map.
  static std::expected<std::optional<PriorMapKeeper>, std::string> open(const MapConfig& m) {
    if (m.mode == MapMode::kOdometry) return std::optional<PriorMapKeeper>{};
    if (m.prior_map.empty()) {
      return std::unexpected("mapping.mode " + std::string(config::to_string(m.mode)) +
                             " needs mapping.prior_map (a map file)");
    }
    auto tiles = dataset::PriorMapTiles::open(m.prior_map, m.prior_tile_radius);
    if (!tiles) return std::unexpected("mapping.prior_map: " + tiles.error());
    return std::optional<PriorMapKeeper>(PriorMapKeeper(std::move(*tiles)));
  }

  /// The tiles around `position` (world = map frame [m]) into `odometry`, the far ones out.
  std::expected<void, std::string> update(Odometry& odometry, const Eigen::Vector3d& position) {
    if (auto ok = tiles_.update(position, added_, dropped_); !ok) return ok;
    if (!added_.empty()) odometry.add_map_points(added_);
    const double side = tiles_.index().info.tile_side_m;
    for (const dataset::MapTile& t : dropped_) {
      Aabb3f box;
      box.min = Eigen::Vector3f(static_cast<float>(t.ix * side), static_cast<float>(t.iy * side),
                                -std::numeric_limits<float>::max());
      box.max =
          Eigen::Vector3f(static_cast<float>((t.ix + 1) * side),
                          static_cast<float>((t.iy + 1) * side), std::numeric_limits<float>::max());
      odometry.remove_map_box(box);
    }
    max_tiles_ = std::max(max_tiles_, tiles_.loaded_tiles());
    max_points_ = std::max(max_points_, tiles_.loaded_points());
    return {};
  }

  /// Appends the prior map's tiles not loaded now (a save of the extended map keeps them).
  std::expected<void, std::string> append_unloaded(std::vector<Eigen::Vector3f>& out) const {
    return tiles_.read_unloaded(out);
  }

  std::size_t tiles() const { return tiles_.index().tiles.size(); }
  std::uint64_t points() const { return tiles_.index().points; }
  std::size_t loaded_tiles() const { return tiles_.loaded_tiles(); }
  std::size_t max_loaded_tiles() const { return max_tiles_; }
  std::uint64_t max_loaded_points() const { return max_points_; }

 private:
  explicit PriorMapKeeper(dataset::PriorMapTiles tiles) : tiles_(std::move(tiles)) {}

  dataset::PriorMapTiles tiles_;
  std::vector<Eigen::Vector3f> added_;
  std::vector<dataset::MapTile> dropped_;
  std::size_t max_tiles_ = 0;
  std::uint64_t max_points_ = 0;
};

}  // namespace liod::setup
