// liod-sim's wire formats (--wire ouster / velodyne / livox / hesai) and external IMU logs
// (--imu-log candump,xbus) decode, through liod's own drivers, back to the points and IMU samples
// of the simulator's direct output, within each format's resolution; liod-replay on the Hesai pcap
// with the candump IMU log reaches the accuracy of the simulator's directory.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"
#include "integration/sim_recordings.hpp"
#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/drivers/can/candump.hpp"
#include "liod/drivers/can/imu_assembler.hpp"
#include "liod/drivers/can/j1939.hpp"
#include "liod/drivers/hesai/hesai.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/livox/livox.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/imu.hpp"
#include "liod/drivers/ouster/metadata.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"
#include "liod/drivers/velodyne/velodyne.hpp"
#include "liod/drivers/xsens/mtdata2.hpp"
#include "liod/drivers/xsens/sample_stream.hpp"
#include "liod/drivers/xsens/xbus.hpp"
#include "liod/sim/lidar_model.hpp"
#include "liod/simwire/velodyne_wire.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::slurp;

class SimWireOuster : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_sim_wire_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    const std::string log = dir_.string() + ".log";
    const std::string cmd = std::string(LIOD_SIM_BIN) + " --out " + dir_.string() +
                            " --scene street --duration 1.5 --rest 0.5 --seed 9 --wire ouster"
                            " --extrinsic 0.01,-0.02,0.05,1,2,3 --quiet > " +
                            log + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(log);
    fs::remove(log);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path SimWireOuster::dir_;

TEST_F(SimWireOuster, MetadataDescribesTheSimulatedUnit) {
  auto meta = liod::drivers::ouster::load_metadata((dir_ / "ouster_metadata.json").string());
  ASSERT_TRUE(meta) << meta.error();
  EXPECT_EQ(meta->pixels_per_column, 64);
  EXPECT_EQ(meta->columns_per_frame, 1024);
  EXPECT_EQ(meta->udp_profile_lidar, "RNG19_RFL8_SIG16_NIR16");
  EXPECT_EQ(meta->udp_port_lidar, 7502);
  EXPECT_EQ(meta->udp_port_imu, 7503);
  EXPECT_GE(meta->firmware_major, 3);  // so the packets carry (and are checked by) a CRC-64
  // imu_to_sensor = T_imu_lidar^-1, with T_imu_lidar from --extrinsic.
  const Eigen::Matrix4d T_sensor_imu = meta->imu_to_sensor_transform;
  Eigen::Matrix4d T_imu_sensor = T_sensor_imu.inverse();
  EXPECT_NEAR(T_imu_sensor(0, 3), 10.0, 1e-9);
  EXPECT_NEAR(T_imu_sensor(1, 3), -20.0, 1e-9);
  EXPECT_NEAR(T_imu_sensor(2, 3), 50.0, 1e-9);
}

TEST_F(SimWireOuster, LidarPacketsDecodeToTheSimulatedPoints) {
  auto meta = liod::drivers::ouster::load_metadata((dir_ / "ouster_metadata.json").string());
  ASSERT_TRUE(meta) << meta.error();
  auto assembler = liod::drivers::ouster::FrameAssembler::create(*meta);
  ASSERT_TRUE(assembler) << assembler.error();
  liod::drivers::io::PcapFilter filter;
  filter.destination_ports = {7502};
  auto reader = liod::drivers::io::PcapReader::open((dir_ / "ouster.pcap").string(), filter);
  ASSERT_TRUE(reader) << reader.error();
  auto index = liod::dataset::read_scan_index(dir_);
  ASSERT_TRUE(index) << index.error();

  liod::drivers::io::UdpDatagram d;
  liod::drivers::ouster::Sweep sweep;
  std::size_t sweeps = 0;
  double max_err_m = 0.0;
  auto compare = [&](const liod::drivers::ouster::Sweep& s) {
    ASSERT_LT(sweeps, index->size());
    auto scan = liod::dataset::read_scan(dir_, (*index)[sweeps]);
    ASSERT_TRUE(scan) << scan.error();
    EXPECT_TRUE(s.complete);
    EXPECT_EQ(s.frame_id, sweeps);
    EXPECT_EQ(s.start_ns, scan->start_ns);
    ASSERT_EQ(s.points.size(), scan->points.size()) << "sweep " << sweeps;
    for (std::size_t i = 0; i < s.points.size(); ++i) {
      const liod::LidarPoint& a = s.points[i];
      const liod::LidarPoint& b = scan->points[i];
      max_err_m = std::max({max_err_m, std::abs(double(a.x) - b.x), std::abs(double(a.y) - b.y),
                            std::abs(double(a.z) - b.z)});
      ASSERT_EQ(a.ring, b.ring) << "sweep " << sweeps << " point " << i;
      ASSERT_EQ(a.offset_ns, b.offset_ns) << "sweep " << sweeps << " point " << i;
      ASSERT_EQ(a.intensity, b.intensity) << "sweep " << sweeps << " point " << i;
    }
    ++sweeps;
  };
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    if (assembler->add_packet(d.payload, sweep)) compare(sweep);
  }
  if (assembler->flush(sweep)) compare(sweep);
  EXPECT_EQ(sweeps, index->size());
  EXPECT_LT(max_err_m, 1e-4);  // float rounding only: ranges are whole millimetres on both sides
  EXPECT_EQ(assembler->stats().bad_packets, 0U);
  EXPECT_EQ(assembler->stats().lost_columns, 0U);
  EXPECT_GT(reader->counters().datagrams_reassembled, 0U);  // 12.5 kB packets over MTU 1500
}

