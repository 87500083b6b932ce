#include "liod/dataset/map_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>

#include "liod/dataset/pcd.hpp"

namespace liod::dataset {
namespace {

/// Bytes per point: x y z intensity, float32 each.
constexpr std::uint64_t kStride = 16;
/// Largest tile index magnitude (tiles beyond are clamped: points a million tiles out).
constexpr double kMaxTileIndex = 1e6;
/// Prefix of the temporary files of an atomic write, after the target's name.
constexpr const char* kTempInfix = ".tmp-";

std::string err(const std::filesystem::path& path, const std::string& what) {
  return path.string() + ": " + what;
}

std::string errno_text() {
  return std::strerror(errno);
}

/// Writes all of `data` to `fd`.
bool write_all(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= static_cast<std::size_t>(n);
  }
  return true;
}

/// ".NAME.tmp-": the name prefix of the temporary files of writes of `path`.
std::string temp_prefix(const std::filesystem::path& path) {
  std::string prefix(".");
  prefix.append(path.filename().string());
  prefix.append(kTempInfix);
  return prefix;
}

/// Removes temporary files an interrupted earlier write of `path` left behind.
void remove_stale_temporaries(const std::filesystem::path& path) {
  const std::string prefix = temp_prefix(path);
  std::error_code ec;
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.starts_with(prefix)) std::filesystem::remove(entry.path(), ec);
  }
}

std::string header(const MapFileInfo& info, const std::vector<MapTile>& tiles, std::size_t n) {
  std::ostringstream h;
  h.precision(17);
  const Eigen::Quaterniond q(info.origin.rotation());
  const Eigen::Vector3d t = info.origin.translation();
  h << "# .PCD v0.7 - Point Cloud Data file format (liod map)\n"
    << "# liod map 1\n"
    << "# liod frame " << info.frame << "\n"
    << "# liod origin " << t.x() << " " << t.y() << " " << t.z() << " " << q.x() << " " << q.y()
    << " " << q.z() << " " << q.w() << "\n"
    << "# liod version " << info.liod_version << "\n"
    << "# liod tile_side " << info.tile_side_m << "\n"
    << "# liod tiles " << tiles.size() << "\n";
  for (const MapTile& tile : tiles) {
    h << "# liod tile " << tile.ix << " " << tile.iy << " " << tile.first << " " << tile.count
      << "\n";
  }
  h << "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH " << n
    << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  return h.str();
}

}  // namespace

std::pair<std::int32_t, std::int32_t> map_tile_of(const Eigen::Vector3f& p, double tile_side_m) {
  const auto index = [&](float v) {
    return static_cast<std::int32_t>(std::clamp(std::floor(static_cast<double>(v) / tile_side_m),
                                                -kMaxTileIndex, kMaxTileIndex));
  };
  return {index(p.x()), index(p.y())};
}

std::expected<void, std::string> write_map(const std::filesystem::path& path,
                                           std::span<const Eigen::Vector3f> points,
                                           const MapFileInfo& info) {
  if (!(info.tile_side_m > 0.0) || !std::isfinite(info.tile_side_m)) {
    return std::unexpected(
        err(path, "tile side must be > 0, got " + std::to_string(info.tile_side_m)));
  }
  if (info.frame.empty() || info.frame.find_first_of(" \n\t") != std::string::npos) {
    return std::unexpected(err(path, "frame name must be one word, got '" + info.frame + "'"));
  }
  // Points ordered by tile (stable: the map's own order within a tile).
  struct Keyed {
    std::int32_t ix;
    std::int32_t iy;
    std::uint32_t index;
  };
  std::vector<Keyed> keyed;
  keyed.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const auto [ix, iy] = map_tile_of(points[i], info.tile_side_m);
    keyed.push_back({ix, iy, static_cast<std::uint32_t>(i)});
  }
  std::stable_sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) {
    return a.ix != b.ix ? a.ix < b.ix : a.iy < b.iy;
  });
  std::vector<MapTile> tiles;
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    if (tiles.empty() || tiles.back().ix != keyed[i].ix || tiles.back().iy != keyed[i].iy) {
      tiles.push_back({keyed[i].ix, keyed[i].iy, i, 0});
    }
    ++tiles.back().count;
  }
  const std::string head = header(info, tiles, keyed.size());
  std::vector<char> data(keyed.size() * kStride);
  const float zero = 0.0F;
  for (std::size_t i = 0; i < keyed.size(); ++i) {
    const Eigen::Vector3f& p = points[keyed[i].index];
    char* d = data.data() + i * kStride;
    std::memcpy(d, p.data(), 12);
    std::memcpy(d + 12, &zero, 4);
  }

  remove_stale_temporaries(path);
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : ".";
  std::string tmp = (dir / temp_prefix(path)).string();
  tmp.append("XXXXXX");
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) return std::unexpected(err(path, "cannot create a temporary file: " + errno_text()));
  const auto fail = [&](const std::string& step) {
    const std::string why = errno_text();
    ::close(fd);
    ::unlink(tmp.c_str());
    return std::unexpected(err(path, step + ": " + why));
  };
  if (::fchmod(fd, 0644) != 0) return fail("chmod");
  if (!write_all(fd, head.data(), head.size()) || !write_all(fd, data.data(), data.size())) {
    return fail("write");
  }
  if (::fsync(fd) != 0) return fail("fsync");
  if (::close(fd) != 0) {
    ::unlink(tmp.c_str());
    return std::unexpected(err(path, "close: " + errno_text()));
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = errno_text();
    ::unlink(tmp.c_str());
    return std::unexpected(err(path, "rename: " + why));
  }
  // The rename itself made durable.
  if (const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC); dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
  return {};
}

