#include "liod/dataset/recording.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "liod/dataset/pcd.hpp"

namespace liod::dataset {

std::expected<ScanIndexWriter, std::string> ScanIndexWriter::create(
    const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir / "scans", ec);
  if (ec) return std::unexpected(dir.string() + ": cannot create directory: " + ec.message());
  ScanIndexWriter w;
  w.dir_ = dir;
  return w;
}

std::expected<void, std::string> ScanIndexWriter::write(std::size_t index, const LidarScan& scan) {
  char name[32];
  std::snprintf(name, sizeof(name), "scans/%06zu.pcd", index);
  if (auto r = write_pcd(dir_ / name, scan); !r) return r;
  entries_.push_back(ScanIndexEntry{index, scan.start_ns, scan.end_ns, scan.points.size(), name});
  return {};
}

std::expected<void, std::string> ScanIndexWriter::close() {
  std::sort(entries_.begin(), entries_.end(),
            [](const ScanIndexEntry& a, const ScanIndexEntry& b) { return a.index < b.index; });
  const std::filesystem::path path = dir_ / "scans.csv";
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) return std::unexpected(path.string() + ": cannot open for writing");
  std::fputs("index,start_ns,end_ns,points,file\n", f);
  for (const ScanIndexEntry& e : entries_) {
    std::fprintf(f, "%zu,%lld,%lld,%zu,%s\n", e.index, static_cast<long long>(e.start_ns),
                 static_cast<long long>(e.end_ns), e.points, e.file.c_str());
  }
  const bool ok = std::ferror(f) == 0;
  if (std::fclose(f) != 0 || !ok) return std::unexpected(path.string() + ": write failed");
  return {};
}

std::expected<std::vector<ScanIndexEntry>, std::string> read_scan_index(
    const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / "scans.csv";
  std::ifstream in(path);
  if (!in) return std::unexpected(path.string() + ": cannot open");
  std::vector<ScanIndexEntry> out;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#' || line.rfind("index,", 0) == 0) continue;
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
    auto bad = [&](const std::string& what) {
      return std::unexpected(path.string() + ":" + std::to_string(line_no) + ": " + what);
    };
    if (cols.size() != 5) return bad("expected 5 columns index,start_ns,end_ns,points,file");
    ScanIndexEntry e;
    long long s = 0;
    long long t = 0;
    auto num = [](const std::string& text, auto& v) {
      const auto r = std::from_chars(text.data(), text.data() + text.size(), v);
      return r.ec == std::errc() && r.ptr == text.data() + text.size();
    };
    if (!num(cols[0], e.index) || !num(cols[1], s) || !num(cols[2], t) || !num(cols[3], e.points)) {
      return bad("index, start_ns, end_ns and points must be integers");
    }
    if (t < s) return bad("end_ns is before start_ns");
    if (!out.empty() && s < out.back().start_ns) return bad("scans are not in time order");
    e.start_ns = s;
    e.end_ns = t;
    e.file = cols[4];
    out.push_back(std::move(e));
  }
  return out;
}

std::expected<LidarScan, std::string> read_scan(const std::filesystem::path& dir,
                                                const ScanIndexEntry& entry) {
  auto scan = read_pcd(dir / entry.file);
  if (!scan) return scan;
  scan->start_ns = entry.start_ns;
  scan->end_ns = entry.end_ns;
  return scan;
}

}  // namespace liod::dataset
