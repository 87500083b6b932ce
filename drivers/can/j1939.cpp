#include "liod/drivers/can/j1939.hpp"

#include <algorithm>
#include <cmath>

#include "text.hpp"

namespace liod::drivers::can {

namespace {

constexpr std::uint32_t kPriorityShift = 26;
constexpr std::uint32_t kPgnShift = 8;
constexpr std::uint32_t kPgnMask = 0x3FFFF;  // EDP, DP, PF, PS
constexpr std::uint32_t kPdu2MinPf = 240;
constexpr std::uint32_t kMaxPriority = 7;
constexpr std::uint16_t kFirstError16 = 0xFE00;
constexpr std::uint16_t kFirstNotAvailable16 = 0xFF00;
constexpr std::uint16_t kNotAvailable16 = 0xFFFF;
constexpr std::size_t kMeritByte = 6;
constexpr std::size_t kLastByte = 7;
constexpr int kMeritBits = 2;
constexpr std::uint8_t kMeritMask = 0x3;
constexpr std::size_t kAxes = 3;

std::uint32_t pdu_format(std::uint32_t pgn) {
  return (pgn >> 8) & 0xFF;
}

J1939Status classify(std::uint16_t raw) {
  if (raw <= kJ1939MaxValid16) return J1939Status::kOk;
  if (raw < kFirstError16) return J1939Status::kReserved;
  if (raw < kFirstNotAvailable16) return J1939Status::kError;
  return J1939Status::kNotAvailable;
}

// Ranks the statuses so a message reports its most telling invalid axis: the enumerators of the
// value checks are declared in increasing severity (ok, reserved, error, not available).
int severity(J1939Status s) {
  return static_cast<int>(s);
}

// Reads three LE u16 axes, the merit byte, and the validity of the whole message.
J1939Status read_axes(Bytes payload, std::array<std::uint16_t, kAxes>& raw,
                      std::array<std::uint8_t, kAxes>& merit, bool& at_limit) {
  if (payload.size() < kJ1939PayloadBytes) return J1939Status::kBadLength;
  J1939Status worst = J1939Status::kOk;
  at_limit = false;
  for (std::size_t i = 0; i < kAxes; ++i) {
    raw[i] = load_le<std::uint16_t>(payload.data() + 2 * i);
    const J1939Status s = classify(raw[i]);
    if (severity(s) > severity(worst)) worst = s;
    if (raw[i] == 0 || raw[i] == kJ1939MaxValid16) at_limit = true;
  }
  const std::uint8_t m = payload[kMeritByte];
  for (std::size_t i = 0; i < kAxes; ++i) {
    merit[i] = static_cast<std::uint8_t>((m >> (kMeritBits * static_cast<int>(i))) & kMeritMask);
  }
  return worst;
}

// Encodes one physical value; returns true when clamped.
bool encode_axis(double value, double scale, double offset, std::uint8_t* out) {
  std::uint16_t raw = kNotAvailable16;
  bool clamped = false;
  if (!std::isnan(value)) {
    const double steps = std::round((value - offset) / scale);
    const double limited = std::clamp(steps, 0.0, static_cast<double>(kJ1939MaxValid16));
    clamped = limited != steps;
    raw = static_cast<std::uint16_t>(limited);
  }
  out[0] = static_cast<std::uint8_t>(raw & 0xFF);
  out[1] = static_cast<std::uint8_t>(raw >> 8);
  return clamped;
}

std::uint8_t pack_merit(const std::array<std::uint8_t, kAxes>& merit) {
  std::uint32_t m = 0;
  for (std::size_t i = 0; i < kAxes; ++i) {
    m |= static_cast<std::uint32_t>(merit[i] & kMeritMask) << (kMeritBits * static_cast<int>(i));
  }
  return static_cast<std::uint8_t>(m);
}

}  // namespace

J1939Id decode_j1939_id(std::uint32_t id29) {
  J1939Id id;
  id.priority = static_cast<std::uint8_t>((id29 >> kPriorityShift) & kMaxPriority);
  id.source_address = static_cast<std::uint8_t>(id29 & 0xFF);
  const std::uint32_t pgn_field = (id29 >> kPgnShift) & kPgnMask;
  if (pdu_format(pgn_field) >= kPdu2MinPf) {
    id.pgn = pgn_field;
    id.destination_address = kJ1939GlobalAddress;
  } else {
    id.pgn = pgn_field & ~0xFFu;
    id.destination_address = static_cast<std::uint8_t>(pgn_field & 0xFF);
  }
  return id;
}

std::expected<std::uint32_t, std::string> encode_j1939_id(const J1939Id& id) {
  if (id.priority > kMaxPriority) {
    return std::unexpected(text::fmt("J1939 priority {} is above 7", id.priority));
  }
  if (id.pgn > kPgnMask) {
    return std::unexpected(text::fmt("J1939 PGN {} does not fit 18 bits", id.pgn));
  }
  std::uint32_t pgn_field = id.pgn;
  if (pdu_format(id.pgn) < kPdu2MinPf) {
    if ((id.pgn & 0xFF) != 0) {
      return std::unexpected(
          text::fmt("J1939 PGN {} is PDU1 (PF < 240) but has a non-zero PS byte", id.pgn));
    }
    pgn_field |= id.destination_address;
  }
  return (static_cast<std::uint32_t>(id.priority) << kPriorityShift) | (pgn_field << kPgnShift) |
         id.source_address;
}

const char* to_string(J1939Status status) {
  switch (status) {
    case J1939Status::kOk:
      return "ok";
    case J1939Status::kBadLength:
      return "bad length";
    case J1939Status::kReserved:
      return "reserved value";
    case J1939Status::kError:
      return "error indicator";
    case J1939Status::kNotAvailable:
      return "not available";
  }
  return "unknown";
}

J1939Status decode_angular_rate(Bytes payload, J1939AngularRate& out) {
  std::array<std::uint16_t, kAxes> raw{};
  std::array<std::uint8_t, kAxes> merit{};
  bool at_limit = false;
  const J1939Status s = read_axes(payload, raw, merit, at_limit);
  if (s == J1939Status::kBadLength) return s;
  out.raw = raw;
  if (s != J1939Status::kOk) return s;
  for (std::size_t i = 0; i < kAxes; ++i) {
    out.rate_dps[i] = raw[i] * kAriScaleDps + kAriOffsetDps;
  }
  out.merit = merit;
  out.latency_raw = payload[kLastByte];
  out.at_range_limit = at_limit;
  return s;
}

J1939Status decode_acceleration(Bytes payload, J1939Acceleration& out) {
  std::array<std::uint16_t, kAxes> raw{};
  std::array<std::uint8_t, kAxes> merit{};
  bool at_limit = false;
  const J1939Status s = read_axes(payload, raw, merit, at_limit);
  if (s == J1939Status::kBadLength) return s;
  out.raw = raw;
  if (s != J1939Status::kOk) return s;
  for (std::size_t i = 0; i < kAxes; ++i) {
    out.accel_mps2[i] = raw[i] * kAccsScaleMps2 + kAccsOffsetMps2;
  }
  out.merit = merit;
  out.transmit_rate_raw =
      static_cast<std::uint8_t>((payload[kMeritByte] >> (kMeritBits * kAxes)) & kMeritMask);
  out.at_range_limit = at_limit;
  return s;
}

int encode_angular_rate(const J1939AngularRate& in,
                        std::span<std::uint8_t, kJ1939PayloadBytes> out) {
  int clamped = 0;
  for (std::size_t i = 0; i < kAxes; ++i) {
    clamped += encode_axis(in.rate_dps[i], kAriScaleDps, kAriOffsetDps, out.data() + 2 * i) ? 1 : 0;
  }
  out[kMeritByte] = pack_merit(in.merit);
  out[kLastByte] = in.latency_raw;
  return clamped;
}

int encode_acceleration(const J1939Acceleration& in,
                        std::span<std::uint8_t, kJ1939PayloadBytes> out) {
  int clamped = 0;
  for (std::size_t i = 0; i < kAxes; ++i) {
    clamped +=
        encode_axis(in.accel_mps2[i], kAccsScaleMps2, kAccsOffsetMps2, out.data() + 2 * i) ? 1 : 0;
  }
  out[kMeritByte] = static_cast<std::uint8_t>(
      pack_merit(in.merit) | ((in.transmit_rate_raw & kMeritMask) << (kMeritBits * kAxes)));
  out[kLastByte] = 0xFF;  // reserved: J1939 sends unused bytes as 0xFF
  return clamped;
}

}  // namespace liod::drivers::can
