#pragma once
/// @file simulated_mti.hpp
/// A simulated MTi for the transport tests: answers GoToConfig / SetOutputConfiguration /
/// GoToMeasurement like the device and then streams MTData2 messages built from a known truth,
/// with planted faults (garbage, a wrong checksum, a duplicate, a lost message).

#include <cstdint>
#include <vector>

#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/xbus.hpp"

namespace liod::drivers::xsens::test {

inline constexpr std::uint32_t kFirstTicks = 1000;
inline constexpr std::uint32_t kPeriodTicks = 25;  // 400 Hz

/// The truth of message i of the stream.
inline MtData2 simulated_packet(int i) {
  MtData2 d;
  d.packet_counter = static_cast<std::uint16_t>(i);
  d.sample_time_fine = kFirstTicks + kPeriodTicks * static_cast<std::uint32_t>(i);
  d.acceleration_mps2.present = true;
  d.acceleration_mps2.value = Eigen::Vector3d(0.01 * i, -1.0, 9.81);
  d.rate_of_turn_radps.present = true;
  d.rate_of_turn_radps.value = Eigen::Vector3d(0.001 * i, 0.5, -0.25);
  d.status_word = (i % 97 == 5) ? status::kClipAccZ : 0U;
  return d;
}

struct StreamFaults {
  int garbage_before = 100;  ///< noise bytes before this message
  int bad_checksum = 200;    ///< this message's checksum is wrong
  int duplicated = 300;      ///< this message is sent twice
  int lost = 400;            ///< this message is never sent
};

/// Bytes of messages [first, last) with the faults planted.
inline std::vector<std::uint8_t> simulated_stream(int first, int last,
                                                  const StreamFaults& faults = {}) {
  std::vector<std::uint8_t> out;
  std::vector<std::uint8_t> msg(256);
  for (int i = first; i < last; ++i) {
    if (i == faults.lost) continue;
    if (i == faults.garbage_before) {
      const std::uint8_t noise[] = {0xFA, 0xFF, 0x36, 0x40, 0x00, 0x13, 0xFA, 0x77};
      out.insert(out.end(), std::begin(noise), std::end(noise));
    }
    const std::size_t n = encode_mtdata2_message(simulated_packet(i), msg);
    if (i == faults.bad_checksum) msg[n - 1] ^= 0x5AU;
    out.insert(out.end(), msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(n));
    if (i == faults.duplicated)
      out.insert(out.end(), msg.begin(), msg.begin() + static_cast<std::ptrdiff_t>(n));
  }
  return out;
}

/// A framed reply.
inline std::vector<std::uint8_t> reply(MessageId id, Bytes payload = {}) {
  std::vector<std::uint8_t> out(payload.size() + kExtendedOverheadBytes);
  out.resize(build_message(id, payload, out));
  return out;
}

}  // namespace liod::drivers::xsens::test