std::expected<MapFileIndex, std::string> read_map_index(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::unexpected(err(path, "cannot open"));
  MapFileIndex index;
  std::uint64_t tiles_declared = 0;
  std::string fields;
  std::string sizes;
  std::string types;
  std::string data_kind;
  std::uint64_t width = 0;
  std::uint64_t height = 1;
  bool have_points = false;
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "#") {
      std::string tag;
      std::string what;
      ls >> tag >> what;
      if (tag != "liod") continue;
      if (what == "map") {
        index.liod_map = true;
      } else if (what == "frame") {
        ls >> index.info.frame;
      } else if (what == "origin") {
        double v[7];
        for (double& x : v) ls >> x;
        if (!ls) return std::unexpected(err(path, "bad '# liod origin' line"));
        index.info.origin = Eigen::Isometry3d::Identity();
        index.info.origin.translate(Eigen::Vector3d(v[0], v[1], v[2]));
        index.info.origin.rotate(Eigen::Quaterniond(v[6], v[3], v[4], v[5]).normalized());
      } else if (what == "version") {
        ls >> index.info.liod_version;
      } else if (what == "tile_side") {
        ls >> index.info.tile_side_m;
      } else if (what == "tiles") {
        ls >> tiles_declared;
        index.tiles.reserve(
            static_cast<std::size_t>(std::min<std::uint64_t>(tiles_declared, 1U << 20)));
      } else if (what == "tile") {
        MapTile t;
        ls >> t.ix >> t.iy >> t.first >> t.count;
        if (!ls) return std::unexpected(err(path, "bad '# liod tile' line: " + line));
        index.tiles.push_back(t);
      }
      continue;
    }
    if (key.empty() || key[0] == '#') continue;
    std::string rest;
    std::getline(ls >> std::ws, rest);
    const auto count = [&](std::uint64_t& v) {
      std::istringstream cs(rest);
      if (!(cs >> v)) return false;
      return true;
    };
    if (key == "FIELDS") {
      fields = rest;
    } else if (key == "SIZE") {
      sizes = rest;
    } else if (key == "TYPE") {
      types = rest;
    } else if ((key == "WIDTH" && !count(width)) || (key == "HEIGHT" && !count(height))) {
      return std::unexpected(err(path, "bad " + key + " line: " + line));
    } else if (key == "POINTS") {
      if (!count(index.points)) return std::unexpected(err(path, "bad POINTS line: " + line));
      have_points = true;
    } else if (key == "DATA") {
      data_kind = rest;
      break;
    }
  }
  if (data_kind.empty()) return std::unexpected(err(path, "no DATA line: not a PCD file"));
  if (!have_points) index.points = width * height;
  index.data_offset = static_cast<std::uint64_t>(in.tellg());
  if (!index.liod_map) {
    index.tiles = {MapTile{0, 0, 0, index.points}};
    return index;
  }
  if (data_kind != "binary" || fields.rfind("x y z intensity", 0) != 0 ||
      sizes.rfind("4 4 4 4", 0) != 0 || types.rfind("F F F F", 0) != 0) {
    return std::unexpected(err(path, "a liod map must be binary x y z intensity float32"));
  }
  if (!(index.info.tile_side_m > 0.0)) {
    return std::unexpected(err(path, "bad tile side " + std::to_string(index.info.tile_side_m)));
  }
  if (index.tiles.size() != tiles_declared) {
    return std::unexpected(err(path, "header lists " + std::to_string(index.tiles.size()) +
                                         " tiles, declares " + std::to_string(tiles_declared)));
  }
  std::uint64_t next = 0;
  for (const MapTile& t : index.tiles) {
    if (t.first != next)
      return std::unexpected(err(path, "tiles do not cover the points in order"));
    next += t.count;
  }
  if (next != index.points) {
    return std::unexpected(err(path, "tiles hold " + std::to_string(next) + " points, POINTS " +
                                         std::to_string(index.points)));
  }
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size < index.data_offset + index.points * kStride) {
    return std::unexpected(err(path, "truncated: expected " + std::to_string(index.points) +
                                         " points of " + std::to_string(kStride) + " bytes"));
  }
  return index;
}

