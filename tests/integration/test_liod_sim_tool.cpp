// liod-sim as a user runs it: output layout, consistency between its files, and determinism
// (same seed -> byte-identical output, whatever the thread count).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "liod/dataset/imu_csv.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/dataset/trajectory_io.hpp"

namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("liod_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  return d;
}

int run(const std::string& args, const fs::path& log) {
  const std::string cmd = std::string(LIOD_SIM_BIN) + " " + args + " > " + log.string() + " 2>&1";
  return std::system(cmd.c_str());
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class LiodSimTool : public ::testing::Test {
 protected:
  void TearDown() override {
    for (const fs::path& d : dirs_) fs::remove_all(d);
  }
  fs::path make(const std::string& name) {
    dirs_.push_back(temp_dir(name));
    return dirs_.back();
  }
  std::vector<fs::path> dirs_;
};

const char* kArgs =
    "--scene room --motion handheld --duration 1.5 --rest 0.5 --lidar VLP-16 "
    "--imu-rate 400 --quiet";

TEST_F(LiodSimTool, WritesAConsistentRecording) {
  const fs::path out = make("layout");
  ASSERT_EQ(0, run(std::string(kArgs) + " --seed 3 --threads 2 --out " + out.string(),
                   out.string() + ".log"))
      << slurp(out.string() + ".log");
  for (const char* f : {"sim.json", "scans.csv", "imu.csv", "groundtruth.tum", "imu_bias.csv"}) {
    EXPECT_TRUE(fs::exists(out / f)) << f;
  }
  const nlohmann::json meta = nlohmann::json::parse(slurp(out / "sim.json"));
  EXPECT_EQ(meta["seed"], 3);
  EXPECT_EQ(meta["lidar"]["model"], "VLP-16");
  EXPECT_EQ(meta["scene"]["kind"], "room");
  const auto index = liod::dataset::read_scan_index(out);
  ASSERT_TRUE(index) << index.error();
  // About 2 s (1.5 s of motion, 0.5 s at rest, rounded up to whole spline knots).
  const double duration = meta["summary"]["duration_s"].get<double>();
  EXPECT_GE(duration, 2.0);
  EXPECT_LE(duration, 2.2);
  EXPECT_EQ(index->size(), static_cast<std::size_t>(std::floor(duration * 10.0 + 1e-9)));
  EXPECT_EQ(meta["summary"]["scans"].get<std::size_t>(), index->size());
  std::size_t total = 0;
  for (const auto& e : *index) {
    const auto scan = liod::dataset::read_scan(out, e);
    ASSERT_TRUE(scan) << scan.error();
    EXPECT_EQ(scan->points.size(), e.points);
    EXPECT_GT(e.points, 10000U) << "a VLP-16 sweep in a closed room returns ~28k points";
    for (const auto& p : scan->points) {
      ASSERT_LE(scan->start_ns + static_cast<liod::StampNs>(p.offset_ns), e.end_ns);
      ASSERT_LT(p.ring, 16);
    }
    total += e.points;
  }
  EXPECT_EQ(meta["summary"]["points"].get<std::size_t>(), total);

  const auto imu = liod::dataset::read_imu_csv(out / "imu.csv");
  ASSERT_TRUE(imu) << imu.error();
  const auto gt = liod::dataset::read_tum(out / "groundtruth.tum");
  ASSERT_TRUE(gt) << gt.error();
  // 400 Hz, both ends included; one ground-truth pose per IMU sample.
  EXPECT_EQ(imu->size(), static_cast<std::size_t>(std::floor(duration * 400.0 + 1e-9)) + 1);
  EXPECT_EQ(gt->size(), imu->size());
  EXPECT_EQ(meta["summary"]["imu_samples"].get<std::size_t>(), imu->size());
  EXPECT_EQ(gt->front().stamp_ns, 1'700'000'000LL * liod::kNsPerSecond);
  EXPECT_GE(meta["summary"]["max_angular_rate_radps"].get<double>(), 1.0);
}

TEST_F(LiodSimTool, SameSeedIsByteIdenticalWhateverTheThreadCount) {
  const fs::path a = make("det_a");
  const fs::path b = make("det_b");
  const fs::path c = make("det_c");
  ASSERT_EQ(0, run(std::string(kArgs) + " --seed 5 --threads 1 --out " + a.string(),
                   a.string() + ".log"));
  ASSERT_EQ(0, run(std::string(kArgs) + " --seed 5 --threads 2 --out " + b.string(),
                   b.string() + ".log"));
  ASSERT_EQ(0, run(std::string(kArgs) + " --seed 6 --threads 2 --out " + c.string(),
                   c.string() + ".log"));
  std::size_t files = 0;
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), a);
    ASSERT_TRUE(fs::exists(b / rel)) << rel;
    EXPECT_EQ(slurp(a / rel), slurp(b / rel)) << rel << " differs between 1 and 2 threads";
    ++files;
  }
  EXPECT_GT(files, 20U);
  EXPECT_NE(slurp(a / "groundtruth.tum"), slurp(c / "groundtruth.tum"));
  EXPECT_NE(slurp(a / "scans/000005.pcd"), slurp(c / "scans/000005.pcd"));
}

