/// @file fuzz_ros_messages.cpp
/// The ROS message decoders on one arbitrary message: the first byte picks the decoder (low 3
/// bits) and the encoding (bit 3: CDR), the rest is the serialized message. Checks: a decoded
/// cloud's start <= end and every point's offset within it; decoded packets lie inside the input.

#include "fuzz_common.hpp"
#include "liod/bag/ros_messages.hpp"

using liod::bag::MessageKind;
using liod::fuzz::check;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const auto enc = (data[0] & 0x08) != 0 ? liod::bag::Encoding::kCdr : liod::bag::Encoding::kRos1;
  const std::span<const std::uint8_t> msg(data + 1, size - 1);
  const auto check_cloud = [](const auto& c) {
    if (!c) {
      check(!c.error().empty(), "ros: decode error has a message");
      return;
    }
    check(c->scan.start_ns <= c->scan.end_ns, "ros: cloud start <= end");
    for (const liod::LidarPoint& p : c->scan.points) {
      check(c->scan.start_ns + static_cast<std::int64_t>(p.offset_ns) <= c->scan.end_ns,
            "ros: point time within the sweep");
    }
  };
  constexpr MessageKind kPackets[] = {MessageKind::kOusterPacket, MessageKind::kVelodyneScan,
                                      MessageKind::kPandarScan, MessageKind::kNebulaPackets};
  switch (data[0] & 0x07) {
    case 0:
      check_cloud(liod::bag::decode_point_cloud2(enc, msg));
      break;
    case 1: {
      liod::bag::CloudOptions o;
      o.time_field = "timestamp";
      o.time_unit = liod::bag::TimeUnit::kMicroseconds;
      check_cloud(liod::bag::decode_point_cloud2(enc, msg, o));
      break;
    }
    case 2:
      check_cloud(liod::bag::decode_livox_custom(enc, msg));
      break;
    case 3:
      (void)liod::bag::decode_imu(enc, msg);
      break;
    default: {
      auto p = liod::bag::decode_packets(kPackets[(data[0] & 0x07) - 4], enc, msg);
      if (!p) break;
      for (const liod::bag::PacketPayload& q : *p) {
        check(q.bytes.empty() || (q.bytes.data() >= msg.data() &&
                                  q.bytes.data() + q.bytes.size() <= msg.data() + msg.size()),
              "ros: packet payload inside the message");
      }
      break;
    }
  }
  return 0;
}
