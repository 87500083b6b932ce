// open_bag(): the storage by extension or rosbag2 metadata.yaml; a rosbag2 directory's files are
// read one after the other.
#include <yaml-cpp/yaml.h>

#include <algorithm>

#include "readers.hpp"

namespace liod::bag {
namespace {

std::string extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

std::expected<std::unique_ptr<BagReader>, std::string> open_file(const std::filesystem::path& p,
                                                                 const std::string& storage) {
  const std::string e = extension(p);
  if (storage == "sqlite3" || (storage.empty() && e == ".db3")) return open_sqlite_bag(p);
  if (storage == "mcap" || (storage.empty() && e == ".mcap")) return open_mcap_bag(p);
  if (storage.empty() && e == ".bag") {
#ifdef LIOD_BAG_HAVE_ROS1
    return open_ros1_bag(p);
#else
    return std::unexpected(p.string() + ": ROS 1 bags: not built in");
#endif
  }
  if (!storage.empty()) {
    return std::unexpected(p.string() + ": rosbag2 storage '" + storage +
                           "' is not supported (sqlite3, mcap)");
  }
  return std::unexpected(p.string() + ": not a bag (.bag, .db3, .mcap or a rosbag2 directory)");
}

// The files of a rosbag2 directory, one after the other, as one bag: topics merged by name.
class SplitBagReader final : public BagReader {
 public:
  explicit SplitBagReader(std::vector<std::unique_ptr<BagReader>> parts)
      : parts_(std::move(parts)) {
    for (const auto& part : parts_) {
      std::vector<std::size_t> map;
      for (const TopicInfo& t : part->topics()) {
        const auto it = std::find_if(topics_.begin(), topics_.end(),
                                     [&](const TopicInfo& u) { return u.name == t.name; });
        if (it == topics_.end()) {
          map.push_back(topics_.size());
          topics_.push_back(t);
        } else {
          map.push_back(static_cast<std::size_t>(it - topics_.begin()));
          it->count += t.count;
        }
      }
      maps_.push_back(std::move(map));
    }
  }

  [[nodiscard]] const std::vector<TopicInfo>& topics() const override { return topics_; }

  void select(const std::vector<std::size_t>& topics) override {
    for (std::size_t i = 0; i < parts_.size(); ++i) {
      std::vector<std::size_t> local;
      for (std::size_t k = 0; k < maps_[i].size(); ++k) {
        if (std::find(topics.begin(), topics.end(), maps_[i][k]) != topics.end()) {
          local.push_back(k);
        }
      }
      parts_[i]->select(local);
    }
  }

  std::expected<bool, std::string> next(BagMessage& out) override {
    while (current_ < parts_.size()) {
      auto r = parts_[current_]->next(out);
      if (!r) return r;
      if (*r) {
        out.topic = maps_[current_][out.topic];
        return true;
      }
      ++current_;
    }
    return false;
  }

  [[nodiscard]] BagCounters counters() const override {
    BagCounters c;
    for (const auto& p : parts_) {
      const BagCounters pc = p->counters();
      c.messages += pc.messages;
      c.chunks += pc.chunks;
      c.skipped_topics += pc.skipped_topics;
    }
    return c;
  }
  [[nodiscard]] std::string format() const override {
    return parts_.empty() ? "rosbag2" : parts_.front()->format();
  }

 private:
  std::vector<std::unique_ptr<BagReader>> parts_;
  std::vector<std::vector<std::size_t>> maps_;  // part's topic index -> merged index
  std::vector<TopicInfo> topics_;
  std::size_t current_ = 0;
};

std::expected<std::unique_ptr<BagReader>, std::string> open_rosbag2_dir(
    const std::filesystem::path& dir) {
  const std::filesystem::path meta = dir / "metadata.yaml";
  std::string storage;
  std::vector<std::filesystem::path> files;
  try {
    const YAML::Node info = YAML::LoadFile(meta.string())["rosbag2_bagfile_information"];
    if (!info) return std::unexpected(meta.string() + ": no rosbag2_bagfile_information");
    if (info["storage_identifier"]) storage = info["storage_identifier"].as<std::string>();
    const std::string mode =
        info["compression_mode"] ? info["compression_mode"].as<std::string>() : "";
    if (!mode.empty()) {
      return std::unexpected(meta.string() + ": compressed rosbag2 bags (compression_mode " + mode +
                             ") are not supported; decompress with ros2 bag convert");
    }
    for (const YAML::Node& f : info["relative_file_paths"]) {
      files.push_back(dir / f.as<std::string>());
    }
  } catch (const YAML::Exception& e) {
    return std::unexpected(meta.string() + ": " + e.what());
  }
  if (files.empty()) return std::unexpected(meta.string() + ": no relative_file_paths");
  std::vector<std::unique_ptr<BagReader>> parts;
  for (const auto& f : files) {
    auto r = open_file(f, storage);
    if (!r) return std::unexpected(r.error());
    parts.push_back(std::move(*r));
  }
  if (parts.size() == 1) return std::move(parts.front());
  return std::make_unique<SplitBagReader>(std::move(parts));
}

}  // namespace

std::expected<std::unique_ptr<BagReader>, std::string> open_bag(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    if (!std::filesystem::exists(path / "metadata.yaml", ec)) {
      return std::unexpected(path.string() + ": a directory without metadata.yaml (not rosbag2)");
    }
    return open_rosbag2_dir(path);
  }
  if (!std::filesystem::exists(path, ec)) return std::unexpected(path.string() + ": no such file");
  return open_file(path, "");
}

bool is_bag(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    return std::filesystem::exists(path / "metadata.yaml", ec);
  }
  const std::string e = extension(path);
  return e == ".bag" || e == ".db3" || e == ".mcap";
}

int find_topic(const BagReader& reader, const std::string& name) {
  const auto& t = reader.topics();
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace liod::bag