TEST_F(LiodSimTool, SecondPassSharesTheSceneAndItsFrame) {
  // Pass A and a reversed pass B through one street (issue 17): the same scene, pass B's truth
  // starts where sim.json says, in pass A's frame, on pass A's path.
  const std::string args = "--scene street --duration 6 --rest 0.5 --lidar VLP-16 --quiet ";
  const fs::path a = make("pass_a");
  const fs::path b = make("pass_b");
  ASSERT_EQ(0, run(args + "--out " + a.string(), a.string() + ".log"))
      << slurp(a.string() + ".log");
  ASSERT_EQ(0, run(args + "--start-offset 5 --reverse --out " + b.string(), b.string() + ".log"))
      << slurp(b.string() + ".log");
  const nlohmann::json ja = nlohmann::json::parse(slurp(a / "sim.json"));
  const nlohmann::json jb = nlohmann::json::parse(slurp(b / "sim.json"));
  EXPECT_EQ(ja["pass"]["name"], "A");
  EXPECT_EQ(jb["pass"]["name"], "B");
  EXPECT_EQ(jb["pass"]["reverse"], true);
  EXPECT_EQ(ja["scene"]["primitives"], jb["scene"]["primitives"]);
  const auto gta = liod::dataset::read_tum(a / "groundtruth.tum");
  const auto gtb = liod::dataset::read_tum(b / "groundtruth.tum");
  ASSERT_TRUE(gta && gtb);
  EXPECT_LT(gta->front().p.norm(), 1e-6);
  const auto& t = jb["pass"]["start_pose_world"]["translation_m"];
  const Eigen::Vector3d start(t[0].get<double>(), t[1].get<double>(), t[2].get<double>());
  EXPECT_LT((gtb->front().p - start).norm(), 1e-6);
  EXPECT_GT(start.norm(), 5.0) << "5 s into a drive";
  // Every pass-B position lies within 1 cm of some pass-A position (both at 200 Hz, a car at
  // under 12 m/s moves 6 cm per sample: compare against the segment between samples).
  double worst = 0.0;
  for (std::size_t i = 0; i < gtb->size(); i += 20) {
    double best = 1e9;
    for (std::size_t j = 0; j + 1 < gta->size(); ++j) {
      const Eigen::Vector3d d = (*gta)[j + 1].p - (*gta)[j].p;
      const double u =
          d.squaredNorm() > 0
              ? std::clamp(((*gtb)[i].p - (*gta)[j].p).dot(d) / d.squaredNorm(), 0.0, 1.0)
              : 0.0;
      best = std::min(best, ((*gta)[j].p + u * d - (*gtb)[i].p).norm());
    }
    worst = std::max(worst, best);
  }
  EXPECT_LT(worst, 0.01);
  const fs::path log = b.string() + ".bad.log";
  EXPECT_NE(0, run(args + "--reverse --out " + b.string(), log));
  EXPECT_NE(slurp(log).find("--start-offset"), std::string::npos) << slurp(log);
  EXPECT_NE(0, run(args + "--start-offset 9 --out " + b.string(), log));
  EXPECT_NE(slurp(log).find("start offset"), std::string::npos) << slurp(log);
}

