#pragma once
/// @file frame_assembler.hpp
/// Ouster lidar packets -> sweeps (one per frame id) of liod::LidarPoint, honouring the metadata's
/// column_window. Columns are buffered per frame so reordered packets inside a frame are placed
/// correctly; duplicated columns, packets that arrive after their frame was emitted, lost columns
/// and undecodable packets are counted. Not thread-safe (one instance per packet stream); buffers
/// are allocated once at construction.

#include <cstdint>
#include <expected>
#include <string>
#include <vector>

#include "liod/drivers/bytes.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/ouster/packet.hpp"
#include "liod/drivers/ouster/xyz_lut.hpp"
#include "liod/types/point.hpp"
#include "liod/types/stamp.hpp"

namespace liod::drivers::ouster {

/// Counters since construction.
struct AssemblerStats {
  std::uint64_t packets = 0;            ///< packets offered
  std::uint64_t bad_packets = 0;        ///< rejected by the decoder (size, CRC, ids)
  std::uint64_t late_packets = 0;       ///< frame id older than the current frame: dropped
  std::uint64_t reordered_packets = 0;  ///< first column precedes the previous packet's in a frame
  std::uint64_t duplicate_columns = 0;  ///< a column of the current frame received again
  std::uint64_t lost_columns = 0;       ///< window columns missing from emitted sweeps
  std::uint64_t outside_window_columns = 0;  ///< valid columns outside column_window: dropped
  std::uint64_t sweeps = 0;
  std::uint64_t partial_sweeps = 0;
};

/// One assembled sweep.
struct Sweep {
  std::uint32_t frame_id = 0;
  SensorNs start_ns = 0;     ///< earliest column timestamp of the sweep [ns, lidar clock]
  SensorNs end_ns = 0;       ///< latest column timestamp [ns]
  int columns_expected = 0;  ///< columns in column_window
  int columns_received = 0;
  bool complete = false;           ///< every window column received
  std::vector<LidarPoint> points;  ///< sensor frame [m], in column order from the window start
};

class FrameAssembler {
 public:
  [[nodiscard]] static std::expected<FrameAssembler, std::string> create(const Metadata& meta);

  /// Feeds one lidar packet. Returns true when a sweep was finished and written to `out`
  /// (`out.points` is cleared and refilled; its capacity is reused). A sweep finishes when all
  /// its window columns arrived, or (partial) when a packet of a newer frame arrives.
  bool add_packet(Bytes data, Sweep& out);

  /// Emits the frame in progress, if any (end of stream).
  bool flush(Sweep& out);

  [[nodiscard]] const AssemblerStats& stats() const { return stats_; }
  /// The decoder's status of the last packet offered.
  [[nodiscard]] PacketStatus last_status() const { return last_status_; }
  [[nodiscard]] int columns_in_window() const { return window_columns_; }

 private:
  FrameAssembler(const Metadata& meta, LidarPacketCodec codec, XyzLut lut);
  [[nodiscard]] bool in_window(int measurement_id) const;
  void emit(Sweep& out);
  void reset_frame();

  LidarPacketCodec codec_;
  XyzLut lut_;
  LidarPacket packet_;
  int rows_ = 0;
  int columns_per_frame_ = 0;
  int window_first_ = 0;
  int window_last_ = 0;
  int window_columns_ = 0;
  std::uint32_t frame_id_mask_ = 0;
  // Frame in progress.
  bool active_ = false;
  bool have_emitted_ = false;
  std::uint32_t frame_id_ = 0;
  std::uint32_t last_emitted_frame_id_ = 0;
  int received_ = 0;
  int last_first_column_ = -1;
  std::vector<std::uint8_t> have_column_;      ///< per measurement id
  std::vector<std::uint64_t> column_time_ns_;  ///< per measurement id
  std::vector<std::uint32_t> range_mm_;        ///< measurement id * rows + row
  std::vector<std::uint16_t> reflectivity_;
  PacketStatus last_status_ = PacketStatus::kOk;
  AssemblerStats stats_;
};

}  // namespace liod::drivers::ouster
