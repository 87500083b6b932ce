/// @file device.cpp
/// The MTi device loop: transport + parser + session + sample stream.

#include "liod/drivers/xsens/device.hpp"

namespace liod::drivers::xsens {
namespace {

SampleStreamOptions stream_options(const DeviceOptions& o) {
  SampleStreamOptions s = o.stream;
  if (s.nominal_rate_hz <= 0.0) {
    for (const OutputConfigEntry& e : o.session.output.view()) {
      if ((e.data_id & xdi::kFullTypeMask) == xdi::kAcceleration && e.rate_hz != kRateEveryPacket) {
        s.nominal_rate_hz = e.rate_hz;
      }
    }
  }
  return s;
}

}  // namespace

std::string_view to_string(DeviceState s) {
  switch (s) {
    case DeviceState::kClosed:
      return "closed";
    case DeviceState::kStarting:
      return "starting";
    case DeviceState::kMeasuring:
      return "measuring";
  }
  return "?";
}

XsensDevice::XsensDevice(Transport& transport, DeviceOptions options, Clock host_clock,
                         SampleSink sink)
    : transport_(transport),
      options_(std::move(options)),
      clock_(std::move(host_clock)),
      sink_(std::move(sink)),
      parser_(options_.max_payload_bytes),
      session_(options_.session),
      stream_(stream_options(options_)),
      read_buffer_(options_.read_chunk_bytes > 0 ? options_.read_chunk_bytes : 512) {}

void XsensDevice::close() {
  transport_.close();
  parser_.finish();
  state_ = DeviceState::kClosed;
}

void XsensDevice::lose(const std::string& why, StampNs now_ns, bool disconnect) {
  last_error_ = transport_.describe() + ": " + why;
  if (disconnect) ++counters_.disconnects;
  close();
  next_open_ns_ = now_ns + options_.reopen_interval_ns;
}

bool XsensDevice::flush_output() {
  const Bytes out = session_.pending_output();
  if (out.empty()) return true;
  const auto written = transport_.write(out, options_.write_timeout_ms);
  session_.clear_output();
  if (!written) {
    lose(written.error().message, clock_(), true);
    return false;
  }
  return true;
}

void XsensDevice::on_frame(const Frame& frame, StampNs receive_ns) {
  if (!session_.on_frame(frame, receive_ns)) return;
  ++counters_.mtdata2;
  const MtData2Status st = decode_mtdata2(frame.payload, packet_);
  if (st == MtData2Status::kTruncated) {
    ++counters_.mtdata2_bad;
    return;
  }
  XsensImuSample sample;
  if (stream_.push(packet_, receive_ns, sample) == SampleVerdict::kAccepted) {
    ++counters_.samples;
    if (sink_) sink_(sample);
  }
}

void XsensDevice::step() {
  StampNs now = clock_();
  if (state_ == DeviceState::kClosed) {
    if (now < next_open_ns_) return;
    const auto opened = transport_.open();
    if (!opened) {
      ++counters_.open_failures;
      last_error_ = opened.error().message;
      next_open_ns_ = now + options_.reopen_interval_ns;
      return;
    }
    ++counters_.opens;
    parser_.finish();
    stream_.restart();
    session_.start(now);
    state_ = DeviceState::kStarting;
  }
  if (!flush_output()) return;

  const auto n = transport_.read(read_buffer_, options_.read_timeout_ms);
  const StampNs receive_ns = clock_();
  if (!n) {
    lose(n.error().message, receive_ns, true);
    return;
  }
  counters_.bytes_read += *n;
  parser_.parse(Bytes{read_buffer_.data(), *n}, [&](const Frame& f) { on_frame(f, receive_ns); });

  now = clock_();
  session_.on_time(now);
  if (session_.failed()) {
    ++counters_.startup_failures;
    lose(session_.error(), now, false);
    return;
  }
  if (session_.measuring()) state_ = DeviceState::kMeasuring;
  flush_output();
}

}  // namespace liod::drivers::xsens
