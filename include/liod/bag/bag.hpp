#pragma once
/// @file bag.hpp
/// Recorded ROS message logs, read without ROS: ROS 1 bags (.bag), ROS 2 bags in sqlite3 (.db3,
/// or a rosbag2 directory with metadata.yaml) and MCAP (.mcap). A reader yields the serialized
/// messages in log-time order; decoding them (message_reader.hpp, ros_messages.hpp) is separate,
/// so every storage format feeds the same decoders.

#include <cstdint>
#include <expected>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

namespace liod::bag {

/// How a message's bytes are serialized: ROS 1 (little endian, packed) or CDR (ROS 2: a 4-byte
/// encapsulation header, then little- or big-endian fields aligned to their size).
enum class Encoding : std::uint8_t { kRos1, kCdr };

/// One topic of a bag, as `ros2 bag info` / `rosbag info` list them.
struct TopicInfo {
  std::string name;  ///< e.g. "/os_cloud_node/points"
  std::string type;  ///< e.g. "sensor_msgs/msg/PointCloud2" or "sensor_msgs/PointCloud2"
  Encoding encoding = Encoding::kCdr;
  std::uint64_t count = 0;  ///< messages on the topic (from the index / summary / table)
};

/// One serialized message.
struct BagMessage {
  std::size_t topic = 0;           ///< index into BagReader::topics()
  std::int64_t log_time_ns = 0;    ///< when the recorder logged it [ns since the epoch]
  std::vector<std::uint8_t> data;  ///< the serialized message (CDR: with its encapsulation header)
};

/// Reader counters, for liod-replay's stats file.
struct BagCounters {
  std::uint64_t messages = 0;        ///< messages returned by next()
  std::uint64_t chunks = 0;          ///< compressed or plain chunks read (ROS 1, MCAP)
  std::uint64_t skipped_topics = 0;  ///< messages on topics not asked for
};

class BagReader {
 public:
  virtual ~BagReader() = default;
  /// Every topic of the bag with its type and message count.
  [[nodiscard]] virtual const std::vector<TopicInfo>& topics() const = 0;
  /// Only messages on these topics (indices into topics()) are returned by next(); all when
  /// never called.
  virtual void select(const std::vector<std::size_t>& topics) = 0;
  /// The next message in log-time order: true with `out` filled, false at the end, or an error
  /// (a truncated or corrupt file: what was returned before stays valid).
  virtual std::expected<bool, std::string> next(BagMessage& out) = 0;
  [[nodiscard]] virtual BagCounters counters() const = 0;
  /// "ros1 bag", "rosbag2 sqlite3", "mcap".
  [[nodiscard]] virtual std::string format() const = 0;
};

/// Opens a .bag, .mcap or .db3 file, or a rosbag2 directory (its metadata.yaml names the storage
/// and the files, which are read one after the other). A clear error for anything else.
std::expected<std::unique_ptr<BagReader>, std::string> open_bag(const std::filesystem::path& path);

/// True when `path` looks like a bag open_bag() takes (by extension or rosbag2 directory).
bool is_bag(const std::filesystem::path& path);

/// The index of a topic by name, or -1.
int find_topic(const BagReader& reader, const std::string& name);

}  // namespace liod::bag
