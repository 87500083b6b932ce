#include "liod-sim/ros_bag.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "liod/bag/message_writer.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"

namespace liod::tools {
namespace {

constexpr const char* kRule =
    "================================================================================\n";

const std::string kHeaderSchema = std::string(kRule) +
                                  "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\n"
                                  "string frame_id\n" +
                                  kRule +
                                  "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

const std::string kPointCloud2Schema =
    "std_msgs/Header header\nuint32 height\nuint32 width\nPointField[] fields\n"
    "bool is_bigendian\nuint32 point_step\nuint32 row_step\nuint8[] data\nbool is_dense\n" +
    kHeaderSchema + kRule +
    "MSG: sensor_msgs/PointField\nuint8 INT8=1\nuint8 UINT8=2\nuint8 INT16=3\nuint8 UINT16=4\n"
    "uint8 INT32=5\nuint8 UINT32=6\nuint8 FLOAT32=7\nuint8 FLOAT64=8\nstring name\n"
    "uint32 offset\nuint8 datatype\nuint32 count\n";

const std::string kImuSchema =
    "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
    "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
    "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
    "float64[9] linear_acceleration_covariance\n" +
    kHeaderSchema + kRule +
    "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n" + kRule +
    "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n";

// ouster-ros's point (ouster_ros::Point, 48 bytes with its padding).
struct Field {
  const char* name;
  std::uint32_t offset;
  std::uint8_t datatype;  // sensor_msgs/PointField: UINT16 4, UINT32 6, FLOAT32 7
};
constexpr Field kFields[] = {{"x", 0, 7},          {"y", 4, 7},        {"z", 8, 7},
                             {"intensity", 16, 7}, {"t", 20, 6},       {"reflectivity", 24, 4},
                             {"ring", 26, 4},      {"ambient", 28, 4}, {"range", 32, 6}};
constexpr std::uint32_t kPointStep = 48;

template <typename T>
void put(std::vector<std::uint8_t>& d, std::size_t at, T v) {
  std::memcpy(d.data() + at, &v, sizeof(T));
}

std::vector<std::uint8_t> cloud_message(const LidarScan& scan) {
  bag::MessageWriter w(bag::Encoding::kCdr);
  w.header({0, scan.start_ns, "os_lidar"});
  const std::size_t n = scan.points.size();
  w.u32(1);                              // height: one row
  w.u32(static_cast<std::uint32_t>(n));  // width
  w.length(std::size(kFields));
  for (const Field& f : kFields) {
    w.string(f.name);
    w.u32(f.offset);
    w.u8(f.datatype);
    w.u32(1);
  }
  w.boolean(false);  // is_bigendian
  w.u32(kPointStep);
  w.u32(static_cast<std::uint32_t>(n * kPointStep));
  std::vector<std::uint8_t> data(n * kPointStep, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const LidarPoint& p = scan.points[i];
    const std::size_t at = i * kPointStep;
    put(data, at + 0, p.x);
    put(data, at + 4, p.y);
    put(data, at + 8, p.z);
    put(data, at + 16, p.intensity);
    put(data, at + 20, p.offset_ns);
    put(data, at + 24,
        static_cast<std::uint16_t>(std::clamp(std::lround(p.intensity), 0L, 65535L)));
    put(data, at + 26, p.ring);
    put(data, at + 28, std::uint16_t{0});
    const double r = std::sqrt(double{p.x} * p.x + double{p.y} * p.y + double{p.z} * p.z);
    put(data, at + 32, static_cast<std::uint32_t>(std::lround(r * 1000.0)));
  }
  w.byte_array(data);
  w.boolean(false);  // is_dense: ouster-ros's clouds may hold zero points
  return w.take();
}

std::vector<std::uint8_t> imu_message(const ImuSample& s, const RosBagOptions& o) {
  bag::MessageWriter w(bag::Encoding::kCdr);
  w.header({0, s.stamp_ns, "os_imu"});
  for (const double q : {0.0, 0.0, 0.0, 1.0}) w.f64(q);
  auto covariance = [&](double diag) {
    for (int k = 0; k < 9; ++k) w.f64(k % 4 == 0 ? diag : 0.0);
  };
  covariance(-1.0);  // REP-145: no orientation (the other diagonal terms are then 0)
  for (int k = 0; k < 3; ++k) w.f64(s.gyro_radps[k]);
  covariance(o.gyro_variance);
  for (int k = 0; k < 3; ++k) w.f64(s.accel_mps2[k]);
  covariance(o.accel_variance);
  return w.take();
}

}  // namespace

std::expected<RosBagSummary, std::string> write_ros_bag(const std::filesystem::path& recording,
                                                        const RosBagOptions& options) {
  auto index = dataset::read_scan_index(recording);
  if (!index) return std::unexpected(index.error());
  auto imu = dataset::read_imu_csv(recording / "imu.csv");
  if (!imu) return std::unexpected(imu.error());
  bag::BagWriterOptions wo;
  const bool mcap = options.path.extension() == ".mcap";
  wo.storage = mcap ? bag::BagStorage::kMcap : bag::BagStorage::kSqlite3;
  wo.compression = options.compression;
  auto writer = bag::BagWriter::create(options.path, wo);
  if (!writer) return std::unexpected(writer.error());
  bag::BagWriter& w = **writer;
  auto points = w.add_topic("/ouster/points", "sensor_msgs/msg/PointCloud2", bag::Encoding::kCdr,
                            kPointCloud2Schema);
  if (!points) return std::unexpected(points.error());
  auto imu_topic =
      w.add_topic("/ouster/imu", "sensor_msgs/msg/Imu", bag::Encoding::kCdr, kImuSchema);
  if (!imu_topic) return std::unexpected(imu_topic.error());
  RosBagSummary out;
  out.storage = mcap ? "mcap" : "sqlite3";
  // Log time: when the datum is complete (the sweep's end, the IMU sample's time); the two
  // streams merged in that order.
  std::size_t k = 0;
  std::size_t j = 0;
  while (k < index->size() || j < imu->size()) {
    const bool cloud_next =
        k < index->size() && (j >= imu->size() || (*index)[k].end_ns <= (*imu)[j].stamp_ns);
    std::expected<void, std::string> r;
    if (cloud_next) {
      auto scan = dataset::read_scan(recording, (*index)[k]);
      if (!scan) return std::unexpected(scan.error());
      r = w.write(*points, (*index)[k].end_ns, cloud_message(*scan));
      ++k;
      ++out.clouds;
    } else {
      r = w.write(*imu_topic, (*imu)[j].stamp_ns, imu_message((*imu)[j], options));
      ++j;
      ++out.imu;
    }
    if (!r) return std::unexpected(r.error());
  }
  if (auto r = w.close(); !r) return std::unexpected(r.error());
  return out;
}

}  // namespace liod::tools
