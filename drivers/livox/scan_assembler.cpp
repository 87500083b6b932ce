/// @file scan_assembler.cpp
/// Livox point packets -> sweeps cut at fixed windows of the sensor clock.

#include <algorithm>

#include "liod/drivers/livox/livox.hpp"

namespace liod::drivers::livox {
namespace {

constexpr std::int64_t kDefaultFramePeriodNs = 100'000'000;
// offset_ns is a uint32: a window must stay below 2^32 ns.
constexpr std::int64_t kMaxFramePeriodNs = 4'000'000'000;
constexpr std::size_t kPacketPointsReserve = 2 * 1024;
constexpr std::uint32_t kUdpCntModulo = 0x10000;

}  // namespace

ScanAssembler::ScanAssembler(ScanAssemblerConfig config) : config_(config) {
  if (config_.frame_period_ns <= 0 || config_.frame_period_ns > kMaxFramePeriodNs) {
    config_.frame_period_ns = kDefaultFramePeriodNs;
  }
  if (config_.max_gap_ns <= 0) config_.max_gap_ns = config_.frame_period_ns;
  packet_points_.reserve(kPacketPointsReserve);
}

std::int64_t ScanAssembler::window_of(StampNs t) const {
  const std::int64_t d = t - config_.frame_phase_ns;
  std::int64_t w = d / config_.frame_period_ns;
  if (d % config_.frame_period_ns < 0) --w;
  return w;
}

void ScanAssembler::start_window(std::int64_t window) {
  current_.points.clear();
  current_info_ = SweepInfo{};
  current_info_.window = window;
  current_info_.window_start_ns = config_.frame_phase_ns + window * config_.frame_period_ns;
  current_info_.window_end_ns = current_info_.window_start_ns + config_.frame_period_ns;
  current_info_.time_type = last_.time_type;
  current_.start_ns = current_info_.window_start_ns;
  current_.end_ns = current_info_.window_start_ns;
  has_current_ = true;
}

void ScanAssembler::emit_current() {
  if (!has_current_) return;
  SweepInfo& info = current_info_;
  const std::int64_t period = current_point_period_ns_;
  info.partial = info.lost_packets > 0 || info.first_record_ns - info.window_start_ns >= period ||
                 info.window_end_ns - info.last_record_ns > period;
  current_.end_ns = info.last_record_ns;
  // end_ns is the latest point time: an overlapping packet can put points after the last record.
  for (const LidarPoint& p : current_.points) {
    current_.end_ns =
        std::max(current_.end_ns, current_.start_ns + static_cast<StampNs>(p.offset_ns));
  }
  if (ready_count_ == kReadySlots) {  // drop the oldest
    ++stats_.sweeps_overwritten;
    std::swap(ready_[0], ready_[1]);
    ready_info_[0] = ready_info_[1];
    --ready_count_;
  }
  std::swap(ready_[ready_count_], current_);
  ready_info_[ready_count_] = info;
  ++ready_count_;
  has_current_ = false;
  current_.points.clear();
  ++stats_.sweeps;
  if (info.partial) ++stats_.partial_sweeps;
}

ScanAssembler::Status ScanAssembler::push(Bytes payload, StampNs reference_ns) {
  packet_points_.clear();
  PacketHeader h;
  DecodeCounts counts;
  const PacketStatus status = decode_points(payload, config_.decoder, packet_points_, &h, &counts);
  last_status_ = status;
  if (counts.crc_mismatch) ++stats_.bad_crc;
  // A CRC mismatch rejected under CrcPolicy::kEnforce counts in bad_crc only.
  if (status == PacketStatus::kBadCrc) return Status::malformed(status, has_sweep());
  if (status != PacketStatus::kOk) {
    ++stats_.malformed;
    return Status::malformed(status, has_sweep());
  }

  std::uint32_t lost = 0;
  if (has_last_) {
    const std::int64_t dt = h.timestamp_ns - last_.timestamp_ns;
    bool jump = h.time_type != last_.time_type;
    if (!jump && dt == 0) {
      ++stats_.duplicates;
      return Status::duplicate(has_sweep());
    }
    if (!jump && dt < 0) {
      if (-dt <= config_.max_gap_ns) {
        ++stats_.reordered;
        return Status::reordered(has_sweep());
      }
      jump = true;
    }
    if (!jump && h.timestamp_ns - last_end_ns_ > config_.max_gap_ns) jump = true;
    if (jump) {
      ++stats_.time_jumps;
      if (has_current_) {
        emit_current();
      }
    } else {
      const std::uint32_t gap = (kUdpCntModulo + h.udp_cnt - last_.udp_cnt - 1U) % kUdpCntModulo;
      const std::int64_t step = h.timestamp_ns - last_end_ns_;
      const bool continuous = step <= current_point_period_ns_ && -step <= current_point_period_ns_;
      if (gap != 0 && h.udp_cnt == 0 && continuous) {
        ++stats_.counter_resets;
      } else {
        lost = gap;
      }
    }
  }
  stats_.lost += lost;
  has_last_ = true;
  last_ = h;
  const std::int64_t span_ns = static_cast<std::int64_t>(h.time_interval_0p1us) * 100;
  last_end_ns_ = h.timestamp_ns + span_ns;
  last_reference_ns_ = reference_ns;
  if (h.dot_num > 0) current_point_period_ns_ = span_ns / h.dot_num;
  ++stats_.packets;
  stats_.zero_points += counts.zero_points;
  stats_.tag_rejected += counts.tag_rejected;
  if (h.dot_num == 0) return Status::accepted(has_sweep());

  // The gap of lost packets lies before this packet: it belongs to the sweep in progress and,
  // when this packet starts a later window, to that one too.
  if (has_current_) current_info_.lost_packets += lost;
  bool first_of_packet = true;
  bool counted = false;  // this packet already counted in the sweep in progress
  std::size_t j = 0;
  for (std::uint32_t i = 0; i < h.dot_num; ++i) {
    const StampNs t = record_time_ns(h, i);
    const std::int64_t w = window_of(t);
    if (has_current_ && w < current_info_.window) {
      for (; j < packet_points_.size() && packet_points_[j].index == i; ++j) ++stats_.out_of_window;
      continue;
    }
    if (!has_current_ || w > current_info_.window) {
      if (has_current_) {
        emit_current();
      }
      start_window(w);
      if (first_of_packet) current_info_.lost_packets += lost;
      current_info_.first_record_ns = t;
      counted = false;
    }
    if (first_of_packet) {
      current_info_.zero_points += counts.zero_points;
      first_of_packet = false;
    }
    if (!counted) {
      ++current_info_.packets;
      counted = true;
    }
    current_info_.last_record_ns = t;
    for (; j < packet_points_.size() && packet_points_[j].index == i; ++j) {
      const Point& p = packet_points_[j];
      LidarPoint& q = current_.points.emplace_back();
      q.x = p.x;
      q.y = p.y;
      q.z = p.z;
      q.intensity = static_cast<float>(p.reflectivity);
      q.offset_ns = static_cast<std::uint32_t>(t - current_info_.window_start_ns);
      q.ring = p.line;
      ++stats_.points;
    }
  }
  return Status::accepted(has_sweep());
}

void ScanAssembler::take_sweep(LidarScan& scan, SweepInfo* info) {
  if (ready_count_ == 0) {
    scan.points.clear();
    scan.start_ns = 0;
    scan.end_ns = 0;
    return;
  }
  std::swap(scan, ready_[0]);
  ready_[0].points.clear();
  if (info != nullptr) *info = ready_info_[0];
  for (std::size_t i = 1; i < ready_count_; ++i) {
    std::swap(ready_[i - 1], ready_[i]);
    ready_info_[i - 1] = ready_info_[i];
  }
  --ready_count_;
}

bool ScanAssembler::flush(LidarScan& scan, SweepInfo* info) {
  if (!has_current_ && ready_count_ == 0) return false;
  emit_current();
  take_sweep(scan, info);
  return true;
}

}  // namespace liod::drivers::livox
