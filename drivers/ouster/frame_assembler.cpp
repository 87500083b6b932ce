#include "liod/drivers/ouster/frame_assembler.hpp"

#include <algorithm>
#include <limits>

namespace liod::drivers::ouster {
namespace {
constexpr std::uint32_t kStandardFrameIdMask = 0xFFFFU;
constexpr std::uint32_t kFusaFrameIdMask = 0xFFFFFFFFU;
}  // namespace

std::expected<FrameAssembler, std::string> FrameAssembler::create(const Metadata& meta) {
  auto codec = LidarPacketCodec::create(meta);
  if (!codec) return std::unexpected(codec.error());
  auto lut = XyzLut::create(meta);
  if (!lut) return std::unexpected(lut.error());
  return FrameAssembler(meta, std::move(*codec), std::move(*lut));
}

FrameAssembler::FrameAssembler(const Metadata& meta, LidarPacketCodec codec, XyzLut lut)
    : codec_(std::move(codec)), lut_(std::move(lut)) {
  packet_ = codec_.make_packet();
  rows_ = meta.pixels_per_column;
  columns_per_frame_ = meta.columns_per_frame;
  window_first_ = std::clamp(meta.column_window[0], 0, columns_per_frame_ - 1);
  window_last_ = std::clamp(meta.column_window[1], 0, columns_per_frame_ - 1);
  window_columns_ = window_first_ <= window_last_
                        ? window_last_ - window_first_ + 1
                        : columns_per_frame_ - window_first_ + window_last_ + 1;
  frame_id_mask_ = !codec_.layout().legacy && meta.header_type == "FUSA" ? kFusaFrameIdMask
                                                                         : kStandardFrameIdMask;
  const auto w = static_cast<std::size_t>(columns_per_frame_);
  have_column_.assign(w, 0);
  column_time_ns_.assign(w, 0);
  range_mm_.assign(w * static_cast<std::size_t>(rows_), 0);
  reflectivity_.assign(w * static_cast<std::size_t>(rows_), 0);
}

bool FrameAssembler::in_window(int measurement_id) const {
  if (window_first_ <= window_last_) {
    return measurement_id >= window_first_ && measurement_id <= window_last_;
  }
  return measurement_id >= window_first_ || measurement_id <= window_last_;
}

void FrameAssembler::reset_frame() {
  std::fill(have_column_.begin(), have_column_.end(), 0);
  received_ = 0;
  last_first_column_ = -1;
  active_ = false;
}

void FrameAssembler::emit(Sweep& out) {
  out.frame_id = frame_id_;
  out.columns_expected = window_columns_;
  out.columns_received = received_;
  out.complete = received_ == window_columns_;
  out.points.clear();
  std::uint64_t t0 = std::numeric_limits<std::uint64_t>::max();
  std::uint64_t t1 = 0;
  for (int v = 0; v < columns_per_frame_; ++v) {
    if (have_column_[static_cast<std::size_t>(v)] == 0) continue;
    t0 = std::min(t0, column_time_ns_[static_cast<std::size_t>(v)]);
    t1 = std::max(t1, column_time_ns_[static_cast<std::size_t>(v)]);
  }
  out.start_ns = received_ > 0 ? static_cast<StampNs>(t0) : 0;
  out.end_ns = received_ > 0 ? static_cast<StampNs>(t1) : 0;
  for (int k = 0; k < window_columns_; ++k) {
    const int v = (window_first_ + k) % columns_per_frame_;
    const auto vs = static_cast<std::size_t>(v);
    if (have_column_[vs] == 0) continue;
    const std::uint64_t dt = column_time_ns_[vs] - t0;
    if (dt > std::numeric_limits<std::uint32_t>::max()) continue;
    for (int r = 0; r < rows_; ++r) {
      const std::size_t i = vs * static_cast<std::size_t>(rows_) + static_cast<std::size_t>(r);
      if (range_mm_[i] == 0) continue;
      const Eigen::Vector3f p = lut_.point_sensor_m(r, v, range_mm_[i]);
      LidarPoint lp;
      lp.x = p.x();
      lp.y = p.y();
      lp.z = p.z();
      lp.intensity = static_cast<float>(reflectivity_[i]);
      lp.offset_ns = static_cast<std::uint32_t>(dt);
      lp.ring = lut_.ring(r);
      out.points.push_back(lp);
    }
  }
  stats_.lost_columns += static_cast<std::uint64_t>(window_columns_ - received_);
  ++stats_.sweeps;
  if (!out.complete) ++stats_.partial_sweeps;
  have_emitted_ = true;
  last_emitted_frame_id_ = frame_id_;
  reset_frame();
}

bool FrameAssembler::flush(Sweep& out) {
  if (!active_) return false;
  emit(out);
  return true;
}

bool FrameAssembler::add_packet(Bytes data, Sweep& out) {
  ++stats_.packets;
  last_status_ = codec_.decode(data, packet_);
  if (last_status_ != PacketStatus::kOk) {
    ++stats_.bad_packets;
    return false;
  }
  const std::uint32_t fid = packet_.frame_id & frame_id_mask_;
  bool emitted = false;
  // Frame ids wrap: compare by signed modular difference.
  auto newer = [&](std::uint32_t a, std::uint32_t b) {  // a newer than b
    const std::uint32_t d = (a - b) & frame_id_mask_;
    return d != 0 && d <= frame_id_mask_ / 2;
  };
  if (active_ && fid != frame_id_) {
    if (!newer(fid, frame_id_)) {
      ++stats_.late_packets;
      return false;
    }
    emit(out);
    emitted = true;
  }
  if (!active_) {
    if (have_emitted_ && (fid == last_emitted_frame_id_ || !newer(fid, last_emitted_frame_id_))) {
      ++stats_.late_packets;  // a straggler or duplicate of a frame already emitted
      return emitted;
    }
    active_ = true;
    frame_id_ = fid;
  }
  int first_column = -1;
  const auto rows = static_cast<std::size_t>(rows_);
  for (std::size_t c = 0; c < packet_.columns.size(); ++c) {
    const ColumnHeader& h = packet_.columns[c];
    if (!h.valid) continue;
    const int v = h.measurement_id;
    if (!in_window(v)) {
      ++stats_.outside_window_columns;
      continue;
    }
    if (first_column < 0)
      first_column = (v - window_first_ + columns_per_frame_) % columns_per_frame_;
    const auto vs = static_cast<std::size_t>(v);
    if (have_column_[vs] != 0) {
      ++stats_.duplicate_columns;
      continue;
    }
    have_column_[vs] = 1;
    ++received_;
    column_time_ns_[vs] = h.timestamp_ns;
    std::copy_n(packet_.range_mm.begin() + static_cast<std::ptrdiff_t>(c * rows), rows,
                range_mm_.begin() + static_cast<std::ptrdiff_t>(vs * rows));
    std::copy_n(packet_.reflectivity.begin() + static_cast<std::ptrdiff_t>(c * rows), rows,
                reflectivity_.begin() + static_cast<std::ptrdiff_t>(vs * rows));
  }
  if (first_column >= 0) {
    if (first_column < last_first_column_) ++stats_.reordered_packets;
    last_first_column_ = std::max(last_first_column_, first_column);
  }
  if (received_ == window_columns_) {
    // When this packet also finished the previous frame, `out` holds that one: this frame is
    // emitted by the next packet or flush().
    if (emitted) return true;
    emit(out);
    return true;
  }
  return emitted;
}

}  // namespace liod::drivers::ouster
