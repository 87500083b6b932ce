/// @file calibration.cpp
/// Velodyne calibration: ros-drivers YAML parsing and the built-in default tables
/// (drivers/FORMATS.md §1.3). Rings: lasers sorted by vertical angle ascending.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <numbers>
#include <numeric>
#include <sstream>

#include "liod/drivers/velodyne/velodyne.hpp"

namespace liod::drivers::velodyne {
namespace {

constexpr double kRadPerDeg = std::numbers::pi / 180.0;

// Vertical angles [deg] by laser id (drivers/FORMATS.md §1.3).
constexpr std::array<double, 16> kVlp16VertDeg = {-15, 1, -13, 3,  -11, 5,  -9, 7,
                                                  -7,  9, -5,  11, -3,  13, -1, 15};
constexpr std::array<double, 32> kVlp32cVertDeg = {
    -25.0,  -1.0,   -1.667, -15.639, -11.31, 0.0,    -0.667, -8.843, -7.254, 0.333,  -0.333,
    -6.148, -5.333, 1.333,  0.667,   -4.0,   -4.667, 1.667,  1.0,    -3.667, -3.333, 3.333,
    2.333,  -2.667, -3.0,   7.0,     4.667,  -2.333, -2.0,   15.0,   10.333, -1.333};
constexpr std::array<double, 32> kVlp32cRotDeg = {
    -1.4, 4.2, -1.4, 1.4, -1.4, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4, 1.4, -4.2, 1.4, -4.2, 1.4,
    -1.4, 4.2, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4, -1.4, 1.4, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4};
constexpr std::array<double, 32> kHdl32eVertDeg = {
    -30.67, -9.33,  -29.33, -8.00,  -28.00, -6.67,  -26.67, -5.33,  -25.33, -4.00,  -24.00,
    -2.67,  -22.67, -1.33,  -21.33, 0.00,   -20.00, 1.33,   -18.67, 2.67,   -17.33, 4.00,
    -16.00, 5.33,   -14.67, 6.67,   -13.33, 8.00,   -12.00, 9.33,   -10.67, 10.67};

void assign_rings(Calibration& calibration) {
  std::vector<std::size_t> order(calibration.lasers.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return calibration.lasers[a].vert_correction_rad < calibration.lasers[b].vert_correction_rad;
  });
  for (std::size_t rank = 0; rank < order.size(); ++rank) {
    calibration.lasers[order[rank]].ring = static_cast<std::uint16_t>(rank);
  }
}

template <std::size_t N>
Calibration from_tables(const std::array<double, N>& vert_deg, const double* rot_deg,
                        double resolution_m) {
  Calibration calibration;
  calibration.distance_resolution_m = resolution_m;
  calibration.lasers.resize(N);
  for (std::size_t i = 0; i < N; ++i) {
    LaserCalibration& laser = calibration.lasers[i];
    laser.laser_id = static_cast<int>(i);
    laser.vert_correction_rad = vert_deg[i] * kRadPerDeg;
    laser.rot_correction_rad = rot_deg != nullptr ? rot_deg[i] * kRadPerDeg : 0.0;
  }
  assign_rings(calibration);
  return calibration;
}

std::string where(std::string_view source, const std::string& key) {
  std::string s(source);
  s += ": ";
  s += key;
  return s;
}

}  // namespace

std::uint8_t product_id(Model model) {
  switch (model) {
    case Model::kVlp16:
      return 0x22;
    case Model::kVlp32c:
      return 0x28;
    case Model::kHdl32e:
      return 0x21;
  }
  return 0;
}

std::string_view to_string(Model model) {
  switch (model) {
    case Model::kVlp16:
      return "VLP-16";
    case Model::kVlp32c:
      return "VLP-32C";
    case Model::kHdl32e:
      return "HDL-32E";
  }
  return "?";
}

std::string_view product_name(std::uint8_t id) {
  switch (id) {
    case 0x21:
      return "HDL-32E";
    case 0x22:
      return "VLP-16";
    case 0x23:
      return "VLP-32A/B";
    case 0x24:
      return "Puck Hi-Res";
    case 0x28:
      return "VLP-32C";
    case 0x31:
      return "Velarray";
    case 0x63:
    case 0xA1:
      return "VLS-128";
    default:
      return "";
  }
}