TEST_F(LiodSimTool, BadArgumentsGiveClearErrors) {
  const fs::path out = make("bad");
  const fs::path log = out.string() + ".log";
  EXPECT_NE(0, run("--out " + out.string() + " --lidar OS9-64", log));
  EXPECT_NE(slurp(log).find("OS9-64"), std::string::npos) << slurp(log);
  EXPECT_NE(0, run("--out " + out.string() + " --imu-rate 5000", log));
  EXPECT_NE(slurp(log).find("imu-rate"), std::string::npos) << slurp(log);
  EXPECT_NE(0, run("--out " + out.string() + " --scene moon", log));
  EXPECT_NE(slurp(log).find("moon"), std::string::npos) << slurp(log);
  EXPECT_NE(0, run("--bogus", log));
  EXPECT_NE(slurp(log).find("--bogus"), std::string::npos) << slurp(log);
  EXPECT_NE(0, run("--out " + out.string() + " --trajectory /nonexistent.tum", log));
  EXPECT_NE(slurp(log).find("/nonexistent.tum"), std::string::npos) << slurp(log);
}

TEST_F(LiodSimTool, WorldEffectsWriteLabelsAgentsAndAreDeterministic) {
  const fs::path a = make("world_a");
  const fs::path b = make("world_b");
  const std::string args =
      "--scene street --duration 1.5 --rest 0.5 --lidar VLP-16 --quiet --seed 9 --agents 12 "
      "--foliage 0.5 --rough-ground 0.05 --facade-relief --out ";
  ASSERT_EQ(0, run(args + a.string() + " --threads 1", a.string() + ".log"))
      << slurp(a.string() + ".log");
  ASSERT_EQ(0, run(args + b.string() + " --threads 2", b.string() + ".log"));
  const nlohmann::json meta = nlohmann::json::parse(slurp(a / "sim.json"));
  EXPECT_EQ(meta["world"]["agents"]["placed"], 12);
  EXPECT_EQ(meta["files"]["agents"], "agents.csv");
  const auto index = liod::dataset::read_scan_index(a);
  ASSERT_TRUE(index) << index.error();
  std::size_t agent_points = 0;
  for (const auto& e : *index) {
    char name[32];
    std::snprintf(name, sizeof(name), "labels/%06zu.bin", e.index);
    const std::string labels = slurp(a / name);
    EXPECT_EQ(labels.size(), e.points) << name;
    agent_points += static_cast<std::size_t>(std::count(labels.begin(), labels.end(), '\x01'));
    for (const char l : labels) ASSERT_LE(static_cast<unsigned char>(l), 2U);
  }
  EXPECT_EQ(meta["world"]["returns"]["agent"].get<std::size_t>(), agent_points);
  EXPECT_EQ(slurp(a / "agents.csv").rfind("stamp_ns,id,kind,active,x_m", 0), 0U);
  for (const auto& entry : fs::recursive_directory_iterator(a)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), a);
    EXPECT_EQ(slurp(a / rel), slurp(b / rel)) << rel << " differs between 1 and 2 threads";
  }
}

TEST_F(LiodSimTool, BadWorldArgumentsGiveClearErrors) {
  const fs::path out = make("bad_world");
  const fs::path log = out.string() + ".log";
  const auto expect_error = [&](const std::string& args, const std::string& word) {
    EXPECT_EQ(2, WEXITSTATUS(run("--out " + out.string() + " " + args, log))) << args;
    EXPECT_NE(slurp(log).find(word), std::string::npos) << args << ": " << slurp(log);
  };
  expect_error("--agents -1", "agents");
  expect_error("--agents 5 --scene room", "agents");
  expect_error("--foliage 1.5", "foliage");
  expect_error("--rough-ground 2", "rough-ground");
  expect_error("--facade-relief --scene field", "facade-relief");
  expect_error("--speed 80", "speed");
  expect_error("--speed 5 --scene room", "speed");
  expect_error("--scene volcano", "tunnel");
  EXPECT_FALSE(fs::exists(out / "sim.json"));
}

}  // namespace
