#pragma once
/// @file sim_recordings.hpp
/// What the tests of liod-sim's recordings share: liod-sim runs written once per test program
/// (SimRecordings, a GoogleTest environment that removes them at exit), the sweeps of a
/// recording directory, points with absolute stamps, and a sensor sink that collects a decoded
/// stream.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "integration/process_helpers.hpp"
#include "liod/dataset/recording.hpp"
#include "liod/drivers/sensor/lidar_stream.hpp"

namespace liod::test_support {

/// liod-sim runs into the temporary directory, named `prefix` + name + pid, each with the
/// program's common arguments and its own; written on first use, removed at exit.
class SimRecordings : public ::testing::Environment {
 public:
  SimRecordings(std::string prefix, std::string common_args) {
    prefix_() = std::move(prefix);
    common_args_() = std::move(common_args);
  }
  static const std::filesystem::path& get(const std::string& name, const std::string& args) {
    auto& dirs = dirs_();
    auto it = dirs.find(name);
    if (it != dirs.end()) return it->second;
    const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                      (prefix_() + name + "_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    const std::string log = dir.string() + ".log";
    const std::string cmd = std::string(LIOD_SIM_BIN) + " --out " + dir.string() + " " +
                            common_args_() + " " + args + " --quiet > " + log + " 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd << "\n" << slurp(log);
    std::filesystem::remove(log);
    return dirs.emplace(name, dir).first->second;
  }
  void TearDown() override {
    for (const auto& [name, dir] : dirs_()) std::filesystem::remove_all(dir);
  }

 private:
  static std::map<std::string, std::filesystem::path>& dirs_() {
    static std::map<std::string, std::filesystem::path> d;
    return d;
  }
  static std::string& prefix_() {
    static std::string s;
    return s;
  }
  static std::string& common_args_() {
    static std::string s;
    return s;
  }
};

/// A point with its absolute stamp.
struct StampedPoint {
  liod::LidarPoint p;
  liod::StampNs stamp_ns = 0;
};

/// Collects a stream's sweeps and IMU samples.
class Collector final : public liod::drivers::sensor::Sink {
 public:
  void on_scan(const liod::LidarScan& scan, const liod::drivers::sensor::SweepInfo& info) override {
    sweeps.push_back(scan);
    complete.push_back(info.complete);
  }
  void on_imu(const liod::ImuSample& sample) override { imu.push_back(sample); }
  std::vector<liod::LidarScan> sweeps;
  std::vector<bool> complete;
  std::vector<liod::ImuSample> imu;
};

/// Every sweep of a recording directory, in index order.
inline std::vector<liod::LidarScan> simulated_scans(const std::filesystem::path& dir) {
  std::vector<liod::LidarScan> out;
  auto index = liod::dataset::read_scan_index(dir);
  EXPECT_TRUE(index) << index.error();
  if (!index) return out;
  for (const auto& e : *index) {
    auto scan = liod::dataset::read_scan(dir, e);
    EXPECT_TRUE(scan) << scan.error();
    if (scan) out.push_back(std::move(*scan));
  }
  return out;
}

/// The points of `scans` with their absolute stamps, in scan order.
inline std::vector<StampedPoint> flatten(const std::vector<liod::LidarScan>& scans) {
  std::vector<StampedPoint> out;
  for (const liod::LidarScan& s : scans) {
    for (const liod::LidarPoint& p : s.points) out.push_back({p, s.start_ns + p.offset_ns});
  }
  return out;
}

}  // namespace liod::test_support
