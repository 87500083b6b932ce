#pragma once
/// @file map_file.hpp
/// liod's map file (issue 17): a binary PCD (version 0.7) that PCL, CloudCompare and Open3D read
/// as it is, with the fields `x y z intensity` (float32; the map keeps no intensity, so it is 0),
/// whose points are ordered by square tiles of the x-y plane and whose header comments carry what
/// liod needs to load it again. The comment lines (PCD readers skip lines starting with '#'):
///
///   # liod map 1                       format version of these comments
///   # liod frame NAME                  the frame the points are in (e.g. map)
///   # liod origin tx ty tz qx qy qz qw  pose of that frame in the recording's first odometry
///                                      frame (the identity for a map of one run); informative
///   # liod version X.Y.Z               the liod that wrote it
///   # liod tile_side S                 tile side [m]
///   # liod tiles N                     N lines follow:
///   # liod tile IX IY FIRST COUNT      points [FIRST, FIRST + COUNT) lie in the tile
///                                      [IX S, (IX + 1) S) x [IY S, (IY + 1) S)
///
/// Tiles appear in increasing (IX, IY) order and cover the points in order, so a loader reads only
/// the tiles near the robot by seeking to FIRST * 16 bytes past the header (read_map_tiles): a
/// prior map far larger than the local window costs memory only for the tiles in range.
/// A PCD without these comments (another tool's) is read whole as one tile.
///
/// Writing is atomic: the file is written under a temporary name in the same directory, flushed
/// to the disk (fsync), renamed over the target, and the directory flushed, so a power cut or a
/// kill during a save leaves either the previous map or the new one, never a broken file.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <expected>
#include <filesystem>
#include <functional>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace liod::dataset {

/// What a map file says about itself.
struct MapFileInfo {
  std::string frame = "map";
  Eigen::Isometry3d origin = Eigen::Isometry3d::Identity();
  std::string liod_version;
  double tile_side_m = 20.0;  ///< > 0
};

struct MapTile {
  std::int32_t ix = 0;
  std::int32_t iy = 0;
  std::uint64_t first = 0;  ///< index of its first point in the file
  std::uint64_t count = 0;
};

/// A map file's header: its info, tiles and where the point data begins.
struct MapFileIndex {
  MapFileInfo info;
  std::vector<MapTile> tiles;
  std::uint64_t points = 0;
  std::uint64_t data_offset = 0;  ///< bytes from the file's start to the first point
  bool liod_map = false;          ///< false: another tool's PCD (tiles: one covering it all)
};

/// The tile (ix, iy) of a point for a tile side [m].
std::pair<std::int32_t, std::int32_t> map_tile_of(const Eigen::Vector3f& p, double tile_side_m);

/// Writes `points` (non-finite ones are dropped) atomically to `path` (see the file comment).
/// The error names the file and the failed step.
std::expected<void, std::string> write_map(const std::filesystem::path& path,
                                           std::span<const Eigen::Vector3f> points,
                                           const MapFileInfo& info);

/// Reads a map file's header (liod's or any binary PCD with float x y z first).
std::expected<MapFileIndex, std::string> read_map_index(const std::filesystem::path& path);

/// Appends to `out` the points of the tiles of `index` for which `wanted(tile)` is true, reading
/// only those byte ranges.
std::expected<void, std::string> read_map_tiles(const std::filesystem::path& path,
                                                const MapFileIndex& index,
                                                const std::function<bool(const MapTile&)>& wanted,
                                                std::vector<Eigen::Vector3f>& out);

/// Every point of a map file (liod's, or any PCD read_pcd reads: binary or ASCII).
std::expected<std::vector<Eigen::Vector3f>, std::string> read_map(
    const std::filesystem::path& path);

/// The tiles of a prior map kept loaded around a moving sensor (issue 17): those whose square
/// comes within `radius_m` of the sensor's x-y position are read from the file; those farther
/// than radius_m plus one tile side (hysteresis, so a sensor on a tile border does not load and
/// drop the same tile every scan) are handed back to be dropped from the live map. Memory: the
/// index, and the points of the tiles in range while the caller holds them.
class PriorMapTiles {
 public:
  static std::expected<PriorMapTiles, std::string> open(const std::filesystem::path& path,
                                                        double radius_m);

  /// For a sensor at `position` [m]: appends the points of newly wanted tiles to `added` and
  /// the tiles to drop to `dropped` (both cleared first).
  std::expected<void, std::string> update(const Eigen::Vector3d& position,
                                          std::vector<Eigen::Vector3f>& added,
                                          std::vector<MapTile>& dropped);

  /// Appends to `out` the points of the tiles not loaded now (for a save that keeps them), except
  /// the edited ones (their points are the caller's).
  std::expected<void, std::string> read_unloaded(std::vector<Eigen::Vector3f>& out) const;

  /// Tile `i` (of index().tiles) is the caller's from now on (mapping_on_prior: extended, then
  /// dropped): update() no longer reads it from the file, it lists it in last_loaded_edited().
  void set_edited(std::size_t i) { edited_[i] = 1; }
  [[nodiscard]] bool edited(std::size_t i) const { return edited_[i] != 0; }
  /// The last update()'s dropped tiles and its newly wanted edited ones (indices of index().tiles).
  [[nodiscard]] const std::vector<std::size_t>& last_dropped() const { return dropped_i_; }
  [[nodiscard]] const std::vector<std::size_t>& last_loaded_edited() const { return edited_i_; }

  const MapFileIndex& index() const { return index_; }
  std::size_t loaded_tiles() const;
  [[nodiscard]] bool loaded(std::size_t i) const { return loaded_[i] != 0; }
  std::uint64_t loaded_points() const;

 private:
  PriorMapTiles(std::filesystem::path path, MapFileIndex index, double radius_m);
  /// Distance [m] in x-y from p to tile t's square (0 inside).
  double distance(const MapTile& t, const Eigen::Vector3d& p) const;

  std::filesystem::path path_;
  MapFileIndex index_;
  double radius_m_;
  std::vector<std::uint8_t> loaded_;  ///< per tile of index_
  std::vector<std::uint8_t> load_;    ///< per tile, to be read by the update in progress
  std::vector<std::uint8_t> edited_;  ///< per tile: set_edited()
  std::vector<std::size_t> dropped_i_;
  std::vector<std::size_t> edited_i_;
};

}  // namespace liod::dataset
