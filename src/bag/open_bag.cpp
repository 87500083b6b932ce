// Minimal dispatch on the ros1bag branch (only .bag); the rosbag2 branch's open_bag.cpp, which
// also opens .db3 / .mcap / rosbag2 directories, replaces it when the branches are merged.
#include "liod/bag/bag.hpp"
#include "readers.hpp"

namespace liod::bag {

bool is_bag(const std::filesystem::path& path) {
  return path.extension() == ".bag";
}

std::expected<std::unique_ptr<BagReader>, std::string> open_bag(const std::filesystem::path& path) {
  if (path.extension() == ".bag") return open_ros1_bag(path);
  return std::unexpected(path.string() + ": not a .bag file");
}

int find_topic(const BagReader& reader, const std::string& name) {
  const auto& t = reader.topics();
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace liod::bag
