// liod-sim --wire ouster: the pcap and metadata it writes decode, through liod's own Ouster
// driver, back to the very points and IMU samples of the simulator's direct output.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/drivers/io/pcap_reader.hpp"
#include "liod/drivers/ouster/frame_assembler.hpp"
#include "liod/drivers/ouster/imu.hpp"
#include "liod/drivers/ouster/metadata.hpp"

namespace fs = std::filesystem;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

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
