/// @file local_map.cpp
/// The odometry's map, either structure (local_map.hpp).

#include "liod/core/local_map.hpp"

namespace liod {

void LocalMap::build(std::span<const Point> points) {
  ++voxel_writes_;
  std::visit([&](auto& m) { m.build(points); }, map_);
}

std::size_t LocalMap::add_points(std::span<const Point> points, bool downsample) {
  ++voxel_writes_;
  return std::visit([&](auto& m) { return m.add_points(points, downsample); }, map_);
}

std::size_t LocalMap::add_points_downsampled(std::span<const Point> points, const KnnHints& hints) {
  if (auto* tree = std::get_if<IkdTree>(&map_)) return tree->add_points_downsampled(points, hints);
  ++voxel_writes_;
  return std::get<VoxelHashMap>(map_).add_points(points, true);
}

std::size_t LocalMap::delete_box(const Aabb3f& box) {
  ++voxel_writes_;
  return std::visit([&](auto& m) { return m.delete_box(box); }, map_);
}

std::size_t LocalMap::delete_points(std::span<const Point> points) {
  ++voxel_writes_;
  return std::visit([&](auto& m) { return m.delete_points(points); }, map_);
}

void LocalMap::sync_rebuild() {
  if (auto* tree = std::get_if<IkdTree>(&map_)) tree->sync_rebuild();
}

void LocalMap::reserve_insert_scratch(std::size_t points) {
  if (auto* tree = std::get_if<IkdTree>(&map_)) tree->reserve_insert_scratch(points);
}

std::uint64_t LocalMap::version() const {
  if (const auto* tree = std::get_if<IkdTree>(&map_)) return tree->version();
  return voxel_writes_;
}

std::size_t LocalMap::valid_size() const {
  if (const auto* tree = std::get_if<IkdTree>(&map_)) return tree->valid_size();
  return std::get<VoxelHashMap>(map_).size();
}

std::size_t LocalMap::size() const {
  if (const auto* tree = std::get_if<IkdTree>(&map_)) return tree->size();
  return std::get<VoxelHashMap>(map_).size();
}

void LocalMap::flatten(std::vector<Point>& out) const {
  std::visit([&](const auto& m) { m.flatten(out); }, map_);
}

}  // namespace liod
