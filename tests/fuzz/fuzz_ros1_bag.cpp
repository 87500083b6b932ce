/// @file fuzz_ros1_bag.cpp
/// The ROS 1 bag reader on arbitrary file bytes (written to a temporary file): opened, every
/// message read to the end or to the first error, each message then given to every decoder of
/// its topic's kind. Checks: messages leave in log-time order, an error comes with a message and
/// ends the reading, the counters count what was returned.

#include <cstdio>
#include <string>

#include "fuzz_common.hpp"
#include "liod/bag/bag.hpp"
#include "liod/bag/ros_messages.hpp"

using liod::fuzz::check;

namespace {

void decode(const liod::bag::TopicInfo& topic, const std::vector<std::uint8_t>& data) {
  using liod::bag::MessageKind;
  const MessageKind k = liod::bag::message_kind(topic.type);
  switch (k) {
    case MessageKind::kPointCloud2: {
      auto c = liod::bag::decode_point_cloud2(topic.encoding, data);
      if (c) check(c->scan.start_ns <= c->scan.end_ns, "bag: cloud start <= end");
      break;
    }
    case MessageKind::kLivoxCustom:
      (void)liod::bag::decode_livox_custom(topic.encoding, data);
      break;
    case MessageKind::kImu:
      (void)liod::bag::decode_imu(topic.encoding, data);
      break;
    case MessageKind::kString:
      (void)liod::bag::decode_string(topic.encoding, data);
      break;
    case MessageKind::kOther:
      break;
    default:
      (void)liod::bag::decode_packets(k, topic.encoding, data);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string& path = liod::fuzz::write_temp_input("bag", ".bag", data, size);
  auto reader = liod::bag::open_bag(path);
  if (!reader) {
    check(!reader.error().empty(), "bag: open error has a message");
    return 0;
  }
  liod::bag::BagMessage m;
  std::int64_t last = INT64_MIN;
  std::uint64_t n = 0;
  for (;;) {
    auto more = (*reader)->next(m);
    if (!more) {
      check(!more.error().empty(), "bag: read error has a message");
      check(!(*reader)->next(m).has_value(), "bag: an error ends the reading");
      break;
    }
    if (!*more) break;
    check(m.topic < (*reader)->topics().size(), "bag: message topic index valid");
    check(m.log_time_ns >= last, "bag: messages in log-time order");
    last = m.log_time_ns;
    ++n;
    decode((*reader)->topics()[m.topic], m.data);
  }
  check((*reader)->counters().messages == n, "bag: counters().messages counts what was returned");
  return 0;
}
