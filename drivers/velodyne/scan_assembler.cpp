/// @file scan_assembler.cpp
/// Velodyne packets -> sweeps cut where the block azimuth crosses the cut angle.

#include <cmath>

#include "liod/drivers/velodyne/velodyne.hpp"

namespace liod::drivers::velodyne {
namespace {

constexpr std::int32_t kFullCircleCdeg = 36000;
constexpr std::int32_t kHalfCircleCdeg = 18000;

}  // namespace

ScanAssembler::ScanAssembler(Decoder decoder, ScanAssemblerConfig config)
    : decoder_(std::move(decoder)), config_(config) {
  double cut = std::fmod(config_.cut_azimuth_deg, 360.0);
  if (!std::isfinite(cut)) cut = 0.0;
  if (cut < 0.0) cut += 360.0;
  cut_cdeg_ = static_cast<std::uint16_t>(std::lround(cut * 100.0) % kFullCircleCdeg);
  packet_points_.reserve(kPointsPerPacket);
}

void ScanAssembler::emit_current() {
  if (current_.empty()) return;
  const StampNs start = current_.front().stamp_ns;
  ready_.start_ns = start;
  ready_.end_ns = start;
  ready_.points.clear();
  for (const DecodedPoint& d : current_) {
    LidarPoint& q = ready_.points.emplace_back();
    q.x = d.x;
    q.y = d.y;
    q.z = d.z;
    q.intensity = static_cast<float>(d.intensity);
    const StampNs offset = d.stamp_ns > start ? d.stamp_ns - start : 0;
    q.offset_ns = static_cast<std::uint32_t>(offset);
    q.ring = d.ring;
    if (d.stamp_ns > ready_.end_ns) ready_.end_ns = d.stamp_ns;
  }
  current_.clear();
  has_ready_ = true;
  ++stats_.sweeps;
}

ScanAssembler::Status ScanAssembler::push(Bytes payload, StampNs reference_ns) {
  packet_points_.clear();
  PacketInfo info;
  last_status_ = decoder_.decode(payload, reference_ns, packet_points_, &info);
  if (last_status_ != PacketStatus::kOk) {
    ++stats_.malformed;
    return Status::malformed(last_status_);
  }
  last_info_ = info;
  if (has_last_) {
    if (info.stamp_ns == last_packet_ns_) {
      ++stats_.duplicates;
      return Status::duplicate();
    }
    if (info.stamp_ns < last_packet_ns_) {
      ++stats_.reordered;
      return Status::reordered();
    }
    std::int64_t period = config_.packet_period_ns;
    if (period <= 0) {
      const bool dual = info.return_mode == ReturnMode::kDual;
      // Time a packet spans: the first firing of a 13th block (12 single blocks, 6 dual pairs).
      period = firing_offset_ns(decoder_.config().model, dual, kBlocksPerPacket, 0);
    }
    const std::int64_t gap = info.stamp_ns - last_packet_ns_;
    if (2 * gap > 3 * period) {
      stats_.lost += static_cast<std::uint64_t>(
                         std::llround(static_cast<double>(gap) / static_cast<double>(period))) -
                     1U;
    }
  }
  has_last_ = true;
  last_packet_ns_ = info.stamp_ns;
  ++stats_.packets;
  if (info.product_mismatch) ++stats_.product_mismatches;

  bool completed = false;
  // A sweep never spans more than a second (10 Hz sweeps take 0.1 s): after a time jump or a
  // stall without an azimuth wrap, the sweep in progress ends here (point offsets are 32-bit ns).
  constexpr StampNs kMaxSweepSpanNs = 1'000'000'000;
  if (!current_.empty() &&
      std::llabs(info.stamp_ns - current_.front().stamp_ns) > kMaxSweepSpanNs) {
    emit_current();
    ++stats_.partial_sweeps;
    completed = true;
  }
  for (const DecodedPoint& point : packet_points_) {
    const std::int32_t phased =
        (kFullCircleCdeg + point.block_azimuth_cdeg - cut_cdeg_) % kFullCircleCdeg;
    if (!current_.empty() && phased + kHalfCircleCdeg < last_phased_cdeg_) {
      emit_current();
      completed = true;
    }
    last_phased_cdeg_ = phased;
    current_.push_back(point);
  }
  return Status::accepted(completed);
}

void ScanAssembler::take_sweep(LidarScan& scan) {
  std::swap(scan, ready_);
  ready_.points.clear();
  has_ready_ = false;
}

bool ScanAssembler::flush(LidarScan& scan) {
  if (current_.empty()) return false;
  emit_current();
  take_sweep(scan);
  return true;
}

}  // namespace liod::drivers::velodyne