TEST_F(SimWireOuster, ImuPacketsCarryTheSimulatedSamples) {
  auto imu = liod::dataset::read_imu_csv(dir_ / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  liod::drivers::io::PcapFilter filter;
  filter.destination_ports = {7503};
  auto reader = liod::drivers::io::PcapReader::open((dir_ / "ouster.pcap").string(), filter);
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::io::UdpDatagram d;
  std::size_t n = 0;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    liod::ImuSample s;
    ASSERT_EQ(liod::drivers::ouster::decode_legacy_imu(d.payload, s),
              liod::drivers::ouster::ImuStatus::kOk);
    ASSERT_LT(n, imu->size());
    const liod::ImuSample& e = (*imu)[n];
    EXPECT_EQ(s.stamp_ns, e.stamp_ns);
    EXPECT_LT((s.accel_mps2 - e.accel_mps2).norm(), 1e-5);
    EXPECT_LT((s.gyro_radps - e.gyro_radps).norm(), 1e-6);
    ++n;
  }
  EXPECT_EQ(n, imu->size());
}

}  // namespace

namespace {

namespace sensor = liod::drivers::sensor;

constexpr double kDeg = std::numbers::pi / 180.0;

/// Recordings written once per test program (liod-sim runs of 1.5 s after 0.5 s at rest), removed
/// at exit.
using Recordings = liod::test_support::SimRecordings;
const auto* const kRecordings = ::testing::AddGlobalTestEnvironment(
    new Recordings("liod_sim_wire_", "--scene street --duration 1.5 --rest 0.5 --seed 11"));
using liod::test_support::Collector;
using liod::test_support::flatten;
using liod::test_support::simulated_scans;
using liod::test_support::StampedPoint;

/// Decodes `pcap` through the sensor factory, as liod-replay does.
void decode_recording(const fs::path& pcap, const sensor::SensorSpec& spec, Collector& out,
                      std::vector<liod::drivers::sensor::Counter>* stats = nullptr) {
  auto stream = sensor::make_lidar_stream(spec);
  ASSERT_TRUE(stream) << stream.error();
  liod::drivers::io::PcapFilter filter;
  filter.destination_ports = (*stream)->ports().all();
  auto reader = liod::drivers::io::PcapReader::open(pcap.string(), filter);
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::io::UdpDatagram d;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    const sensor::PushResult r = (*stream)->push(d, out);
    ASSERT_NE(r, sensor::PushResult::kMalformed);
    ASSERT_NE(r, sensor::PushResult::kDropped);
  }
  (*stream)->flush(out);
  EXPECT_EQ((*stream)->counters().malformed, 0U);
  EXPECT_EQ((*stream)->counters().dropped, 0U);
  if (stats != nullptr) *stats = (*stream)->stats();
}

std::uint64_t counter(const std::vector<sensor::Counter>& stats, const std::string& name) {
  for (const auto& c : stats) {
    if (c.name == name) return c.value;
  }
  ADD_FAILURE() << "no counter " << name;
  return 0;
}

double norm3(const liod::LidarPoint& p) {
  return std::sqrt(double(p.x) * p.x + double(p.y) * p.y + double(p.z) * p.z);
}

// ---------------------------------------------------------------------------------------------
// Velodyne

struct VelodyneCase {
  const char* model;
  double distance_unit_m;  ///< the model's data-packet distance unit
};

class SimWireVelodyne : public ::testing::TestWithParam<VelodyneCase> {
 protected:
  const fs::path& dir() const {
    const std::string model = GetParam().model;
    const std::string extra =
        model == "VLP-16" ? " --imu-log candump,xbus --clock-offset 0.002" : "";
    return Recordings::get(model, "--lidar " + model + " --wire velodyne" + extra);
  }
};

