/// @file fuzz_xsens.cpp
/// Xsens Xbus byte stream: the input is fed to an XbusParser in chunks of 1 + size % 64 bytes,
/// every frame's payload goes through decode_mtdata2 (MTData2 frames) or the reply parsers, and the
/// whole input is also decoded as one MTData2 payload. Checks the parser's documented accounting:
/// after finish(), every byte fed is in a frame or garbage.

#include <algorithm>

#include "fuzz_common.hpp"
#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/xbus.hpp"

namespace xsens = liod::drivers::xsens;
using liod::fuzz::check;

namespace {

void on_frame(const xsens::Frame& frame) {
  check(frame.bus_id == xsens::kMasterBusId, "xsens: only BID 0xFF frames are delivered");
  if (frame.message_id == static_cast<std::uint8_t>(xsens::MessageId::kMtData2)) {
    xsens::MtData2 m;
    (void)xsens::decode_mtdata2(frame.payload, m);
  } else {
    xsens::OutputConfiguration config;
    (void)xsens::parse_output_configuration(frame.payload, config);
    if (const auto error = xsens::parse_error(frame.payload)) (void)xsens::describe(*error);
    (void)xsens::parse_device_id(frame.payload);
    (void)xsens::message_name(frame.message_id);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  liod::fuzz::Bytes input(data, size);
  xsens::MtData2 whole;
  const xsens::MtData2Status status = xsens::decode_mtdata2(input, whole);
  check(!xsens::to_string(status).empty(), "xsens: status has a name");

  const std::size_t chunk = 1 + size % 64;
  xsens::XbusParser parser(1024);
  xsens::Frame frame;
  std::uint64_t fed = 0;
  while (!input.empty()) {
    const std::size_t n = std::min(chunk, input.size());
    const std::size_t taken = parser.feed(input.first(n));
    fed += taken;
    input = input.subspan(taken);
    while (parser.next(frame)) on_frame(frame);
  }
  parser.finish(on_frame);
  const xsens::ParserCounters& c = parser.counters();
  check(c.frame_bytes + c.garbage_bytes == fed,
        "xsens parser: frame_bytes + garbage_bytes == bytes fed after finish()");
  check(parser.buffered_bytes() == 0, "xsens parser: nothing buffered after finish()");
  return 0;
}
