#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "liod/bag/ros_messages.hpp"
#include "unit/bag/bag_test_writer.hpp"

namespace {

using liod::bag::Encoding;
using liod::test_support::CloudField;
using liod::test_support::make_cloud;

constexpr std::int64_t kStamp = 1'700'000'123'456'789'000;
constexpr std::uint8_t kU8 = 2, kU16 = 4, kU32 = 6, kF32 = 7, kF64 = 8;

/// One driver's layout: fields, and point i's values given its position and time.
struct Layout {
  const char* name;
  std::vector<CloudField> fields;
  /// values of point i (x y z intensity ring ... time in the driver's convention)
  std::vector<double> (*point)(int i);
  /// point i's absolute time [ns] as the driver means it
  std::int64_t (*time_ns)(int i);
};

double px(int i) {
  return 1.0 + 0.25 * i;
}
double py(int i) {
  return -2.0 + 0.5 * i;
}
double pz(int i) {
  return 0.125 * i;
}

const std::vector<Layout>& layouts() {
  static const std::vector<Layout> l = {
      {"ouster",  // ouster_ros: t uint32 ns since the header stamp
       {{"x", kF32},
        {"y", kF32},
        {"z", kF32},
        {"intensity", kF32},
        {"t", kU32},
        {"reflectivity", kU16},
        {"ring", kU16},
        {"ambient", kU16},
        {"range", kU32}},
       [](int i) {
         return std::vector<double>{px(i), py(i),          pz(i), 10.0 * i, 48'828.0 * i,
                                    7,     double(i % 64), 3,     1000};
       },
       [](int i) -> std::int64_t { return kStamp + 48'828LL * i; }},
      {"velodyne",  // velodyne_pointcloud: time float32 s relative, stamp = end of the sweep
       {{"x", kF32}, {"y", kF32}, {"z", kF32}, {"intensity", kF32}, {"ring", kU16}, {"time", kF32}},
       [](int i) {
         return std::vector<double>{px(i), py(i), pz(i), 10.0 * i, double(i % 16), -0.1 + 1e-3 * i};
       },
       [](int i) -> std::int64_t {
         return kStamp + std::llround(double(float(-0.1 + 1e-3 * i)) * 1e9);
       }},
      {"hesai",  // HesaiLidar ROS: timestamp float64 s since the epoch
       {{"x", kF32},
        {"y", kF32},
        {"z", kF32},
        {"intensity", kF32},
        {"timestamp", kF64},
        {"ring", kU16}},
       [](int i) {
         return std::vector<double>{
             px(i), py(i), pz(i), 10.0 * i, 1'700'000'123.5 + 1e-4 * i, double(i % 32)};
       },
       [](int i) -> std::int64_t { return std::llround((1'700'000'123.5 + 1e-4 * i) * 1e9); }},
      {"robosense",  // rslidar_sdk: ring, then timestamp float64 s since the epoch
       {{"x", kF32},
        {"y", kF32},
        {"z", kF32},
        {"intensity", kF32},
        {"ring", kU16},
        {"timestamp", kF64}},
       [](int i) {
         return std::vector<double>{px(i),    py(i),          pz(i),
                                    10.0 * i, double(i % 32), 1'700'000'200.25 + 2e-5 * i};
       },
       [](int i) -> std::int64_t { return std::llround((1'700'000'200.25 + 2e-5 * i) * 1e9); }},
      {"livox2",  // livox_ros_driver2 PointCloud2: timestamp float64 ns since the epoch
       {{"x", kF32},
        {"y", kF32},
        {"z", kF32},
        {"intensity", kF32},
        {"tag", kU8},
        {"line", kU8},
        {"timestamp", kF64}},
       [](int i) {
         return std::vector<double>{
             px(i), py(i), pz(i), 10.0 * i, 0, double(i % 4), 1.7e18 + 4096.0 * i};
       },
       [](int i) -> std::int64_t { return std::llround(1.7e18 + 4096.0 * i); }},
      {"nebula",  // Autoware nebula PointXYZIRCAEDT: time_stamp uint32 ns since the stamp
       {{"x", kF32},
        {"y", kF32},
        {"z", kF32},
        {"intensity", kU8},
        {"return_type", kU8},
        {"channel", kU16},
        {"azimuth", kF32},
        {"elevation", kF32},
        {"distance", kF32},
        {"time_stamp", kU32}},
       [](int i) {
         return std::vector<double>{px(i),          py(i), pz(i), double(i), 1,
                                    double(i % 40), 0,     0,     1,         1000.0 * i};
       },
       [](int i) -> std::int64_t { return kStamp + 1000LL * i; }},
  };
  return l;
}

TEST(PointCloud2, EveryDriverLayoutBothEncodings) {
  constexpr int kN = 50;
  for (const Layout& l : layouts()) {
    for (Encoding e : {Encoding::kRos1, Encoding::kCdr}) {
      for (bool be : {false, true}) {
        SCOPED_TRACE(std::string(l.name) + (e == Encoding::kCdr ? " cdr" : " ros1") +
                     (be ? " big-endian" : ""));
        std::vector<std::vector<double>> v;
        // Points in reverse time order: start / end are the earliest / latest, not first / last.
        for (int i = kN - 1; i >= 0; --i) v.push_back(l.point(i));
        auto c = liod::bag::decode_point_cloud2(e, make_cloud(e, kStamp, l.fields, v, be));
        ASSERT_TRUE(c) << c.error();
        ASSERT_EQ(c->scan.points.size(), std::size_t{kN});
        EXPECT_EQ(c->scan.start_ns, l.time_ns(0));
        EXPECT_EQ(c->scan.end_ns, l.time_ns(kN - 1));
        for (int k = 0; k < kN; ++k) {
          const int i = kN - 1 - k;
          const liod::LidarPoint& p = c->scan.points[static_cast<std::size_t>(k)];
          EXPECT_EQ(p.x, float(px(i)));
          EXPECT_EQ(p.y, float(py(i)));
          EXPECT_EQ(p.z, float(pz(i)));
          EXPECT_EQ(c->scan.start_ns + p.offset_ns, l.time_ns(i)) << i;
        }
      }
    }
  }
}

TEST(PointCloud2, RingAndIntensityFields) {
  const Layout& o = layouts()[0];
  std::vector<std::vector<double>> v = {o.point(5)};
  auto c = liod::bag::decode_point_cloud2(Encoding::kRos1,
                                          make_cloud(Encoding::kRos1, kStamp, o.fields, v));
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->scan.points[0].ring, 5);
  EXPECT_EQ(c->scan.points[0].intensity, 50.0F);
  EXPECT_EQ(c->rule.field, "t");
  EXPECT_EQ(c->rule.unit, "ns");
  EXPECT_FALSE(c->rule.absolute);
}

TEST(PointCloud2, NoTimeFieldNamesTheFields) {
  std::vector<CloudField> f = {{"x", kF32}, {"y", kF32}, {"z", kF32}, {"intensity", kF32}};
  auto c = liod::bag::decode_point_cloud2(Encoding::kRos1,
                                          make_cloud(Encoding::kRos1, kStamp, f, {{1, 2, 3, 4}}));
  ASSERT_FALSE(c);
  EXPECT_NE(c.error().find("without a per-point time field"), std::string::npos) << c.error();
  EXPECT_NE(c.error().find("x (float32), y (float32), z (float32), intensity (float32)"),
            std::string::npos)
      << c.error();
}

TEST(PointCloud2, TimeFieldAndUnitOverride) {
  std::vector<CloudField> f = {{"x", kF32}, {"y", kF32}, {"z", kF32}, {"stamp_us", kF64}};
  const auto msg = make_cloud(Encoding::kCdr, kStamp, f, {{1, 2, 3, 0}, {1, 2, 3, 250.0}});
  liod::bag::CloudOptions o;
  o.time_field = "stamp_us";
  o.time_unit = liod::bag::TimeUnit::kMicroseconds;
  auto c = liod::bag::decode_point_cloud2(Encoding::kCdr, msg, o);
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->scan.start_ns, kStamp);
  EXPECT_EQ(c->scan.end_ns, kStamp + 250'000);
  o.time_field = "nope";
  auto bad = liod::bag::decode_point_cloud2(Encoding::kCdr, msg, o);
  ASSERT_FALSE(bad);
  EXPECT_NE(bad.error().find("no field 'nope'"), std::string::npos) << bad.error();
}

TEST(PointCloud2, NanPointsDroppedAndCounted) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<CloudField> f = {{"x", kF32}, {"y", kF32}, {"z", kF32}, {"t", kU32}};
  auto c = liod::bag::decode_point_cloud2(
      Encoding::kRos1,
      make_cloud(Encoding::kRos1, kStamp, f,
                 {{1, 2, 3, 0}, {nan, nan, nan, 10}, {1, nan, 3, 20}, {4, 5, 6, 30}}));
  ASSERT_TRUE(c) << c.error();
  EXPECT_EQ(c->nan_dropped, 2U);
  ASSERT_EQ(c->scan.points.size(), 2U);
  EXPECT_EQ(c->scan.end_ns - c->scan.start_ns, 30);
}

TEST(PointCloud2, TruncatedOrInconsistentIsAnErrorNotACrash) {
  const Layout& o = layouts()[1];
  std::vector<std::vector<double>> v;
  for (int i = 0; i < 20; ++i) v.push_back(o.point(i));
  for (Encoding e : {Encoding::kRos1, Encoding::kCdr}) {
    const auto msg = make_cloud(e, kStamp, o.fields, v);
    for (std::size_t n = 0; n < msg.size(); n += 7) {
      auto c = liod::bag::decode_point_cloud2(e, std::span(msg).first(n));
      EXPECT_FALSE(c) << n;
    }
    // Every byte flipped in turn: decoded or an error, never a read out of bounds.
    for (std::size_t i = 0; i < msg.size(); ++i) {
      auto b = msg;
      b[i] ^= 0xA5;
      (void)liod::bag::decode_point_cloud2(e, b);
    }
  }
}

std::vector<std::uint8_t> livox_msg(Encoding e, std::uint64_t timebase, int n) {
  liod::test_support::MsgWriter w(e);
  w.header(kStamp, "livox_frame").u64(timebase).u32(static_cast<std::uint32_t>(n)).u8(1);
  w.u8(0).u8(0).u8(0).u32(static_cast<std::uint32_t>(n));
  for (int i = 0; i < n; ++i) {
    w.u32(static_cast<std::uint32_t>(1000 * i))
        .f32(float(px(i)))
        .f32(float(py(i)))
        .f32(float(pz(i)));
    w.u8(static_cast<std::uint8_t>(i)).u8(0x10).u8(static_cast<std::uint8_t>(i % 4));
  }
  return w.bytes();
}

TEST(LivoxCustomMsg, PointsAndTimesBothEncodings) {
  const std::uint64_t base = 1'700'000'000'000'000'000;
  for (Encoding e : {Encoding::kRos1, Encoding::kCdr}) {
    auto c = liod::bag::decode_livox_custom(e, livox_msg(e, base, 30));
    ASSERT_TRUE(c) << c.error();
    ASSERT_EQ(c->scan.points.size(), 30U);
    EXPECT_EQ(c->scan.start_ns, static_cast<std::int64_t>(base));
    EXPECT_EQ(c->scan.end_ns, static_cast<std::int64_t>(base) + 29'000);
    EXPECT_EQ(c->scan.points[7].offset_ns, 7000U);
    EXPECT_EQ(c->scan.points[7].x, float(px(7)));
    EXPECT_EQ(c->scan.points[7].intensity, 7.0F);
    EXPECT_EQ(c->scan.points[7].ring, 3);
    const auto msg = livox_msg(e, base, 30);
    EXPECT_FALSE(liod::bag::decode_livox_custom(e, std::span(msg).first(msg.size() - 1)));
  }
}

std::vector<liod::ImuSample> imu_series(double scale, const Eigen::Vector3d& g) {
  std::vector<liod::ImuSample> s;
  for (int i = 0; i < 200; ++i) {
    const double gyro[3] = {0.01, -0.02, 0.003};
    const double a[3] = {g.x() * scale + 0.01 * std::sin(i), g.y() * scale, g.z() * scale};
    for (Encoding e : {Encoding::kRos1, Encoding::kCdr}) {
      auto d = liod::bag::decode_imu(
          e, liod::test_support::make_imu(e, kStamp + 5'000'000LL * i, gyro, a));
      EXPECT_TRUE(d);
      if (!d) continue;
      EXPECT_EQ(d->frame_id, "imu");
      EXPECT_EQ(d->sample.stamp_ns, kStamp + 5'000'000LL * i);
      EXPECT_EQ(d->sample.gyro_radps.y(), -0.02);
      EXPECT_EQ(d->sample.accel_mps2.z(), a[2]);
      if (e == Encoding::kCdr) s.push_back(d->sample);
    }
  }
  return s;
}

TEST(Imu, UnitsAndGravityDirection) {
  auto ms2 = liod::bag::check_imu_units(imu_series(1.0, {0, 0, 9.81}));
  ASSERT_TRUE(ms2) << ms2.error();
  EXPECT_EQ(ms2->accel_scale, 1.0);
  EXPECT_TRUE(ms2->z_up);
  auto g = liod::bag::check_imu_units(imu_series(1.0 / 9.80665, {0, 0, 9.80665}));
  ASSERT_TRUE(g) << g.error();
  EXPECT_DOUBLE_EQ(g->accel_scale, 9.80665);
  EXPECT_NE(g->summary.find("g units"), std::string::npos);
  auto down = liod::bag::check_imu_units(imu_series(1.0, {0, 0, -9.81}));
  ASSERT_TRUE(down);
  EXPECT_FALSE(down->z_up);
  auto nonsense = liod::bag::check_imu_units(imu_series(1.0, {0, 0, 100.0}));
  ASSERT_FALSE(nonsense);
  EXPECT_NE(nonsense.error().find("neither m/s^2"), std::string::npos) << nonsense.error();
  EXPECT_FALSE(liod::bag::check_imu_units({}));
}

TEST(Packets, LayoutsOfEveryPacketMessage) {
  const std::vector<std::uint8_t> p1(1206, 0x11), p2(1206, 0x22);
  for (Encoding e : {Encoding::kRos1, Encoding::kCdr}) {
    liod::test_support::MsgWriter v(e);  // velodyne_msgs/VelodyneScan: uint8[1206], no length
    v.header(kStamp, "velodyne").u32(2).stamp(kStamp + 1).raw(p1).stamp(kStamp + 2).raw(p2);
    auto pv = liod::bag::decode_packets(liod::bag::MessageKind::kVelodyneScan, e, v.bytes());
    ASSERT_TRUE(pv) << pv.error();
    ASSERT_EQ(pv->size(), 2U);
    EXPECT_EQ((*pv)[1].stamp_ns, kStamp + 2);
    EXPECT_EQ((*pv)[1].bytes.size(), 1206U);
    EXPECT_EQ((*pv)[1].bytes[0], 0x22);
    liod::test_support::MsgWriter h(e);  // pandar_msgs/PandarScan: uint8[] data, uint32 size
    h.header(kStamp, "pandar").u32(1).stamp(kStamp + 3).byte_array(p1).u32(1000);
    auto ph = liod::bag::decode_packets(liod::bag::MessageKind::kPandarScan, e, h.bytes());
    ASSERT_TRUE(ph) << ph.error();
    ASSERT_EQ(ph->size(), 1U);
    EXPECT_EQ((*ph)[0].bytes.size(), 1000U);
    liod::test_support::MsgWriter n(e);  // nebula_msgs/NebulaPackets: uint8[] data
    n.header(kStamp, "hesai")
        .u32(2)
        .stamp(kStamp + 4)
        .byte_array(p1)
        .stamp(kStamp + 5)
        .byte_array({1, 2, 3});
    auto pn = liod::bag::decode_packets(liod::bag::MessageKind::kNebulaPackets, e, n.bytes());
    ASSERT_TRUE(pn) << pn.error();
    ASSERT_EQ(pn->size(), 2U);
    EXPECT_EQ((*pn)[1].bytes.size(), 3U);
    EXPECT_EQ((*pn)[1].stamp_ns, kStamp + 5);
    EXPECT_FALSE(liod::bag::decode_packets(liod::bag::MessageKind::kNebulaPackets, e,
                                           std::span(n.bytes()).first(n.bytes().size() - 1)));
  }
  EXPECT_EQ(liod::bag::message_kind("ouster_sensor_msgs/msg/PacketMsg"),
            liod::bag::MessageKind::kOusterPacket);
  EXPECT_EQ(liod::bag::message_kind("sensor_msgs/msg/PointCloud2"),
            liod::bag::MessageKind::kPointCloud2);
  EXPECT_EQ(liod::bag::message_kind("livox_ros_driver2/msg/CustomMsg"),
            liod::bag::MessageKind::kLivoxCustom);
}

}  // namespace
