/// @file scan_assembler.cpp
/// Hesai packets -> sweeps, cut per channel where its spatial azimuth wraps past the cut angle.

#include <algorithm>
#include <cmath>

#include "liod/drivers/hesai/hesai.hpp"

namespace liod::drivers::hesai {
namespace {

constexpr double kFullCircleCdeg = 36000.0;
constexpr double kHalfCircleCdeg = 18000.0;
constexpr double kCdegPerDeg = 100.0;
/// A larger gap between packet timestamps ends the sweep in progress [ns].
constexpr StampNs kMaxPacketGapNs = kNsPerSecond;

}  // namespace

ScanAssembler::ScanAssembler(Decoder decoder, ScanAssemblerConfig config)
    : decoder_(std::move(decoder)), config_(config) {
  double cut = std::fmod(config_.cut_azimuth_deg, 360.0);
  if (!std::isfinite(cut)) cut = 0.0;
  if (cut < 0.0) cut += 360.0;
  cut_cdeg_ = cut * kCdegPerDeg;
  const PacketLayout& l = layout(decoder_.config().model);
  packet_points_.reserve(static_cast<std::size_t>(l.blocks * l.channels));
}

void ScanAssembler::emit_current() {
  StampNs start = current_.front().stamp_ns;
  StampNs end = start;
  for (const DecodedPoint& d : current_) {
    start = std::min(start, d.stamp_ns);
    end = std::max(end, d.stamp_ns);
  }
  ready_.start_ns = start;
  ready_.end_ns = end;
  ready_.points.clear();
  for (const DecodedPoint& d : current_) {
    LidarPoint& q = ready_.points.emplace_back();
    q.x = d.x;
    q.y = d.y;
    q.z = d.z;
    q.intensity = static_cast<float>(d.intensity);
    q.offset_ns = static_cast<std::uint32_t>(d.stamp_ns - start);
    q.ring = d.ring;
  }
  current_.clear();
  ready_partial_ = current_partial_;
  ++stats_.sweeps;
  if (ready_partial_) ++stats_.partial_sweeps;
}

ScanAssembler::Status ScanAssembler::push(Bytes payload, StampNs /*reference_ns*/) {
  packet_points_.clear();
  PacketInfo info;
  last_status_ = decoder_.decode(payload, packet_points_, &info);
  if (last_status_ != PacketStatus::kOk) {
    ++stats_.malformed;
    return Status::malformed(last_status_);
  }
  const PacketLayout& l = layout(decoder_.config().model);
  const auto channels = static_cast<std::size_t>(l.channels);
  if (has_last_) {
    std::uint64_t missing = 0;
    if (info.has_sequence && last_had_sequence_) {
      const auto diff = static_cast<std::int32_t>(info.sequence - last_sequence_);
      if (diff == 0) {
        ++stats_.duplicates;
        return Status::duplicate();
      }
      if (diff < 0) {
        ++stats_.reordered;
        return Status::reordered();
      }
      missing = static_cast<std::uint64_t>(diff - 1);
    } else {
      const StampNs gap = info.stamp_ns - last_packet_ns_;
      if (gap == 0) {
        ++stats_.duplicates;
        return Status::duplicate();
      }
      if (gap < 0) {
        ++stats_.reordered;
        return Status::reordered();
      }
      const double period =
          config_.packet_period_ns > 0
              ? static_cast<double>(config_.packet_period_ns)
              : l.column_period_ns * static_cast<double>(l.blocks / std::max(1, info.returns));
      if (static_cast<double>(gap) > 1.5 * period) {
        missing = static_cast<std::uint64_t>(std::llround(static_cast<double>(gap) / period)) - 1U;
      }
    }
    if (missing > 0) {
      stats_.lost += missing;
      current_partial_ = true;
      if (std::any_of(wrapped_.begin(), wrapped_.begin() + static_cast<std::ptrdiff_t>(channels),
                      [](bool w) { return w; })) {
        next_partial_ = true;
      }
    }
  }
  bool completed = false;
  // The stream stalled or its clock jumped (sensor restart, long outage, time step in either
  // direction), or the sweep in progress already spans more than the gap limit: close it as
  // partial and start over, so no sweep spans the gap (point offsets are 32-bit nanoseconds).
  const bool stalled = has_last_ && std::llabs(info.stamp_ns - last_packet_ns_) > kMaxPacketGapNs;
  const bool too_long =
      !current_.empty() && std::llabs(info.stamp_ns - current_.front().stamp_ns) > kMaxPacketGapNs;
  if (stalled || too_long) {
    current_.insert(current_.end(), next_.begin(), next_.end());
    next_.clear();
    if (!current_.empty()) {
      current_partial_ = true;
      emit_current();
      completed = true;
    }
    current_partial_ = true;
    next_partial_ = false;
    have_phase_ = false;
    wrapped_.fill(false);
  }
  has_last_ = true;
  last_had_sequence_ = info.has_sequence;
  last_sequence_ = info.sequence;
  last_packet_ns_ = info.stamp_ns;
  ++stats_.packets;

  const AngleCorrection& angles = decoder_.calibration().angles;
  std::size_t next_point = 0;
  for (int g = 0; g < info.blocks; g += info.returns) {
    const double az = info.block_azimuth_cdeg[static_cast<std::size_t>(g)];
    bool any_before = false, any_after = false;
    for (std::size_t c = 0; c < channels; ++c) {
      double phase =
          std::fmod(az + angles.azimuth_offset_deg[c] * kCdegPerDeg - cut_cdeg_, kFullCircleCdeg);
      if (phase <= 0.0) phase += kFullCircleCdeg;
      if (have_phase_ && !wrapped_[c] && phase + kHalfCircleCdeg < last_phase_cdeg_[c]) {
        wrapped_[c] = true;
      }
      last_phase_cdeg_[c] = phase;
      (phase < kHalfCircleCdeg ? any_after : any_before) = true;
    }
    if (!have_phase_ && any_before && any_after) {
      // The stream starts at the cut: channels already past it belong to the next sweep.
      for (std::size_t c = 0; c < channels; ++c)
        wrapped_[c] = last_phase_cdeg_[c] < kHalfCircleCdeg;
    }
    have_phase_ = true;
    const auto wrapped_count = static_cast<std::size_t>(std::count(
        wrapped_.begin(), wrapped_.begin() + static_cast<std::ptrdiff_t>(channels), true));
    while (next_point < packet_points_.size() &&
           packet_points_[next_point].block < g + info.returns) {
      const DecodedPoint& d = packet_points_[next_point++];
      (wrapped_[d.channel] ? next_ : current_).push_back(d);
    }
    if (wrapped_count == channels) {
      if (!current_.empty()) {
        emit_current();
        completed = true;
      }
      std::swap(current_, next_);
      next_.clear();
      current_partial_ = next_partial_;
      next_partial_ = false;
      wrapped_.fill(false);
    }
  }
  return Status::accepted(completed);
}

void ScanAssembler::take_sweep(LidarScan& scan) {
  std::swap(scan, ready_);
  ready_.points.clear();
}

bool ScanAssembler::flush(LidarScan& scan) {
  if (current_.empty()) std::swap(current_, next_);
  if (current_.empty()) return false;
  current_partial_ = true;
  emit_current();
  std::swap(current_, next_);
  next_.clear();
  take_sweep(scan);
  return true;
}

}  // namespace liod::drivers::hesai
