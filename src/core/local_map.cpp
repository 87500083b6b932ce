/// @file local_map.cpp
/// The odometry's map, any of the structures (local_map.hpp).

#include "liod/core/local_map.hpp"

namespace liod {

void LocalMap::build(std::span<const Point> points) {
  ++writes_;
  std::visit([&](auto& m) { m.build(points); }, map_);
}

std::size_t LocalMap::add_points(std::span<const Point> points, bool downsample) {
  ++writes_;
  return std::visit([&](auto& m) { return m.add_points(points, downsample); }, map_);
}

std::size_t LocalMap::add_points_downsampled(std::span<const Point> points, const KnnHints& hints) {
  if (auto* tree = std::get_if<IkdTree>(&map_)) return tree->add_points_downsampled(points, hints);
  if (auto* tree = std::get_if<BucketKdTree>(&map_))
    return tree->add_points_downsampled(points, hints);
  ++writes_;
  return std::get<VoxelHashMap>(map_).add_points(points, true);
}

std::size_t LocalMap::delete_box(const Aabb3f& box) {
  ++writes_;
  return std::visit([&](auto& m) { return m.delete_box(box); }, map_);
}

std::size_t LocalMap::delete_points(std::span<const Point> points) {
  ++writes_;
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
  if (const auto* tree = std::get_if<BucketKdTree>(&map_)) return tree->version();
  return writes_;
}

std::size_t LocalMap::valid_size() const {
  if (const auto* tree = std::get_if<IkdTree>(&map_)) return tree->valid_size();
  return size();  // the others store no deleted points
}

std::size_t LocalMap::size() const {
  return std::visit([](const auto& m) { return m.size(); }, map_);
}

void LocalMap::flatten(std::vector<Point>& out) const {
  std::visit([&](const auto& m) { m.flatten(out); }, map_);
}

}  // namespace liod
