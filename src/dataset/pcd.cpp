#include "liod/dataset/pcd.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

namespace liod::dataset {
namespace {

struct Field {
  std::string name;
  int size = 4;
  char type = 'F';
  int count = 1;
  std::size_t offset = 0;
};

double read_value(const char* p, const Field& f) {
  switch (f.type) {
    case 'F':
      if (f.size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      }
      if (f.size == 8) {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
      break;
    case 'U':
      if (f.size == 1) return static_cast<unsigned char>(*p);
      if (f.size == 2) {
        std::uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      if (f.size == 4) {
        std::uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      break;
    case 'I':
      if (f.size == 1) return static_cast<signed char>(*p);
      if (f.size == 2) {
        std::int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      if (f.size == 4) {
        std::int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      }
      break;
    default:
      break;
  }
  return 0.0;
}

std::string err(const std::filesystem::path& path, const std::string& what) {
  return path.string() + ": " + what;
}

}  // namespace

std::expected<void, std::string> write_pcd(const std::filesystem::path& path,
                                           const LidarScan& scan) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return std::unexpected(err(path, "cannot open for writing"));
  const std::size_t n = scan.points.size();
  out << "# .PCD v0.7 - Point Cloud Data file format (liod)\n"
      << "VERSION 0.7\nFIELDS x y z intensity t ring\nSIZE 4 4 4 4 8 2\nTYPE F F F F F U\n"
      << "COUNT 1 1 1 1 1 1\nWIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n
      << "\nDATA binary\n";
  constexpr std::size_t kStride = 26;
  std::vector<char> buf(n * kStride);
  for (std::size_t i = 0; i < n; ++i) {
    const LidarPoint& p = scan.points[i];
    char* d = buf.data() + i * kStride;
    const double t = static_cast<double>(p.offset_ns) * 1e-9;
    std::memcpy(d + 0, &p.x, 4);
    std::memcpy(d + 4, &p.y, 4);
    std::memcpy(d + 8, &p.z, 4);
    std::memcpy(d + 12, &p.intensity, 4);
    std::memcpy(d + 16, &t, 8);
    std::memcpy(d + 24, &p.ring, 2);
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  if (!out) return std::unexpected(err(path, "write failed"));
  return {};
}

std::expected<LidarScan, std::string> read_pcd(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::unexpected(err(path, "cannot open"));
  std::vector<Field> fields;
  std::size_t points = 0;
  std::size_t width = 0;
  std::size_t height = 1;
  bool have_points = false;
  std::string data_kind;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key == "FIELDS") {
      std::string name;
      while (ls >> name) fields.push_back(Field{name});
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      for (Field& f : fields) {
        if (key == "SIZE") {
          ls >> f.size;
        } else if (key == "TYPE") {
          ls >> f.type;
        } else {
          ls >> f.count;
        }
      }
      if (!ls) return std::unexpected(err(path, key + " does not list every field"));
    } else if (key == "WIDTH") {
      ls >> width;
    } else if (key == "HEIGHT") {
      ls >> height;
    } else if (key == "POINTS") {
      ls >> points;
      have_points = true;
    } else if (key == "DATA") {
      ls >> data_kind;
      break;
    }
  }
  if (data_kind.empty()) return std::unexpected(err(path, "no DATA line: not a PCD file"));
  if (!have_points) points = width * height;
  std::size_t stride = 0;
  for (Field& f : fields) {
    if (f.size != 1 && f.size != 2 && f.size != 4 && f.size != 8) {
      return std::unexpected(
          err(path, "field '" + f.name + "' has unsupported SIZE " + std::to_string(f.size)));
    }
    f.offset = stride;
    stride += static_cast<std::size_t>(f.size) * static_cast<std::size_t>(std::max(f.count, 1));
  }
  auto find = [&](std::initializer_list<const char*> names) -> const Field* {
    for (const char* nm : names) {
      for (const Field& f : fields) {
        if (f.name == nm) return &f;
      }
    }
    return nullptr;
  };
  const Field* fx = find({"x"});
  const Field* fy = find({"y"});
  const Field* fz = find({"z"});
  if (fx == nullptr || fy == nullptr || fz == nullptr) {
    return std::unexpected(err(path, "needs fields x y z"));
  }
  const Field* fi = find({"intensity", "reflectivity"});
  const Field* ft = find({"t", "time", "timestamp"});
  const Field* fr = find({"ring"});

  LidarScan scan;
  scan.points.resize(points);
  auto fill = [&](std::size_t i, const std::vector<double>& values) {
    LidarPoint& p = scan.points[i];
    auto val = [&](const Field* f) { return values[static_cast<std::size_t>(f - fields.data())]; };
    p.x = static_cast<float>(val(fx));
    p.y = static_cast<float>(val(fy));
    p.z = static_cast<float>(val(fz));
    if (fi != nullptr) p.intensity = static_cast<float>(val(fi));
    if (ft != nullptr) {
      const double t = val(ft);
      p.offset_ns = t > 0.0 ? static_cast<std::uint32_t>(std::llround(t * 1e9)) : 0U;
    }
    if (fr != nullptr) p.ring = static_cast<std::uint16_t>(val(fr));
  };
  std::vector<double> values(fields.size());
  if (data_kind == "binary") {
    std::vector<char> buf(points * stride);
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (static_cast<std::size_t>(in.gcount()) != buf.size()) {
      return std::unexpected(err(path, "truncated: expected " + std::to_string(points) +
                                           " points of " + std::to_string(stride) + " bytes"));
    }
    for (std::size_t i = 0; i < points; ++i) {
      const char* d = buf.data() + i * stride;
      for (std::size_t f = 0; f < fields.size(); ++f)
        values[f] = read_value(d + fields[f].offset, fields[f]);
      fill(i, values);
    }
  } else if (data_kind == "ascii") {
    for (std::size_t i = 0; i < points; ++i) {
      for (std::size_t f = 0; f < fields.size(); ++f) {
        for (int c = 0; c < std::max(fields[f].count, 1); ++c) {
          double v = 0.0;
          if (!(in >> v)) {
            return std::unexpected(err(path, "truncated ASCII data at point " + std::to_string(i)));
          }
          if (c == 0) values[f] = v;
        }
      }
      fill(i, values);
    }
  } else {
    return std::unexpected(err(path, "DATA " + data_kind + " is not supported (binary or ascii)"));
  }
  for (const LidarPoint& p : scan.points) {
    scan.end_ns = std::max<StampNs>(scan.end_ns, p.offset_ns);
  }
  return scan;
}

}  // namespace liod::dataset
