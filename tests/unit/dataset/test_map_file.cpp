// The map file (map_file.hpp): round trip, tiles read alone, bad files rejected with a reason, a
// real PCL reading and writing it, and a kill -9 during a save leaving the previous map intact.

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/inotify.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "liod/dataset/map_file.hpp"
#include "liod/dataset/pcd.hpp"

namespace liod::dataset {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3f;

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("liod_map_file_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<Vector3f> random_points(std::size_t n, float extent_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<float> u(-extent_m, extent_m);
  std::uniform_real_distribution<float> h(-2.0F, 10.0F);
  std::vector<Vector3f> p(n);
  for (Vector3f& q : p) q = Vector3f(u(rng), u(rng), h(rng));
  return p;
}

std::vector<Vector3f> sorted(std::vector<Vector3f> p) {
  std::sort(p.begin(), p.end(), [](const Vector3f& a, const Vector3f& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  return p;
}

MapFileInfo test_info() {
  MapFileInfo info;
  info.frame = "map";
  info.liod_version = "9.8.7";
  info.tile_side_m = 20.0;
  info.origin = Eigen::Isometry3d::Identity();
  info.origin.translate(Eigen::Vector3d(1.5, -2.0, 0.25));
  info.origin.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  return info;
}

TEST(MapFile, RoundTripKeepsEveryPointAndTheHeader) {
  const fs::path dir = temp_dir("roundtrip");
  std::vector<Vector3f> points = random_points(20000, 150.0F, 1);
  points.emplace_back(std::nanf(""), 0.0F, 0.0F);  // dropped
  const fs::path file = dir / "map.pcd";
  ASSERT_TRUE(write_map(file, points, test_info()));
  points.pop_back();
  auto back = read_map(file);
  ASSERT_TRUE(back) << back.error();
  EXPECT_EQ(sorted(*back), sorted(points));
  auto index = read_map_index(file);
  ASSERT_TRUE(index) << index.error();
  EXPECT_TRUE(index->liod_map);
  EXPECT_EQ(index->points, points.size());
  EXPECT_EQ(index->info.frame, "map");
  EXPECT_EQ(index->info.liod_version, "9.8.7");
  EXPECT_DOUBLE_EQ(index->info.tile_side_m, 20.0);
  EXPECT_TRUE(index->info.origin.isApprox(test_info().origin, 1e-12));
  // 300 m square over 20 m tiles: 15 x 15 (or 16 with the edges), each point in its own tile.
  EXPECT_GE(index->tiles.size(), 225U);
  for (const MapTile& t : index->tiles) {
    for (std::uint64_t i = t.first; i < t.first + t.count; ++i) {
      const auto [ix, iy] = map_tile_of((*back)[i], 20.0);
      ASSERT_EQ(ix, t.ix);
      ASSERT_EQ(iy, t.iy);
    }
  }
  fs::remove_all(dir);
}

TEST(MapFile, TilesInRangeReadAloneMatchBruteForce) {
  const fs::path dir = temp_dir("tiles");
  const std::vector<Vector3f> points = random_points(50000, 500.0F, 2);
  const fs::path file = dir / "map.pcd";
  ASSERT_TRUE(write_map(file, points, test_info()));
  auto index = read_map_index(file);
  ASSERT_TRUE(index) << index.error();
  const Eigen::Vector2d robot(120.0, -75.0);
  const double radius = 60.0;
  const double side = index->info.tile_side_m;
  const auto near = [&](std::int32_t ix, std::int32_t iy) {
    // The tile's nearest point to the robot within the radius.
    const double cx = std::clamp(robot.x(), ix * side, (ix + 1) * side);
    const double cy = std::clamp(robot.y(), iy * side, (iy + 1) * side);
    return (Eigen::Vector2d(cx, cy) - robot).norm() <= radius;
  };
  std::vector<Vector3f> got;
  ASSERT_TRUE(read_map_tiles(
      file, *index, [&](const MapTile& t) { return near(t.ix, t.iy); }, got));
  std::vector<Vector3f> expected;
  for (const Vector3f& p : points) {
    const auto [ix, iy] = map_tile_of(p, side);
    if (near(ix, iy)) expected.push_back(p);
  }
  EXPECT_GT(expected.size(), 300U);
  EXPECT_LT(expected.size(), points.size() / 10);
  EXPECT_EQ(sorted(got), sorted(expected));
  fs::remove_all(dir);
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << text;
}

TEST(MapFile, BadFilesAreRejectedWithTheReason) {
  const fs::path dir = temp_dir("bad");
  const fs::path file = dir / "map.pcd";
  ASSERT_TRUE(write_map(file, random_points(1000, 50.0F, 3), test_info()));
  // Truncated: the last points missing.
  fs::resize_file(file, fs::file_size(file) - 100);
  auto r = read_map(file);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("truncated"), std::string::npos) << r.error();
  // Not a PCD at all.
  write_text(dir / "junk.pcd", "hello\nworld\n");
  r = read_map(dir / "junk.pcd");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("not a PCD"), std::string::npos) << r.error();
  // A tile table that does not match the points.
  write_text(dir / "tiles.pcd",
             "# liod map 1\n# liod tile_side 20\n# liod tiles 1\n# liod tile 0 0 0 5\n"
             "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
             "WIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary\n" +
                 std::string(48, '\0'));
  r = read_map(dir / "tiles.pcd");
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("tiles hold 5"), std::string::npos) << r.error();
  // Missing file, unwritable place, bad tile side.
  EXPECT_FALSE(read_map(dir / "none.pcd"));
  const std::vector<Vector3f> one{Vector3f::Zero()};
  auto w = write_map(dir / "no" / "such" / "dir.pcd", one, test_info());
  ASSERT_FALSE(w);
  EXPECT_NE(w.error().find("temporary"), std::string::npos) << w.error();
  MapFileInfo bad = test_info();
  bad.tile_side_m = 0.0;
  EXPECT_FALSE(write_map(dir / "x.pcd", one, bad));
  bad = test_info();
  bad.frame = "two words";
  EXPECT_FALSE(write_map(dir / "x.pcd", one, bad));
  fs::remove_all(dir);
}

