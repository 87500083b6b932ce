#pragma once
/// @file prior_map.hpp
/// The prior map around the estimator (issue 17), shared by liod-replay and the daemon: with
/// mapping.mode localization or mapping_on_prior, the tiles of mapping.prior_map (map_file.hpp)
/// within mapping.prior_tile_radius of the sensor are kept in the estimator's map
/// (Odometry::add_map_points) and the ones left behind dropped from it (remove_map_box), so a
/// prior map far larger than the local window costs memory only for the tiles in range. The
/// caller runs update() between scans (it reads the file: not on a hard real-time path).
///
/// In mapping_on_prior the scans add to the map too; a dropped tile keeps those additions here
/// (in memory, for the tiles the route touched), is loaded from them when it is wanted again, and
/// is saved with them.

#include <Eigen/Core>
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <limits>
#include <optional>
#include <string>
#include <unordered_map>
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
    return std::optional<PriorMapKeeper>(
        PriorMapKeeper(std::move(*tiles), m.mode == MapMode::kMappingOnPrior));
  }

  /// The tiles around `position` (world = map frame [m]) into `odometry`, the far ones out. In
  /// mapping_on_prior a tile is taken out with what the scans added to it (its points in the
  /// estimator's map then), kept here and put back when it is wanted again, and saved so.
  std::expected<void, std::string> update(Odometry& odometry, const Eigen::Vector3d& position) {
    if (auto ok = tiles_.update(position, added_, dropped_); !ok) return ok;
    if (!added_.empty()) odometry.add_map_points(added_);
    for (const std::size_t i : tiles_.last_loaded_edited()) odometry.add_map_points(edited_[i]);
    if (extend_ && !tiles_.last_dropped().empty()) odometry.map_points(scratch_);
    for (const std::size_t i : tiles_.last_dropped()) {
      const Aabb3f box = tile_box(tiles_.index().tiles[i]);
      if (extend_) {
        std::vector<Eigen::Vector3f>& kept = edited_[i];
        kept.clear();
        for (const Eigen::Vector3f& p : scratch_) {
          if (p.x() >= box.min.x() && p.x() < box.max.x() && p.y() >= box.min.y() &&
              p.y() < box.max.y()) {
            kept.push_back(p);
          }
        }
        tiles_.set_edited(i);
      }
      odometry.remove_map_box(box);
    }
    max_tiles_ = std::max(max_tiles_, tiles_.loaded_tiles());
    max_points_ = std::max(max_points_, tiles_.loaded_points());
    return {};
  }

  /// Appends the prior map's tiles not loaded now (a save of the extended map keeps them; in
  /// mapping_on_prior the dropped tiles as they were extended).
  std::expected<void, std::string> append_unloaded(std::vector<Eigen::Vector3f>& out) const {
    if (auto ok = tiles_.read_unloaded(out); !ok) return ok;
    for (const auto& [i, points] : edited_) {
      if (!tiles_.loaded(i)) out.insert(out.end(), points.begin(), points.end());
    }
    return {};
  }

  /// Tiles taken out with their additions (mapping_on_prior) and the points they hold.
  std::size_t edited_tiles() const { return edited_.size(); }

  std::size_t tiles() const { return tiles_.index().tiles.size(); }
  std::uint64_t points() const { return tiles_.index().points; }
  std::size_t loaded_tiles() const { return tiles_.loaded_tiles(); }
  std::size_t max_loaded_tiles() const { return max_tiles_; }
  std::uint64_t max_loaded_points() const { return max_points_; }

 private:
  PriorMapKeeper(dataset::PriorMapTiles tiles, bool extend)
      : tiles_(std::move(tiles)), extend_(extend) {}

  /// A tile's square in x-y, all heights.
  Aabb3f tile_box(const dataset::MapTile& t) const {
    const double side = tiles_.index().info.tile_side_m;
    Aabb3f box;
    box.min = Eigen::Vector3f(static_cast<float>(t.ix * side), static_cast<float>(t.iy * side),
                              -std::numeric_limits<float>::max());
    box.max =
        Eigen::Vector3f(static_cast<float>((t.ix + 1) * side),
                        static_cast<float>((t.iy + 1) * side), std::numeric_limits<float>::max());
    return box;
  }

  dataset::PriorMapTiles tiles_;
  bool extend_ = false;  // mapping_on_prior: dropped tiles keep their additions
  std::unordered_map<std::size_t, std::vector<Eigen::Vector3f>> edited_;
  std::vector<Eigen::Vector3f> scratch_;
  std::vector<Eigen::Vector3f> added_;
  std::vector<dataset::MapTile> dropped_;
  std::size_t max_tiles_ = 0;
  std::uint64_t max_points_ = 0;
};

}  // namespace liod::setup