Calibration default_calibration(Model model) {
  switch (model) {
    case Model::kVlp16:
      return from_tables(kVlp16VertDeg, nullptr, 0.002);
    case Model::kVlp32c:
      return from_tables(kVlp32cVertDeg, kVlp32cRotDeg.data(), 0.004);
    case Model::kHdl32e:
      return from_tables(kHdl32eVertDeg, nullptr, 0.002);
  }
  return {};
}

std::expected<Calibration, std::string> parse_calibration_yaml(std::string_view text,
                                                               std::string_view source) {
  YAML::Node root;
  try {
    root = YAML::Load(std::string(text));
  } catch (const YAML::Exception& e) {
    return std::unexpected(where(source, "YAML syntax error: ") + e.what());
  }
  if (!root.IsMap()) return std::unexpected(where(source, "top level is not a map"));
  const YAML::Node lasers = root["lasers"];
  if (!lasers || !lasers.IsSequence() || lasers.size() == 0) {
    return std::unexpected(where(source, "key 'lasers' missing or not a non-empty list"));
  }
  Calibration calibration;
  try {
    if (const YAML::Node res = root["distance_resolution"]) {
      calibration.distance_resolution_m = res.as<double>();
      if (!(calibration.distance_resolution_m > 0.0 && calibration.distance_resolution_m < 1.0)) {
        return std::unexpected(where(source, "distance_resolution: must be in (0, 1) m, got ") +
                               res.as<std::string>());
      }
    }
  } catch (const YAML::Exception&) {
    return std::unexpected(where(source, "distance_resolution: not a number"));
  }
  const std::size_t n = lasers.size();
  if (const YAML::Node num = root["num_lasers"]) {
    int declared = 0;
    try {
      declared = num.as<int>();
    } catch (const YAML::Exception&) {
      return std::unexpected(where(source, "num_lasers: not an integer"));
    }
    if (declared < 0 || static_cast<std::size_t>(declared) != n) {
      return std::unexpected(where(source, "num_lasers: ") + std::to_string(declared) +
                             " but 'lasers' has " + std::to_string(n) + " entries");
    }
  }
  calibration.lasers.resize(n);
  std::vector<bool> seen(n, false);
  for (std::size_t i = 0; i < n; ++i) {
    const YAML::Node entry = lasers[i];
    const std::string prefix = "lasers[" + std::to_string(i) + "]";
    if (!entry.IsMap()) return std::unexpected(where(source, prefix + ": not a map"));
    auto number = [&](const char* key, bool required,
                      double& out) -> std::expected<void, std::string> {
      const YAML::Node v = entry[key];
      if (!v) {
        if (required) {
          return std::unexpected(where(source, prefix + ": missing key '" + key + "'"));
        }
        return {};
      }
      try {
        out = v.as<double>();
      } catch (const YAML::Exception&) {
        return std::unexpected(where(source, prefix + "." + key + ": not a number"));
      }
      if (!std::isfinite(out)) {
        return std::unexpected(where(source, prefix + "." + key + ": not finite"));
      }
      return {};
    };
    double id = 0.0;
    LaserCalibration laser;
    for (auto r :
         {number("laser_id", true, id), number("rot_correction", true, laser.rot_correction_rad),
          number("vert_correction", true, laser.vert_correction_rad),
          number("dist_correction", false, laser.dist_correction_m),
          number("vert_offset_correction", false, laser.vert_offset_m),
          number("horiz_offset_correction", false, laser.horiz_offset_m)}) {
      if (!r) return std::unexpected(r.error());
    }
    if (id < 0.0 || id >= static_cast<double>(n) || id != std::floor(id)) {
      return std::unexpected(where(source, prefix + ".laser_id: ") + std::to_string(id) +
                             " outside [0, " + std::to_string(n) + ")");
    }
    const auto slot = static_cast<std::size_t>(id);
    if (seen[slot]) {
      return std::unexpected(where(source, prefix + ".laser_id: duplicate id ") +
                             std::to_string(slot));
    }
    seen[slot] = true;
    laser.laser_id = static_cast<int>(slot);
    calibration.lasers[slot] = laser;
  }
  assign_rings(calibration);
  return calibration;
}

std::expected<Calibration, std::string> load_calibration_yaml(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::unexpected(path + ": cannot open calibration file");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return parse_calibration_yaml(buffer.str(), path);
}

}  // namespace liod::drivers::velodyne
