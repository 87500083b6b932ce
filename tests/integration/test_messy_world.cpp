// tools/messy-world, the script behind the README's messy-world table: its agent-point counter
// against points placed inside and outside known agents, and one whole row (the VLP-16 with a late
// J1939 IMU) run as a user runs it, its summary checked against the recording's ground truth.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"

namespace fs = std::filesystem;

namespace {

using liod::test_support::sh;
using liod::test_support::slurp;

std::string script() {
  return std::string("python3 ") + LIOD_SOURCE_DIR + "/tools/messy-world";
}

class MessyWorld : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("liod_messy_world_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

/// A PCD as liod-replay --map writes it: x y z float32, binary.
void write_pcd(const fs::path& path, const std::vector<std::array<float, 3>>& points) {
  std::ofstream f(path, std::ios::binary);
  f << "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH "
    << points.size() << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << points.size()
    << "\nDATA binary\n";
  for (const auto& p : points) f.write(reinterpret_cast<const char*>(p.data()), 12);
}

TEST_F(MessyWorld, AgentsInMapCountsThePointsInsideAnAgentsPath) {
  // A car (box 2 x 1 x 0.8 half sizes, yawed 90 degrees) at (10, 0, 0.8) that drives to (10, 5)
  // and a pedestrian (cylinder radius 0.3, half height 0.9) at (0, 20, 0.9), inactive at first.
  std::ofstream a(dir_ / "agents.csv");
  a << "stamp_ns,id,kind,active,x_m,y_m,z_m,yaw_rad,shape,half_x_m,half_y_m,half_z_m\n"
    << "0,0,car,1,10,0,0.8,1.5707963,box,2,1,0.8\n"
    << "100000000,0,car,1,10,5,0.8,1.5707963,box,2,1,0.8\n"
    << "0,1,pedestrian,0,0,20,0.9,0,cylinder,0.3,0.3,0.9\n"
    << "100000000,1,pedestrian,1,0,21,0.9,0,cylinder,0.3,0.3,0.9\n";
  a.close();
  // Yawed 90 degrees the car's long axis is y: (10.9, 1.9) is inside (|dx| 0.9 < 1.15,
  // |dy| 1.9 < 2.15), (11.3, 0) is not (1.3 > 1 + 0.15 padding); (10, 6.5) only at the second
  // sample; z 1.9 is above 0.8 + 0.8 + 0.15. The pedestrian counts only where it is active.
  const std::vector<std::array<float, 3>> points = {
      {10.9F, 1.9F, 0.5F},   // inside the car at t0
      {11.3F, 0.0F, 0.5F},   // beside it
      {10.0F, 6.5F, 1.0F},   // inside at t1
      {10.0F, 0.0F, 1.9F},   // above
      {0.0F, 21.2F, 0.5F},   // inside the active pedestrian
      {0.0F, 20.0F, 0.5F},   // where the pedestrian was while inactive
      {50.0F, 50.0F, 0.0F},  // far away
  };
  write_pcd(dir_ / "map.pcd", points);
  const fs::path log = dir_ / "count.log";
  ASSERT_EQ(0, sh(script() + " agents-in-map " + (dir_ / "agents.csv").string() + " " +
                      (dir_ / "map.pcd").string(),
                  log))
      << slurp(log);
  EXPECT_EQ(std::stoi(slurp(log)), 3) << slurp(log);
}

TEST_F(MessyWorld, Vlp16RowEstimatesTheOffsetAndWritesTheSummary) {
  const fs::path log = dir_ / "row.log";
  const std::string env =
      "LIOD_BUILD_DIR=" + liod::test_support::build_dir_of(LIOD_SIM_BIN).string() + " ";
  ASSERT_EQ(0, sh(env + script() + " --only vlp16-can --out " + (dir_ / "out").string(), log))
      << slurp(log);
  EXPECT_NE(slurp(log).find("VLP-16 walk 30 s"), std::string::npos) << slurp(log);
  const nlohmann::json s = nlohmann::json::parse(slurp(dir_ / "out" / "summary.json"));
  ASSERT_TRUE(s.contains("vlp16-can")) << s.dump(2);
  const nlohmann::json& r = s["vlp16-can"];
  // 0.5 ms candump latency + 15 ms delay, from the recording's own sim.json.
  EXPECT_NEAR(r["true_offset_s"].get<double>(), -0.0155, 0.0005);
  EXPECT_LT(std::abs(r["offset_error_at_10s_ms"].get<double>()), 1.0) << r.dump(2);
  EXPECT_GT(r["faulted"]["matched"].get<int>(), 200);
  EXPECT_EQ(r["faulted"]["resets"].get<int>(), 0);
  // The estimate helps: the late IMU without it is worse than with it.
  EXPECT_LT(r["rpe_ratio"].get<double>(), r["rpe_ratio_not_estimated"].get<double>());
  // The recordings are removed without --keep.
  EXPECT_FALSE(fs::exists(dir_ / "out" / "rec"));
}

}  // namespace
