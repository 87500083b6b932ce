#pragma once
/// @file bag_writer.hpp
/// Writes ROS 2 bags without ROS, as a recorder would:
/// - MCAP (one .mcap file, profile "ros2"): chunked, each chunk uncompressed, zstd or lz4 (frame
///   format), with its message indexes; schemas (ros2msg text) and channels; a summary with
///   schemas, channels, chunk indexes, statistics and summary offsets. Read by open_bag(), the mcap
///   CLI, Foxglove and `ros2 bag info`.
/// - rosbag2 sqlite3: a directory DIR with DIR/metadata.yaml (rosbag2 version 5, as Humble writes
///   it) and DIR/<name of DIR>_0.db3 (tables schema, metadata, topics, messages, Humble's schema
///   version 3).
/// Messages are given already serialized (message_writer.hpp) with their log time.

#include <cstdint>
#include <expected>
#include <filesystem>
#include <memory>
#include <span>
#include <string>

#include "liod/bag/bag.hpp"

namespace liod::bag {

enum class BagStorage : std::uint8_t { kMcap, kSqlite3 };
enum class McapCompression : std::uint8_t { kNone, kZstd, kLz4 };

/// "none", "zstd", "lz4" -> `out`; false for anything else.
bool parse_mcap_compression(const std::string& name, McapCompression& out);

struct BagWriterOptions {
  BagStorage storage = BagStorage::kMcap;
  McapCompression compression = McapCompression::kZstd;  ///< MCAP only
  std::size_t chunk_size = 4U << 20U;  ///< MCAP: a chunk is closed once it holds this many bytes
};

class BagWriter {
 public:
  /// MCAP: `path` is the .mcap file (replaced if it exists). sqlite3: `path` is the bag directory,
  /// which must not exist yet (as ros2 bag record refuses to overwrite).
  static std::expected<std::unique_ptr<BagWriter>, std::string> create(
      const std::filesystem::path& path, const BagWriterOptions& options);

  virtual ~BagWriter() = default;
  /// A topic of `type` (e.g. "sensor_msgs/msg/Imu"), its messages serialized in `encoding`, with
  /// the message definition `schema` (ros2msg text: the type's .msg, then each dependency after a
  /// line of 80 '=' and "MSG: pkg/Type"). Returns the topic's index for write().
  virtual std::expected<std::size_t, std::string> add_topic(const std::string& name,
                                                            const std::string& type,
                                                            Encoding encoding,
                                                            const std::string& schema) = 0;
  /// One serialized message, logged at `log_time_ns` [ns since the epoch].
  virtual std::expected<void, std::string> write(std::size_t topic, std::int64_t log_time_ns,
                                                 std::span<const std::uint8_t> data) = 0;
  /// Writes the summary / metadata and closes the files; the writer takes no more messages.
  virtual std::expected<void, std::string> close() = 0;
};

}  // namespace liod::bag
