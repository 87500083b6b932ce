#include "liod/dataset/imu_csv.hpp"

#include <charconv>
#include <cstdio>
#include <fstream>
#include <string_view>

namespace liod::dataset {

std::expected<void, std::string> write_imu_csv(const std::filesystem::path& path,
                                               std::span<const ImuSample> samples) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return std::unexpected(path.string() + ": cannot open for writing");
  std::fputs(
      "stamp_ns,gyro_x_radps,gyro_y_radps,gyro_z_radps,accel_x_mps2,accel_y_mps2,accel_z_mps2,"
      "saturated\n",
      f);
  for (const ImuSample& s : samples) {
    std::fprintf(f, "%lld,%.12g,%.12g,%.12g,%.12g,%.12g,%.12g,%d\n",
                 static_cast<long long>(s.stamp_ns), s.gyro_radps.x(), s.gyro_radps.y(),
                 s.gyro_radps.z(), s.accel_mps2.x(), s.accel_mps2.y(), s.accel_mps2.z(),
                 s.saturated ? 1 : 0);
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) return std::unexpected(path.string() + ": write failed");
  return {};
}

std::expected<std::vector<ImuSample>, std::string> read_imu_csv(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return std::unexpected(path.string() + ": cannot open");
  std::vector<ImuSample> out;
  std::string line;
  std::size_t line_no = 0;
  bool header_seen = false;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#') continue;
    if (!header_seen && line.rfind("stamp_ns", 0) == 0) {
      header_seen = true;
      continue;
    }
    auto bad = [&](const std::string& what) {
      return std::unexpected(path.string() + ":" + std::to_string(line_no) + ": " + what);
    };
    const char* p = line.data();
    const char* end = line.data() + line.size();
    ImuSample s;
    long long stamp = 0;
    auto r = std::from_chars(p, end, stamp);
    if (r.ec != std::errc()) return bad("stamp_ns is not an integer");
    s.stamp_ns = stamp;
    p = r.ptr;
    double v[6];
    for (double& x : v) {
      if (p == end || *p != ',') return bad("expected 7 or 8 comma-separated columns");
      ++p;
      r = std::from_chars(p, end, x);
      if (r.ec != std::errc()) return bad("not a number: '" + std::string(p, end) + "'");
      p = r.ptr;
    }
    if (p != end) {
      if (*p != ',') return bad("unexpected text after the accel columns");
      ++p;
      int sat = 0;
      r = std::from_chars(p, end, sat);
      if (r.ec != std::errc() || (sat != 0 && sat != 1)) return bad("saturated must be 0 or 1");
      s.saturated = sat == 1;
      p = r.ptr;
      if (p != end) return bad("too many columns");
    }
    s.gyro_radps = Eigen::Vector3d(v[0], v[1], v[2]);
    s.accel_mps2 = Eigen::Vector3d(v[3], v[4], v[5]);
    out.push_back(s);
  }
  return out;
}

}  // namespace liod::dataset
