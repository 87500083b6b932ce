/// @file fuzz_can.cpp
/// CAN: every line of the input goes through parse_candump_line; a parsed frame is decoded as
/// J1939 (identifier, ARI, ACCS), as every Xsens CAN message kind and as an error frame, and
/// written back with append_candump_line, which must parse to a frame of the same content.

#include <string>

#include "fuzz_common.hpp"
#include "liod/drivers/can/can_frame.hpp"
#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/j1939.hpp"
#include "liod/drivers/can/xsens_can.hpp"

namespace can = liod::drivers::can;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view text(reinterpret_cast<const char*>(data), size);
  const can::XsensCanIds ids;
  std::string written;
  while (!text.empty()) {
    const std::size_t eol = text.find('\n');
    const std::string_view line = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view{} : text.substr(eol + 1);

    can::CanFrame frame;
    std::string_view interface;
    const auto parsed = can::parse_candump_line(line, frame, interface);
    if (!parsed) {
      check(!parsed.error().empty(), "candump: error has a message");
      continue;
    }
    check(frame.dlc <= can::kMaxDataLength, "candump: dlc <= 8");
    const liod::drivers::Bytes payload = frame.payload();
    if (frame.extended) {
      const can::J1939Id id = can::decode_j1939_id(frame.id);
      (void)can::encode_j1939_id(id);
      can::J1939AngularRate rate;
      can::J1939Acceleration accel;
      check(can::to_string(can::decode_angular_rate(payload, rate)) != nullptr, "j1939 status");
      check(can::to_string(can::decode_acceleration(payload, accel)) != nullptr, "j1939 status");
    }
    if (const auto kind = ids.kind_of(frame)) {
      can::XsensCanMessage message;
      (void)can::decode_xsens_can(*kind, payload, message);
    }
    for (std::size_t k = 0; k < can::kXsensCanKindCount; ++k) {
      can::XsensCanMessage message;
      (void)can::decode_xsens_can(static_cast<can::XsensCanKind>(k), payload, message);
    }
    const can::CanErrorInfo info = can::interpret_error_frame(frame);
    (void)can::next_bus_state(can::CanBusState::kErrorActive, info);

    written.clear();
    can::append_candump_line(frame, interface, written);
    can::CanFrame again;
    std::string_view interface_again;
    const auto reparsed = can::parse_candump_line(written, again, interface_again);
    if (!reparsed) {
      std::fprintf(stderr, "candump round trip: '%s' -> '%s': %s\n", std::string(line).c_str(),
                   written.c_str(), reparsed.error().c_str());
      std::abort();
    }
    check(can::same_content(frame, again) && interface_again == interface,
          "candump round trip: the written line parses to the same frame and interface");
  }
  return 0;
}