TEST_P(SimWireVelodyne, DataPacketsDecodeToTheSimulatedPoints) {
  const VelodyneCase c = GetParam();
  ASSERT_TRUE(fs::exists(dir() / "velodyne.pcap"));
  // The simulated units match the decoder's built-in tables, so no calibration file is needed.
  EXPECT_FALSE(fs::exists(dir() / "velodyne_calibration.yaml"));
  Collector got;
  std::vector<sensor::Counter> stats;
  sensor::SensorSpec spec;
  spec.model = c.model;
  decode_recording(dir() / "velodyne.pcap", spec, got, &stats);
  if (HasFatalFailure()) return;
  const std::vector<liod::LidarScan> sim = simulated_scans(dir());
  ASSERT_FALSE(sim.empty());
  EXPECT_EQ(got.sweeps.size(), sim.size());
  EXPECT_EQ(counter(stats, "velodyne.lost"), 0U);

  // Sweeps are cut at the block azimuth: a VLP-16 block (two firing sequences) or one rounded to
  // 0.00 deg may fall on the other side of the simulator's cut, so per-sweep counts agree within
  // one block of returns.
  for (std::size_t k = 0; k < std::min(got.sweeps.size(), sim.size()); ++k) {
    const auto a = static_cast<long>(got.sweeps[k].points.size());
    const auto b = static_cast<long>(sim[k].points.size());
    EXPECT_LE(std::abs(a - b), liod::drivers::velodyne::kSlotsPerBlock) << "sweep " << k;
  }
  const std::vector<StampedPoint> d = flatten(got.sweeps);
  const std::vector<StampedPoint> e = flatten(sim);
  ASSERT_EQ(d.size(), e.size());
  double max_range_err = 0.0;
  double max_azimuth_err_rad = 0.0;
  double max_xyz_err = 0.0;
  double max_xyz_err_near = 0.0;  // within 5 m
  liod::StampNs max_stamp_err = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const liod::LidarPoint& a = d[i].p;
    const liod::LidarPoint& b = e[i].p;
    ASSERT_EQ(a.ring, b.ring) << "point " << i;
    ASSERT_EQ(a.intensity, b.intensity) << "point " << i;
    max_stamp_err = std::max(max_stamp_err, std::abs(d[i].stamp_ns - e[i].stamp_ns));
    const double ra = norm3(a);
    const double rb = norm3(b);
    max_range_err = std::max(max_range_err, std::abs(ra - rb));
    const double az =
        std::remainder(std::atan2(double(a.y), double(a.x)) - std::atan2(double(b.y), double(b.x)),
                       2.0 * std::numbers::pi);
    const double horizontal = std::hypot(double(b.x), double(b.y));
    if (horizontal > 0.5) max_azimuth_err_rad = std::max(max_azimuth_err_rad, std::abs(az));
    const double err = std::sqrt(std::pow(double(a.x) - b.x, 2) + std::pow(double(a.y) - b.y, 2) +
                                 std::pow(double(a.z) - b.z, 2));
    max_xyz_err = std::max(max_xyz_err, err);
    if (rb < 5.0) max_xyz_err_near = std::max(max_xyz_err_near, err);
    // Range quantisation plus the 0.01 deg azimuth unit (block azimuths rounded, interpolated by
    // firing time, the result rounded again: at most 0.018 deg).
    ASSERT_LE(err, c.distance_unit_m / 2 + 1e-4 + rb * 0.02 * kDeg) << "point " << i;
  }
  RecordProperty("points", std::to_string(d.size()));
  RecordProperty("max_range_err_m", std::to_string(max_range_err));
  RecordProperty("max_azimuth_err_deg", std::to_string(max_azimuth_err_rad / kDeg));
  RecordProperty("max_xyz_err_m", std::to_string(max_xyz_err));
  std::printf(
      "%s: %zu points, max |range| err %.2e m, max azimuth err %.4f deg, max xyz err "
      "%.2e m (%.2e m within 5 m), max stamp err %lld ns\n",
      c.model, d.size(), max_range_err, max_azimuth_err_rad / kDeg, max_xyz_err, max_xyz_err_near,
      static_cast<long long>(max_stamp_err));
  EXPECT_LE(max_range_err, c.distance_unit_m / 2 + 1e-4);
  EXPECT_LE(max_azimuth_err_rad, 0.02 * kDeg);
  EXPECT_LE(max_xyz_err_near, c.distance_unit_m / 2 + 1e-4 + 5.0 * 0.02 * kDeg);
  EXPECT_LE(max_stamp_err, 500);  // the packet stamp is in whole microseconds
}