/// Runs a shell command; its exit status.
int run(const std::string& cmd) {
  return std::system(cmd.c_str());
}

TEST(MapFile, PclReadsItAndItReadsPcl) {
  // PCL's own reader and writer (pcl-tools, tools/install-deps installs it).
  if (run("command -v pcl_convert_pcd_ascii_binary >/dev/null 2>&1") != 0) {
    GTEST_SKIP() << "pcl_convert_pcd_ascii_binary not found (apt-get install pcl-tools): the PCL "
                    "interop check is not run";
  }
  const fs::path dir = temp_dir("pcl");
  const std::vector<Vector3f> points = random_points(5000, 80.0F, 4);
  const fs::path file = dir / "map.pcd";
  ASSERT_TRUE(write_map(file, points, test_info()));
  // PCL reads ours and writes it back as ASCII (0) and as binary (1), which we read.
  for (const char* format : {"0", "1"}) {
    const fs::path out = dir / (std::string("pcl_") + format + ".pcd");
    ASSERT_EQ(run("pcl_convert_pcd_ascii_binary " + file.string() + " " + out.string() + " " +
                  format + " >" + (dir / "pcl.log").string() + " 2>&1"),
              0)
        << "PCL failed on our map";
    auto back = read_map(out);
    ASSERT_TRUE(back) << back.error();
    ASSERT_EQ(back->size(), points.size()) << "format " << format;
    const std::vector<Vector3f> a = sorted(*back);
    const std::vector<Vector3f> b = sorted(points);
    float worst = 0.0F;
    for (std::size_t i = 0; i < a.size(); ++i) worst = std::max(worst, (a[i] - b[i]).norm());
    EXPECT_LT(worst, 1e-3F) << "format " << format;  // ASCII keeps about 7 digits
  }
  fs::remove_all(dir);
}

TEST(MapFile, KillDuringASaveLeavesThePreviousMapIntact) {
  const fs::path dir = temp_dir("kill");
  const fs::path file = dir / "map.pcd";
  const std::vector<Vector3f> first = random_points(1000, 50.0F, 5);
  ASSERT_TRUE(write_map(file, first, test_info()));
  // A child saves a large map over it; the parent, watching the directory with inotify, kills
  // it with SIGKILL the moment the save's temporary file appears (the write, fsync and rename
  // still to come).
  const int watch = ::inotify_init1(IN_CLOEXEC);
  ASSERT_GE(watch, 0);
  ASSERT_GE(::inotify_add_watch(watch, dir.c_str(), IN_CREATE), 0);
  const std::vector<Vector3f> large = random_points(3'000'000, 500.0F, 6);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    (void)write_map(file, large, test_info());
    ::_exit(0);
  }
  bool killed_mid_save = false;
  alignas(inotify_event) std::array<char, 4096> events{};
  while (!killed_mid_save) {
    pollfd pfd{watch, POLLIN, 0};
    if (::poll(&pfd, 1, 60000) != 1) break;  // a safety bound only: the child creates it at once
    const ssize_t n = ::read(watch, events.data(), events.size());
    if (n <= 0) break;
    for (ssize_t off = 0; off < n;) {
      const auto* e = reinterpret_cast<const inotify_event*>(events.data() + off);
      if (e->len > 0 && std::string(e->name).starts_with(".map.pcd.tmp-")) {
        ::kill(child, SIGKILL);
        killed_mid_save = true;
      }
      off += static_cast<ssize_t>(sizeof(inotify_event) + e->len);
    }
  }
  ::close(watch);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(killed_mid_save) << "the save's temporary file never appeared";
  std::printf("killed %s\n", WIFSIGNALED(status) ? "by SIGKILL during the save"
                                                 : "too late: the save had finished");
  // The map on disk is whole: the previous one (or, had the kill come late, the new one).
  auto back = read_map(file);
  ASSERT_TRUE(back) << back.error();
  EXPECT_TRUE(back->size() == first.size() || back->size() == large.size()) << back->size();
  if (back->size() == first.size()) {
    EXPECT_EQ(sorted(*back), sorted(first));
  }
  // The next save clears what the killed one left behind.
  ASSERT_TRUE(write_map(file, first, test_info()));
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos)
        << "left over: " << e.path();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace liod::dataset
