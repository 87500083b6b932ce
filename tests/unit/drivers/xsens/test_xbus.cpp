/// @file test_xbus.cpp
/// Xbus framing on the real captured messages and on the frames written out in the sources, the
/// extended-length form, the streaming parser's resynchronisation and its counters.

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <random>
#include <vector>

#include "liod/drivers/xsens/xbus.hpp"
#include "xsens_test_util.hpp"

namespace liod::drivers::xsens {
namespace {

using Buffer = std::vector<std::uint8_t>;

const char* const kCaptureFiles[] = {
    "test_parse_Configuration__test_packet.bin",
    "test_parse_FirmwareRev__test_packet.bin",
    "test_parse_GoToConfigAck__test_packet.bin",
    "test_parse_GotoMeasurementAck__test_packet.bin",
    "test_parse_InitMTResults__test_packet.bin",
    "test_parse_OutputConfiguration__test_packet.bin",
    "test_parse_StringOutputType__test_packet.bin",
    "test_parse_mdata2_full__test_packet.bin",
    "test_parse_mdata2_number_formats_2__test_packet.bin",
    "test_parse_mdata2_number_formats__test_packet.bin",
    "test_parse_mdata2_quat_minimal__test_packet.bin",
    "test_parse_mdata2_rotmatrix_double__test_packet.bin",
    "test_parse_mdata2_rotmatrix_float__test_packet.bin",
    "test_parse_mdata2_rotmatrix_fp1220__test_packet.bin",
    "test_parse_mdata2_rotmatrix_fp1632__test_packet.bin",
    "test_parse_mdata2_shake_clipping__test_packet.bin",
};

Buffer built(std::size_t (*builder)(std::span<std::uint8_t>)) {
  Buffer out(16);
  out.resize(builder(out));
  return out;
}

TEST(XsensXbus, CommandFramesMatchThePublishedBytes) {
  // drivers/FORMATS.md §5.2 (frames without payload) and docs/mtmanager_packets.md.
  EXPECT_EQ(built(build_go_to_config), (Buffer{0xFA, 0xFF, 0x30, 0x00, 0xD1}));
  EXPECT_EQ(built(build_go_to_measurement), (Buffer{0xFA, 0xFF, 0x10, 0x00, 0xF1}));
  EXPECT_EQ(built(build_req_did), (Buffer{0xFA, 0xFF, 0x00, 0x00, 0x01}));
  EXPECT_EQ(built(build_reset), (Buffer{0xFA, 0xFF, 0x40, 0x00, 0xC1}));
  EXPECT_EQ(built(build_req_output_configuration), (Buffer{0xFA, 0xFF, 0xC0, 0x00, 0x41}));
}

TEST(XsensXbus, SetOutputConfigurationMatchesMtManagersBytes) {
  // docs/mtmanager_packets.md "SetOutputConfiguration - 0xC0": 12 entries, checksum 0x99.
  OutputConfiguration c;
  const std::array<OutputConfigEntry, 12> entries{{{0x1020, 0xFFFF},
                                                   {0x1060, 0xFFFF},
                                                   {0x2010, 400},
                                                   {0x4020, 400},
                                                   {0x4010, 400},
                                                   {0x4030, 400},
                                                   {0x8020, 400},
                                                   {0x8030, 400},
                                                   {0xC020, 100},
                                                   {0x0810, 10},
                                                   {0x3010, 50},
                                                   {0xE020, 0xFFFF}}};
  for (const auto& e : entries) ASSERT_TRUE(c.add(e.data_id, e.rate_hz));
  Buffer out(64);
  out.resize(build_set_output_configuration(c, out));
  const Buffer expected{0xFA, 0xFF, 0xC0, 0x30, 0x10, 0x20, 0xFF, 0xFF, 0x10, 0x60, 0xFF,
                        0xFF, 0x20, 0x10, 0x01, 0x90, 0x40, 0x20, 0x01, 0x90, 0x40, 0x10,
                        0x01, 0x90, 0x40, 0x30, 0x01, 0x90, 0x80, 0x20, 0x01, 0x90, 0x80,
                        0x30, 0x01, 0x90, 0xC0, 0x20, 0x00, 0x64, 0x08, 0x10, 0x00, 0x0A,
                        0x30, 0x10, 0x00, 0x32, 0xE0, 0x20, 0xFF, 0xFF, 0x99};
  EXPECT_EQ(out, expected);
}

TEST(XsensXbus, EveryRealCaptureIsOneValidFrame) {
  for (const char* name : kCaptureFiles) {
    LIOD_XSENS_CAPTURE(bytes, name);
    Frame frame;
    std::size_t size = 0;
    ASSERT_EQ(decode_frame(bytes, frame, size), FrameStatus::kOk) << name;
    EXPECT_EQ(size, bytes.size()) << name;
    EXPECT_EQ(frame.bus_id, kMasterBusId);
    EXPECT_EQ(frame.payload.size(), bytes[3]) << name;
    EXPECT_EQ(checksum(frame.bus_id, frame.message_id, frame.payload), bytes.back()) << name;
  }
}

TEST(XsensXbus, ConcatenatedCapturesParseWithoutGarbage) {
  LIOD_XSENS_CAPTURE(bytes, "all_test_messages_concatenated.bin");
  XbusParser parser;
  std::vector<std::uint8_t> mids;
  parser.parse(bytes, [&](const Frame& f) { mids.push_back(f.message_id); });
  EXPECT_EQ(mids.size(), 16U);
  EXPECT_EQ(parser.counters().frames, 16U);
  EXPECT_EQ(parser.counters().garbage_bytes, 0U);
  EXPECT_EQ(parser.counters().frame_bytes, bytes.size());
  ASSERT_FALSE(mids.empty());
  EXPECT_EQ(mids.front(), 0x31);  // file order: GoToConfigAck first
}

TEST(XsensXbus, AckAndErrorMessages) {
  LIOD_XSENS_CAPTURE(ack, "test_parse_OutputConfiguration__test_packet.bin");
  Frame frame;
  std::size_t size = 0;
  ASSERT_EQ(decode_frame(ack, frame, size), FrameStatus::kOk);
  EXPECT_EQ(frame.message_id, ack_id(MessageId::kSetOutputConfiguration));
  OutputConfiguration c;
  ASSERT_TRUE(parse_output_configuration(frame.payload, c));
  // MT Manager: {(PacketCounter, Freq: 65535), (SampleTimeFine, Freq: 65535)}
  ASSERT_EQ(c.count, 2U);
  EXPECT_EQ(c.entries[0], (OutputConfigEntry{0x1020, 65535}));
  EXPECT_EQ(c.entries[1], (OutputConfigEntry{0x1060, 65535}));

  LIOD_XSENS_CAPTURE(init, "test_parse_InitMTResults__test_packet.bin");
  ASSERT_EQ(decode_frame(init, frame, size), FrameStatus::kOk);
  ASSERT_TRUE(parse_device_id(frame.payload).has_value());
  EXPECT_EQ(*parse_device_id(frame.payload), 0x037003F8U);  // MT Manager: DeviceID 037003F8

  const std::array<std::uint8_t, 1> invalid_param{33};
  const auto e = parse_error(invalid_param);
  ASSERT_TRUE(e.has_value());
  EXPECT_EQ(e->code, 33);
  EXPECT_NE(describe(*e).find("InvalidParameter"), std::string::npos);
  const std::array<std::uint8_t, 5> device_error{40, 0, 0, 0, 6};
  const auto d = parse_error(device_error);
  ASSERT_TRUE(d.has_value() && d->detail.has_value());
  EXPECT_EQ(*d->detail, 6U);
  EXPECT_FALSE(parse_error({}).has_value());
  EXPECT_FALSE(parse_output_configuration(std::array<std::uint8_t, 3>{1, 2, 3}, c));
}

TEST(XsensXbus, ExtendedLengthForm) {
  Buffer payload(300);
  for (std::size_t i = 0; i < payload.size(); ++i) payload[i] = static_cast<std::uint8_t>(i * 7);
  Buffer out(400);
  const std::size_t n = build_message(MessageId::kMtData2, payload, out);
  ASSERT_EQ(n, payload.size() + kExtendedOverheadBytes);
  EXPECT_EQ(out[3], 0xFF);
  EXPECT_EQ(out[4], 0x01);  // 300 = 0x012C, big-endian
  EXPECT_EQ(out[5], 0x2C);
  unsigned sum = 0;
  for (std::size_t i = 1; i < n; ++i) sum += out[i];
  EXPECT_EQ(sum & 0xFFU, 0U);
  Frame frame;
  std::size_t size = 0;
  ASSERT_EQ(decode_frame(Bytes{out.data(), n}, frame, size), FrameStatus::kOk);
  EXPECT_EQ(size, n);
  EXPECT_TRUE(
      std::equal(payload.begin(), payload.end(), frame.payload.begin(), frame.payload.end()));
  // 254 bytes is still the standard form, 255 the extended one.
  EXPECT_EQ(build_message(MessageId::kMtData2, Bytes{payload.data(), 254}, out), 259U);
  EXPECT_EQ(build_message(MessageId::kMtData2, Bytes{payload.data(), 255}, out), 262U);
  EXPECT_EQ(out[3], 0xFF);
  EXPECT_EQ(build_message(MessageId::kMtData2, payload, std::span<std::uint8_t>{out.data(), 10}),
            0U);
  // Too long for the caller's limit.
  EXPECT_EQ(decode_frame(Bytes{out.data(), 262}, frame, size, 100), FrameStatus::kTooLong);
}

TEST(XsensXbus, ParserResynchronisesAndCounts) {
  LIOD_XSENS_CAPTURE(a, "test_parse_mdata2_full__test_packet.bin");
  LIOD_XSENS_CAPTURE(b, "test_parse_mdata2_quat_minimal__test_packet.bin");
  Buffer stream;
  const Buffer noise{0x00, 0x13, 0xFA, 0x00, 0xFA};  // false preambles included
  stream.insert(stream.end(), noise.begin(), noise.end());
  stream.insert(stream.end(), a.begin(), a.end());
  Buffer corrupted = b;
  corrupted[10] ^= 0x40U;  // wrong checksum
  stream.insert(stream.end(), corrupted.begin(), corrupted.end());
  stream.insert(stream.end(), a.begin(), a.begin() + 20);  // truncated: next frame starts inside
  stream.insert(stream.end(), b.begin(), b.end());
  stream.insert(stream.end(), b.begin(), b.begin() + 7);  // cut at the end of the stream

  XbusParser parser;
  std::vector<std::size_t> sizes;
  // Feed in odd chunk sizes to cross every boundary.
  std::size_t pos = 0;
  std::size_t chunk = 1;
  while (pos < stream.size()) {
    const std::size_t n = std::min(chunk, stream.size() - pos);
    parser.parse(Bytes{stream.data() + pos, n},
                 [&](const Frame& f) { sizes.push_back(f.payload.size()); });
    pos += n;
    chunk = chunk % 13 + 1;
  }
  parser.finish([&](const Frame& f) { sizes.push_back(f.payload.size()); });
  const auto& c = parser.counters();
  EXPECT_EQ(sizes, (std::vector<std::size_t>{a.size() - 5, b.size() - 5}));
  EXPECT_EQ(c.frames, 2U);
  EXPECT_EQ(c.bad_checksums, 1U);
  EXPECT_EQ(c.truncated_frames, 2U);
  EXPECT_EQ(c.frame_bytes + c.garbage_bytes, stream.size());
}

TEST(XsensXbus, ParserHandlesFramesLongerThanAFeed) {
  Buffer payload(1000, 0x5A);
  Buffer frame(1100);
  frame.resize(build_message(MessageId::kMtData2, payload, frame));
  XbusParser parser(2048);
  Buffer stream;
  for (int i = 0; i < 5; ++i) stream.insert(stream.end(), frame.begin(), frame.end());
  int frames = 0;
  parser.parse(stream, [&](const Frame& f) {
    ++frames;
    EXPECT_EQ(f.payload.size(), payload.size());
  });
  EXPECT_EQ(frames, 5);
  // A parser whose limit is below the frame size counts it as oversize, never delivers it.
  XbusParser small(512);
  int delivered = 0;
  small.parse(stream, [&](const Frame&) { ++delivered; });
  EXPECT_EQ(delivered, 0);
  EXPECT_GE(small.counters().oversize_frames, 5U);
}

TEST(XsensXbus, RandomCorruptionNeverCrashesAndNeverDeliversABadFrame) {
  LIOD_XSENS_CAPTURE(all, "all_test_messages_concatenated.bin");
  std::mt19937 rng(1234);
  for (int round = 0; round < 300; ++round) {
    Buffer stream = all;
    std::uniform_int_distribution<std::size_t> at(0, stream.size() - 1);
    const int flips = round % 8;
    for (int i = 0; i < flips; ++i) stream[at(rng)] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
    const std::size_t cut = at(rng);
    if (round % 3 == 0)
      stream.erase(
          stream.begin() + static_cast<std::ptrdiff_t>(cut),
          stream.begin() + static_cast<std::ptrdiff_t>(std::min(cut + rng() % 40, stream.size())));
    XbusParser parser(2048);
    parser.parse(stream, [&](const Frame& f) {
      EXPECT_EQ(checksum(f.bus_id, f.message_id, f.payload),
                static_cast<std::uint8_t>(f.payload.data()[f.payload.size()]));
    });
    parser.finish();
    const auto& c = parser.counters();
    EXPECT_EQ(c.frame_bytes + c.garbage_bytes, stream.size());
    EXPECT_LE(c.frames, 16U);
  }
}

}  // namespace
}  // namespace liod::drivers::xsens