TEST_P(SimWireVelodyne, PositionPacketsCarryPpsLockAndGprmc) {
  liod::drivers::io::PcapFilter filter;
  filter.destination_ports = {liod::simwire::VelodyneWireWriter::kPositionPort};
  auto reader = liod::drivers::io::PcapReader::open((dir() / "velodyne.pcap").string(), filter);
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::io::UdpDatagram d;
  liod::drivers::velodyne::PositionPacket pos;
  std::size_t n = 0;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    ASSERT_EQ(liod::drivers::velodyne::parse_position_packet(d.payload, pos),
              liod::drivers::velodyne::PositionStatus::kOk);
    EXPECT_EQ(pos.pps, liod::drivers::velodyne::PpsStatus::kLocked);
    EXPECT_TRUE(pos.is_gprmc) << pos.nmea;
    EXPECT_TRUE(pos.checksum_ok) << pos.nmea;
    auto utc = liod::drivers::velodyne::gprmc_time_ns(pos.nmea);
    ASSERT_TRUE(utc) << utc.error();
    // The packet's own stamp (hour from the capture time) lies in the GPRMC's second.
    const liod::StampNs t = liod::drivers::velodyne::resolve_hour(pos.us_past_hour, d.capture_ns);
    EXPECT_LE(*utc, t);
    EXPECT_LT(t - *utc, liod::kNsPerSecond);
    EXPECT_LT(d.capture_ns - t, liod::kNsPerSecond / 100);
    ++n;
  }
  EXPECT_GT(n, 0U);
  std::ifstream f(dir() / "sim.json");
  std::stringstream ss;
  ss << f.rdbuf();
  EXPECT_NE(ss.str().find("\"position_packets\": " + std::to_string(n)), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(Models, SimWireVelodyne,
                         ::testing::Values(VelodyneCase{"VLP-16", 0.002},
                                           VelodyneCase{"VLP-32C", 0.004},
                                           VelodyneCase{"HDL-32E", 0.002}),
                         [](const auto& test_info) {
                           std::string n = test_info.param.model;
                           n.erase(std::remove(n.begin(), n.end(), '-'), n.end());
                           return n;
                         });

TEST(SimWireVelodyneCalibration, AnOwnUnitGetsAFileTheDecoderReadsBack) {
  liod::sim::LidarModel m;
  std::string error;
  ASSERT_TRUE(liod::sim::make_lidar_model("VLP-16", "", m, error)) << error;
  const auto model = liod::simwire::velodyne_model_for(m);
  ASSERT_TRUE(model) << model.error();
  const auto builtin = liod::drivers::velodyne::default_calibration(*model);
  EXPECT_FALSE(liod::simwire::calibration_differs(
      liod::simwire::velodyne_calibration_for(m, *model), builtin));
  // A unit whose beams deviate from the data sheet: the file describes it exactly.
  m.beams[3].elevation_rad += 0.1 * kDeg;
  m.beams[7].azimuth_offset_rad = -0.25 * kDeg;
  const auto own = liod::simwire::velodyne_calibration_for(m, *model);
  ASSERT_TRUE(liod::simwire::calibration_differs(own, builtin));
  auto parsed = liod::drivers::velodyne::parse_calibration_yaml(
      liod::simwire::velodyne_calibration_yaml(own), "generated");
  ASSERT_TRUE(parsed) << parsed.error();
  EXPECT_FALSE(liod::simwire::calibration_differs(*parsed, own));
  EXPECT_DOUBLE_EQ(parsed->distance_resolution_m, 0.002);
  for (std::size_t i = 0; i < own.lasers.size(); ++i) {
    EXPECT_EQ(parsed->lasers[i].ring, m.ring_of_beam[i]) << "laser " << i;
  }
}

// ---------------------------------------------------------------------------------------------
// Livox

class SimWireLivox : public ::testing::Test {
 protected:
  static const fs::path& dir() {
    return Recordings::get("Mid-360", "--lidar Mid-360 --wire livox");
  }
};

TEST_F(SimWireLivox, PointPacketsDecodeToTheSimulatedPoints) {
  Collector got;
  std::vector<sensor::Counter> stats;
  sensor::SensorSpec spec;
  spec.model = "Mid-360";
  decode_recording(dir() / "livox.pcap", spec, got, &stats);
  if (HasFatalFailure()) return;
  EXPECT_EQ(counter(stats, "livox.lost"), 0U);
  EXPECT_EQ(counter(stats, "livox.bad_crc"), 0U);
  const std::vector<liod::LidarScan> sim = simulated_scans(dir());
  ASSERT_FALSE(sim.empty());
  // The last packet is padded with no-return records; those past the last simulated sweep can
  // open one more window, emitted empty and partial at the end of the stream.
  if (got.sweeps.size() == sim.size() + 1) {
    EXPECT_TRUE(got.sweeps.back().points.empty());
    EXPECT_FALSE(got.complete.back());
    got.sweeps.pop_back();
  }
  ASSERT_EQ(got.sweeps.size(), sim.size());
  double max_err = 0.0;
  std::size_t points = 0;
  for (std::size_t k = 0; k < sim.size(); ++k) {
    const liod::LidarScan& a = got.sweeps[k];
    const liod::LidarScan& b = sim[k];
    EXPECT_EQ(a.start_ns, b.start_ns) << "sweep " << k;
    ASSERT_EQ(a.points.size(), b.points.size()) << "sweep " << k;
    for (std::size_t i = 0; i < a.points.size(); ++i) {
      const liod::LidarPoint& p = a.points[i];
      const liod::LidarPoint& q = b.points[i];
      ASSERT_EQ(p.offset_ns, q.offset_ns) << "sweep " << k << " point " << i;
      ASSERT_EQ(p.ring, q.ring) << "sweep " << k << " point " << i;
      ASSERT_EQ(p.intensity, q.intensity) << "sweep " << k << " point " << i;
      max_err = std::max({max_err, std::abs(double(p.x) - q.x), std::abs(double(p.y) - q.y),
                          std::abs(double(p.z) - q.z)});
    }
    points += a.points.size();
  }
  std::printf("Mid-360: %zu sweeps, %zu points, max |xyz| err %.2e m\n", sim.size(), points,
              max_err);
  EXPECT_LE(max_err, 0.5e-3 + 1e-5);  // coordinates in whole millimetres
}

TEST_F(SimWireLivox, ImuPacketsCarryTheSimulatedSamples) {
  Collector got;
  sensor::SensorSpec spec;
  spec.model = "Mid-360";
  decode_recording(dir() / "livox.pcap", spec, got);
  if (HasFatalFailure()) return;
  auto imu = liod::dataset::read_imu_csv(dir() / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  ASSERT_EQ(got.imu.size(), imu->size());
  for (std::size_t i = 0; i < imu->size(); ++i) {
    ASSERT_EQ(got.imu[i].stamp_ns, (*imu)[i].stamp_ns) << "sample " << i;
    // float32 on the wire, accelerations in g.
    ASSERT_LT((got.imu[i].gyro_radps - (*imu)[i].gyro_radps).norm(), 1e-6) << "sample " << i;
    ASSERT_LT((got.imu[i].accel_mps2 - (*imu)[i].accel_mps2).norm(), 1e-5) << "sample " << i;
  }
}

// ---------------------------------------------------------------------------------------------
// External IMU logs (written with the VLP-16 recording, IMU clock 2 ms ahead of the LiDAR's)

constexpr liod::StampNs kClockOffsetNs = 2'000'000;
constexpr liod::StampNs kCandumpLatencyNs = 500'000;
constexpr liod::StampNs kXbusLatencyNs = 1'000'000;

class SimImuLogs : public ::testing::Test {
 protected:
  static const fs::path& dir() {
    return Recordings::get("VLP-16",
                           "--lidar VLP-16 --wire velodyne --imu-log candump,xbus --clock-offset "
                           "0.002");
  }
};

TEST_F(SimImuLogs, CandumpDecodesToTheSimulatedSamples) {
  auto imu = liod::dataset::read_imu_csv(dir() / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  auto reader = liod::drivers::can::CandumpReader::open((dir() / "imu.candump").string());
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::can::CanImuAssemblerConfig config;
  config.protocol = liod::drivers::can::CanImuProtocol::kJ1939;
  config.j1939_source_address = 0x80;
  liod::drivers::can::CanImuAssembler assembler(config);
  liod::drivers::can::CandumpRecord rec;
  std::vector<liod::drivers::can::CanImuSample> got;
  while (true) {
    auto r = reader->next(rec);
    ASSERT_TRUE(r) << r.error();
    if (!*r) break;
    EXPECT_EQ(rec.interface, "can0");
    if (auto s = assembler.push(rec.frame)) got.push_back(*s);
  }
  assembler.flush();
  EXPECT_EQ(assembler.counters().ignored, 0U);
  EXPECT_EQ(assembler.counters().unpaired_rate + assembler.counters().unpaired_accel, 0U);
  ASSERT_EQ(got.size(), imu->size());
  const double rate_step_radps = liod::drivers::can::kAriScaleDps * kDeg;
  const double accel_step_mps2 = liod::drivers::can::kAccsScaleMps2;
  double max_gyro = 0.0;
  double max_accel = 0.0;
  for (std::size_t i = 0; i < got.size(); ++i) {
    const liod::ImuSample& e = (*imu)[i];
    EXPECT_EQ(got[i].source_address, 0x80);
    // Receive time on the LiDAR clock (candump keeps microseconds).
    const liod::StampNs expected = e.stamp_ns - kClockOffsetNs + kCandumpLatencyNs;
    ASSERT_LE(std::abs(got[i].imu.stamp_ns - expected), 1000) << "sample " << i;
    max_gyro = std::max(max_gyro, (got[i].imu.gyro_radps - e.gyro_radps).cwiseAbs().maxCoeff());
    max_accel = std::max(max_accel, (got[i].imu.accel_mps2 - e.accel_mps2).cwiseAbs().maxCoeff());
  }
  std::printf(
      "candump: %zu samples, max gyro err %.2e rad/s (step %.2e), max accel err %.2e "
      "m/s^2 (step %.2e)\n",
      got.size(), max_gyro, rate_step_radps, max_accel, accel_step_mps2);
  EXPECT_LE(max_gyro, rate_step_radps / 2 + 1e-9);
  EXPECT_LE(max_accel, accel_step_mps2 / 2 + 1e-9);
}

TEST_F(SimImuLogs, XbusLogDecodesToTheSimulatedSamples) {
  auto imu = liod::dataset::read_imu_csv(dir() / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  const std::string bytes = slurp(dir() / "imu.xbus");
  ASSERT_FALSE(bytes.empty());
  // Receive times: message,packet_counter,sample_time_fine,host_receive_ns.
  std::vector<std::array<long long, 4>> times;
  {
    std::ifstream f(dir() / "imu_xbus_times.csv");
    std::string line;
    ASSERT_TRUE(std::getline(f, line));
    EXPECT_EQ(line, "message,packet_counter,sample_time_fine,host_receive_ns");
    while (std::getline(f, line)) {
      std::array<long long, 4> row{};
      ASSERT_EQ(
          std::sscanf(line.c_str(), "%lld,%lld,%lld,%lld", &row[0], &row[1], &row[2], &row[3]), 4)
          << line;
      times.push_back(row);
    }
  }
  liod::drivers::xsens::XbusParser parser;
  liod::drivers::xsens::SampleStreamOptions options;
  options.nominal_rate_hz = 200.0;
  liod::drivers::xsens::SampleStream stream(options);
  liod::drivers::xsens::MtData2 packet;
  liod::drivers::xsens::XsensImuSample sample;
  std::vector<liod::drivers::xsens::XsensImuSample> got;
  std::vector<std::uint32_t> fine;
  parser.parse(
      liod::drivers::Bytes(reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()),
      [&](const liod::drivers::xsens::Frame& frame) {
        ASSERT_EQ(frame.message_id,
                  static_cast<std::uint8_t>(liod::drivers::xsens::MessageId::kMtData2));
        ASSERT_EQ(liod::drivers::xsens::decode_mtdata2(frame.payload, packet),
                  liod::drivers::xsens::MtData2Status::kOk);
        const std::size_t i = got.size();
        const liod::StampNs host = i < times.size() ? times[i][3] : 0;
        ASSERT_EQ(stream.push(packet, host, sample),
                  liod::drivers::xsens::SampleVerdict::kAccepted);
        fine.push_back(*packet.sample_time_fine);
        got.push_back(sample);
      });
  EXPECT_EQ(parser.counters().garbage_bytes, 0U);
  EXPECT_EQ(parser.counters().bad_checksums, 0U);
  ASSERT_EQ(got.size(), imu->size());
  ASSERT_EQ(times.size(), imu->size());
  EXPECT_EQ(stream.counters().lost_packets, 0U);
  const liod::StampNs start_ns = (*imu)[0].stamp_ns - kClockOffsetNs;  // rest starts at start_ns
  for (std::size_t i = 0; i < got.size(); ++i) {
    const liod::ImuSample& e = (*imu)[i];
    EXPECT_EQ(times[i][0], static_cast<long long>(i));
    EXPECT_EQ(times[i][1], static_cast<long long>(got[i].packet_counter));
    EXPECT_EQ(times[i][2], static_cast<long long>(fine[i]));
    // Device clock: 60 s of uptime at the recording's start, 100 us ticks.
    const liod::StampNs device_ns = e.stamp_ns - start_ns + 60 * liod::kNsPerSecond;
    ASSERT_EQ(fine[i], static_cast<std::uint32_t>(device_ns / 100'000)) << "sample " << i;
    // Host receive time on the LiDAR clock.
    ASSERT_EQ(times[i][3], e.stamp_ns - kClockOffsetNs + kXbusLatencyNs) << "sample " << i;
    ASSERT_LT((got[i].imu.gyro_radps - e.gyro_radps).norm(), 1e-6) << "sample " << i;
    ASSERT_LT((got[i].imu.accel_mps2 - e.accel_mps2).norm(), 1e-5) << "sample " << i;
    if (i > 0) {
      ASSERT_EQ(got[i].device_ticks - got[i - 1].device_ticks, 50) << "sample " << i;
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Hesai PandarXT32 (no IMU of its own: the recording also has the candump log of the IMU)

#ifdef LIOD_HAVE_HESAI

namespace {

namespace hs = liod::drivers::hesai;

constexpr double kXt32DistanceUnitM = 0.004;  // the XT32's dis_unit (drivers/FORMATS.md §4)
constexpr double kAzimuthUnitDeg = 0.01;      // block azimuth unit (drivers/FORMATS.md §4)
constexpr std::uint16_t kHesaiDataPort = 2368;

std::string replay_bin() {
  return LIOD_REPLAY_BIN;
}
std::string decode_bin() {
  return LIOD_DECODE_BIN;
}
std::string eval_bin() {
  return LIOD_EVAL_BIN;
}

/// A 4 s street drive after 1 s at rest, XT32 at 600 rpm, with the IMU as a candump log.
class SimWireHesai : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("liod_sim_wire_xt32_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    const std::string log = dir_.string() + ".log";
    const std::string cmd = std::string(LIOD_SIM_BIN) + " --out " + dir_.string() +
                            " --scene street --motion drive --duration 4 --rest 1 --seed 12"
                            " --lidar PandarXT32 --wire hesai --imu-log candump --quiet > " +
                            log + " 2>&1";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << slurp(log);
    fs::remove(log);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static sensor::SensorSpec spec() {
    sensor::SensorSpec s;
    s.model = "PandarXT32";
    s.calibration_path = (dir_ / "hesai_angle_correction.csv").string();
    s.firetime_path = (dir_ / "hesai_firetime_correction.csv").string();
    return s;
  }
  static fs::path dir_;
};
fs::path SimWireHesai::dir_;

TEST_F(SimWireHesai, CorrectionFilesDescribeTheNominalXt32) {
  auto angles = hs::load_angle_csv((dir_ / "hesai_angle_correction.csv").string());
  ASSERT_TRUE(angles) << angles.error();
  auto firetimes = hs::load_firetime_csv((dir_ / "hesai_firetime_correction.csv").string());
  ASSERT_TRUE(firetimes) << firetimes.error();
  ASSERT_EQ(angles->elevation_deg.size(), 32U);
  ASSERT_EQ(firetimes->firetime_us.size(), 32U);
  for (std::size_t c = 0; c < 32; ++c) {
    // Channel 1 at +15 deg down to channel 32 at -16 deg, no azimuth offsets; firings 6 us +
    // 1.512 us per channel after the column start (nebula: 5632 + 368 + 1512 c ns).
    EXPECT_NEAR(angles->elevation_deg[c], 15.0 - static_cast<double>(c), 1e-9) << c;
    EXPECT_NEAR(angles->azimuth_offset_deg[c], 0.0, 1e-9) << c;
    EXPECT_NEAR(firetimes->firetime_us[c], 6.0 + 1.512 * static_cast<double>(c), 1e-9) << c;
  }
}

TEST_F(SimWireHesai, PacketsAreXt32DataPacketsOnPort2368) {
  auto cal = hs::default_calibration(hs::Model::kPandarXT32);
  ASSERT_TRUE(cal) << cal.error();
  const hs::Decoder decoder(hs::DecoderConfig{}, *cal);
  auto reader = liod::drivers::io::PcapReader::open((dir_ / "hesai.pcap").string());
  ASSERT_TRUE(reader) << reader.error();
  liod::drivers::io::UdpDatagram d;
  std::vector<hs::DecodedPoint> points;
  std::size_t n = 0;
  liod::StampNs last_stamp = 0;
  while (reader->next(d) == liod::drivers::io::ReadStatus::kDatagram) {
    EXPECT_EQ(d.source_port, kHesaiDataPort);
    ASSERT_EQ(d.destination_port, kHesaiDataPort);
    ASSERT_EQ(d.payload.size(), 1080U);
    hs::PacketInfo info;
    points.clear();
    ASSERT_EQ(decoder.decode(d.payload, points, &info), hs::PacketStatus::kOk) << "packet " << n;
    EXPECT_EQ(info.return_mode, static_cast<std::uint8_t>(hs::ReturnMode::kStrongest));
    EXPECT_EQ(info.motor_rpm, 600);
    ASSERT_TRUE(info.has_sequence);
    EXPECT_EQ(info.sequence, n);
    // 8 columns of 50 us per packet, 0.18 deg apart at 600 rpm.
    for (int b = 1; b < 8; ++b) {
      const int step = (info.block_azimuth_cdeg[static_cast<std::size_t>(b)] -
                        info.block_azimuth_cdeg[static_cast<std::size_t>(b - 1)] + 36000) %
                       36000;
      ASSERT_EQ(step, 18) << "packet " << n << " block " << b;
    }
    if (n > 0) {
      ASSERT_EQ(info.stamp_ns - last_stamp, 400'000) << "packet " << n;
    }
    // Captured after the packet's last firing (column start + 52.872 us).
    EXPECT_GT(d.capture_ns, info.stamp_ns + 52'872);
    last_stamp = info.stamp_ns;
    ++n;
  }
  std::ifstream f(dir_ / "sim.json");
  const nlohmann::json j = nlohmann::json::parse(f);
  EXPECT_EQ(j["wire"]["data_packets"].get<std::size_t>(), n);
  EXPECT_EQ(j["wire"]["unencodable_returns"].get<std::size_t>(), 0U);
  // 2000 columns per sweep, 8 per packet.
  EXPECT_EQ(n, 250 * j["summary"]["scans"].get<std::size_t>());
}

TEST_F(SimWireHesai, DataPacketsDecodeToTheSimulatedPoints) {
  Collector got;
  std::vector<sensor::Counter> stats;
  decode_recording(dir_ / "hesai.pcap", spec(), got, &stats);
  if (HasFatalFailure()) return;
  EXPECT_EQ(counter(stats, "hesai.lost"), 0U);
  EXPECT_EQ(counter(stats, "hesai.malformed"), 0U);
  const std::vector<liod::LidarScan> sim = simulated_scans(dir_);
  ASSERT_GE(sim.size(), 40U);
  // No column lies on the decoder's cut at 0 deg, so the sweeps are the simulator's, one for one;
  // the first (stream start) and the last (flushed) count as partial.
  ASSERT_EQ(got.sweeps.size(), sim.size());
  for (std::size_t k = 0; k < sim.size(); ++k) {
    ASSERT_EQ(got.sweeps[k].points.size(), sim[k].points.size()) << "sweep " << k;
    EXPECT_EQ(got.complete[k], k > 0 && k + 1 < sim.size()) << "sweep " << k;
  }
  const std::vector<StampedPoint> d = flatten(got.sweeps);
  const std::vector<StampedPoint> e = flatten(sim);
  ASSERT_EQ(d.size(), e.size());
  // Bounds from the format: ranges in whole 4 mm units (<= 2 mm), block azimuths in 0.01 deg
  // (<= 0.005 deg), elevations in the CSV's 1e-6 deg, stamps in whole microseconds (<= 0.5 us);
  // plus float rounding (1e-4 m).
  const double azimuth_bound_rad = kAzimuthUnitDeg / 2 * kDeg;
  double max_range_err = 0.0;
  double max_azimuth_err_rad = 0.0;
  double max_xyz_err = 0.0;
  liod::StampNs max_stamp_err = 0;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const liod::LidarPoint& a = d[i].p;
    const liod::LidarPoint& b = e[i].p;
    ASSERT_EQ(a.ring, b.ring) << "point " << i;
    ASSERT_EQ(a.intensity, b.intensity) << "point " << i;
    const liod::StampNs stamp_err = std::abs(d[i].stamp_ns - e[i].stamp_ns);
    ASSERT_LE(stamp_err, 500) << "point " << i;
    max_stamp_err = std::max(max_stamp_err, stamp_err);
    const double rb = norm3(b);
    max_range_err = std::max(max_range_err, std::abs(norm3(a) - rb));
    const double horizontal = std::hypot(double(b.x), double(b.y));
    if (horizontal > 0.5) {
      const double az = std::remainder(
          std::atan2(double(a.y), double(a.x)) - std::atan2(double(b.y), double(b.x)),
          2.0 * std::numbers::pi);
      max_azimuth_err_rad = std::max(max_azimuth_err_rad, std::abs(az));
    }
    const double err = std::sqrt(std::pow(double(a.x) - b.x, 2) + std::pow(double(a.y) - b.y, 2) +
                                 std::pow(double(a.z) - b.z, 2));
    max_xyz_err = std::max(max_xyz_err, err);
    ASSERT_LE(err, kXt32DistanceUnitM / 2 + rb * azimuth_bound_rad + 1e-4) << "point " << i;
    // Ring 0 is the lowest beam (-16 deg), ring 31 the highest (+15 deg).
    ASSERT_NEAR(std::asin(double(a.z) / norm3(a)) / kDeg, -16.0 + a.ring, 0.01) << "point " << i;
  }
  std::printf(
      "PandarXT32: %zu sweeps, %zu points, max |range| err %.2e m, max azimuth err %.2e deg, "
      "max xyz err %.2e m, max stamp err %lld ns\n",
      sim.size(), d.size(), max_range_err, max_azimuth_err_rad / kDeg, max_xyz_err,
      static_cast<long long>(max_stamp_err));
  EXPECT_LE(max_range_err, kXt32DistanceUnitM / 2 + 1e-4);
  EXPECT_LE(max_azimuth_err_rad, azimuth_bound_rad + 1e-6);
}

TEST_F(SimWireHesai, LiodDecodeReadsThePcapWithTheCorrectionFiles) {
  const std::string decode = decode_bin();
  ASSERT_TRUE(fs::exists(decode)) << decode << " not built";
  const fs::path out = dir_ / "decoded";
  const fs::path log = dir_ / "decode.log";
  ASSERT_EQ(0, liod::test_support::sh(decode + " --input " + (dir_ / "hesai.pcap").string() +
                                          " --sensor PandarXT32 --calibration " +
                                          (dir_ / "hesai_angle_correction.csv").string() +
                                          " --firetime " +
                                          (dir_ / "hesai_firetime_correction.csv").string() +
                                          " --out " + out.string() + " --complete-only --quiet",
                                      log))
      << slurp(log);
  std::ifstream f(out / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  ASSERT_TRUE(j.is_object()) << slurp(out / "summary.json");
  std::ifstream g(dir_ / "sim.json");
  const nlohmann::json sim = nlohmann::json::parse(g);
  const auto scans = sim["summary"]["scans"].get<std::size_t>();
  // Every sweep but the first (the stream starts at the cut) and the last (flushed) is complete.
  EXPECT_EQ(j["complete_sweeps"].get<std::size_t>(), scans - 2);
  EXPECT_EQ(j["malformed"].get<std::size_t>(), 0U);
  EXPECT_EQ(j["stream"]["hesai.lost"].get<std::size_t>(), 0U);
  EXPECT_EQ(j["lidar_packets"].get<std::size_t>(), sim["wire"]["data_packets"].get<std::size_t>());
  std::size_t pcd = 0;
  for (const auto& e : fs::directory_iterator(out)) pcd += e.path().extension() == ".pcd" ? 1 : 0;
  EXPECT_EQ(pcd, scans - 2);
  fs::remove_all(out);
}

TEST_F(SimWireHesai, ReplayOfThePcapWithTheCandumpLogMatchesTheDirectory) {
  for (const std::string& tool : {replay_bin(), eval_bin()}) {
    ASSERT_TRUE(fs::exists(tool)) << tool << " not built";
  }
  auto ate = [](const std::string& name, const std::string& args) -> double {
    const fs::path est = dir_ / (name + ".tum");
    const fs::path log = dir_ / (name + ".log");
    const int rc =
        liod::test_support::sh(replay_bin() + " " + args + " --trajectory " + est.string() +
                                   " --stats " + (dir_ / (name + ".json")).string(),
                               log);
    EXPECT_EQ(rc, 0) << slurp(log);
    const fs::path eval_json = dir_ / (name + "_eval.json");
    const int erc =
        liod::test_support::sh(eval_bin() + " --gt " + (dir_ / "groundtruth.tum").string() +
                                   " --est " + est.string() + " --json " + eval_json.string(),
                               dir_ / (name + "_eval.log"));
    EXPECT_EQ(erc, 0) << slurp(dir_ / (name + "_eval.log"));
    std::ifstream f(eval_json);
    if (rc != 0 || erc != 0 || !f) return 1e9;
    const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
    if (!j.is_object() || !j.contains("ate_rmse_m") || !j["ate_rmse_m"].is_number()) {
      ADD_FAILURE() << name << ": no ATE in " << eval_json;
      return 1e9;
    }
    return j["ate_rmse_m"].get<double>();
  };
  const std::string source = LIOD_SOURCE_DIR;
  const double base =
      ate("dir", "--config " + source + "/config/sim-os1-64.yaml --input " + dir_.string());
  // The shipped example config, with the simulated unit's angle file, its IMU rate and the
  // directory run's point filter.
  const double pcap =
      ate("pcap", "--config " + source + "/config/xt32-can.yaml --input " +
                      (dir_ / "hesai.pcap").string() + " --imu-input " +
                      (dir_ / "imu.candump").string() +
                      " --set lidar.calibration=" + (dir_ / "hesai_angle_correction.csv").string() +
                      " --set imu.rate_hz=200 --set preprocess.point_filter_num=4");
  std::printf("PandarXT32 ATE RMSE: directory + imu.csv %.4f m, pcap + candump %.4f m\n", base,
              pcap);
  EXPECT_LT(base, 0.10);
  EXPECT_LT(pcap, 0.10);
  EXPECT_LT(std::abs(pcap - base), 0.03) << "directory " << base << " m, pcap " << pcap << " m";
}

TEST(SimWireHesaiCli, TheXt32TakesItsOwnRatesAndTheWireNeedsIt) {
  const fs::path dir =
      fs::temp_directory_path() / ("liod_sim_wire_bad_" + std::to_string(::getpid()));
  const std::string log = dir.string() + ".log";
  auto run = [&](const std::string& args) {
    return std::system((std::string(LIOD_SIM_BIN) + " --out " + dir.string() + " --duration 0.5 " +
                        args + " --quiet > " + log + " 2>&1")
                           .c_str());
  };
  EXPECT_NE(run("--lidar PandarXT32 --lidar-mode 15 --wire hesai"), 0);
  EXPECT_NE(slurp(log).find("lidar mode '15' for PandarXT32"), std::string::npos) << slurp(log);
  EXPECT_NE(run("--lidar VLP-16 --wire hesai"), 0);
  EXPECT_NE(slurp(log).find("--wire hesai needs --lidar PandarXT32"), std::string::npos)
      << slurp(log);
  EXPECT_FALSE(fs::exists(dir / "hesai.pcap"));
  fs::remove_all(dir);
  fs::remove(log);
}

}  // namespace

#endif  // LIOD_HAVE_HESAI