std::expected<void, std::string> read_map_tiles(const std::filesystem::path& path,
                                                const MapFileIndex& index,
                                                const std::function<bool(const MapTile&)>& wanted,
                                                std::vector<Eigen::Vector3f>& out) {
  if (!index.liod_map) {
    if (index.tiles.empty() || !wanted(index.tiles.front())) return {};
    auto scan = read_pcd(path);
    if (!scan) return std::unexpected(scan.error());
    for (const LidarPoint& p : scan->points) {
      const Eigen::Vector3f q(p.x, p.y, p.z);
      if (q.allFinite()) out.push_back(q);
    }
    return {};
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::unexpected(err(path, "cannot open"));
  std::vector<char> buf;
  for (const MapTile& t : index.tiles) {
    if (t.count == 0 || !wanted(t)) continue;
    buf.resize(static_cast<std::size_t>(t.count * kStride));
    in.seekg(static_cast<std::streamoff>(index.data_offset + t.first * kStride));
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (static_cast<std::size_t>(in.gcount()) != buf.size()) {
      return std::unexpected(
          err(path, "truncated in tile " + std::to_string(t.ix) + " " + std::to_string(t.iy)));
    }
    for (std::uint64_t i = 0; i < t.count; ++i) {
      Eigen::Vector3f p;
      std::memcpy(p.data(), buf.data() + i * kStride, 12);
      out.push_back(p);
    }
  }
  return {};
}

std::expected<std::vector<Eigen::Vector3f>, std::string> read_map(
    const std::filesystem::path& path) {
  auto index = read_map_index(path);
  if (!index) return std::unexpected(index.error());
  std::vector<Eigen::Vector3f> out;
  out.reserve(static_cast<std::size_t>(std::min<std::uint64_t>(index->points, 1U << 26)));
  if (auto ok = read_map_tiles(
          path, *index, [](const MapTile&) { return true; }, out);
      !ok) {
    return std::unexpected(ok.error());
  }
  return out;
}

std::expected<PriorMapTiles, std::string> PriorMapTiles::open(const std::filesystem::path& path,
                                                              double radius_m) {
  if (!(radius_m > 0.0)) {
    return std::unexpected(err(path, "tile radius must be > 0, got " + std::to_string(radius_m)));
  }
  auto index = read_map_index(path);
  if (!index) return std::unexpected(index.error());
  return PriorMapTiles(path, std::move(*index), radius_m);
}

PriorMapTiles::PriorMapTiles(std::filesystem::path path, MapFileIndex index, double radius_m)
    : path_(std::move(path)),
      index_(std::move(index)),
      radius_m_(radius_m),
      loaded_(index_.tiles.size(), 0),
      edited_(index_.tiles.size(), 0) {}

double PriorMapTiles::distance(const MapTile& t, const Eigen::Vector3d& p) const {
  if (!index_.liod_map) return 0.0;  // another tool's PCD: one tile, always in range
  const double s = index_.info.tile_side_m;
  const double dx = std::max({t.ix * s - p.x(), 0.0, p.x() - (t.ix + 1) * s});
  const double dy = std::max({t.iy * s - p.y(), 0.0, p.y() - (t.iy + 1) * s});
  return std::hypot(dx, dy);
}

std::expected<void, std::string> PriorMapTiles::update(const Eigen::Vector3d& position,
                                                       std::vector<Eigen::Vector3f>& added,
                                                       std::vector<MapTile>& dropped) {
  added.clear();
  dropped.clear();
  dropped_i_.clear();
  edited_i_.clear();
  load_.assign(index_.tiles.size(), 0);
  bool any = false;
  const double keep_m = radius_m_ + (index_.liod_map ? index_.info.tile_side_m : 0.0);
  for (std::size_t i = 0; i < index_.tiles.size(); ++i) {
    const double d = distance(index_.tiles[i], position);
    if (loaded_[i] == 0 && d <= radius_m_) {
      if (edited_[i] != 0) {
        loaded_[i] = 1;  // the caller's points, not the file's
        edited_i_.push_back(i);
        continue;
      }
      load_[i] = 1;
      any = true;
    } else if (loaded_[i] != 0 && d > keep_m) {
      loaded_[i] = 0;
      dropped.push_back(index_.tiles[i]);
      dropped_i_.push_back(i);
    }
  }
  if (!any) return {};
  auto ok = read_map_tiles(
      path_, index_,
      [&](const MapTile& t) {
        return load_[static_cast<std::size_t>(&t - index_.tiles.data())] != 0;
      },
      added);
  if (!ok) return ok;
  for (std::size_t k = 0; k < load_.size(); ++k) loaded_[k] = loaded_[k] != 0 || load_[k] != 0;
  return {};
}

std::expected<void, std::string> PriorMapTiles::read_unloaded(
    std::vector<Eigen::Vector3f>& out) const {
  return read_map_tiles(
      path_, index_,
      [&](const MapTile& t) {
        const auto i = static_cast<std::size_t>(&t - index_.tiles.data());
        return loaded_[i] == 0 && edited_[i] == 0;
      },
      out);
}

std::size_t PriorMapTiles::loaded_tiles() const {
  return static_cast<std::size_t>(std::count(loaded_.begin(), loaded_.end(), 1));
}

std::uint64_t PriorMapTiles::loaded_points() const {
  std::uint64_t n = 0;
  for (std::size_t i = 0; i < loaded_.size(); ++i) {
    if (loaded_[i] != 0) n += index_.tiles[i].count;
  }
  return n;
}

}  // namespace liod::dataset
