#include "liod/sim/lidar_model.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <numeric>

namespace liod::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Ouster OS1-64 beam intrinsics (degrees) of a production unit, from its sensor metadata
// (beam_intrinsics.beam_altitude_angles / beam_azimuth_angles, firmware 2.1.2,
// lidar_origin_to_beam_origin_mm = 12.163).
constexpr std::array<double, 64> kOs1_64Altitude = {
    16.729, 16.118,  15.543,  14.995,  14.526, 13.937,  13.381,  12.837,  12.378,  11.801,  11.251,
    10.704, 10.251,  9.693,   9.138,   8.603,  8.149,   7.594,   7.049,   6.513,   6.056,   5.504,
    4.961,  4.419,   3.967,   3.424,   2.881,  2.328,   1.88,    1.337,   0.787,   0.239,   -0.205,
    -0.756, -1.39,   -1.854,  -2.3,    -2.839, -3.386,  -3.935,  -4.391,  -4.929,  -5.472,  -6.028,
    -6.471, -7.02,   -7.563,  -8.116,  -8.572, -9.112,  -9.66,   -10.227, -10.687, -11.226, -11.777,
    -12.35, -12.807, -13.347, -13.902, -14.49, -14.968, -15.504, -16.078, -16.679};
constexpr std::array<double, 64> kOs1_64Azimuth = {
    3.073,  0.904,  -1.261, -3.384, 3.048,  0.9,    -1.235, -3.335, 3.029,  0.915,  -1.2,
    -3.301, 3.026,  0.921,  -1.179, -3.268, 3.032,  0.933,  -1.156, -3.23,  3.028,  0.953,
    -1.131, -3.209, 3.059,  0.976,  -1.112, -3.182, 3.071,  0.99,   -1.087, -3.155, 3.097,
    1.014,  -1.103, -3.133, 3.118,  1.035,  -1.039, -3.116, 3.144,  1.061,  -1.013, -3.101,
    3.178,  1.092,  -0.993, -3.089, 3.217,  1.125,  -0.972, -3.072, 3.265,  1.159,  -0.949,
    -3.066, 3.321,  1.204,  -0.921, -3.055, 3.381,  1.252,  -0.898, -3.071};
constexpr double kOs1_64BeamOriginMm = 12.163;

// Ouster OS1-128 beam intrinsics (degrees) of a production unit (firmware 2.3.1,
// lidar_origin_to_beam_origin_mm = 15.806).
constexpr std::array<double, 128> kOs1_128Altitude = {
    21.34,  21.03,  20.72,  20.41,  20.08,  19.78,  19.48,  19.17,  18.83,  18.51,  18.21,  17.88,
    17.56,  17.23,  16.92,  16.59,  16.26,  15.94,  15.61,  15.28,  14.93,  14.6,   14.27,  13.95,
    13.61,  13.26,  12.94,  12.6,   12.26,  11.91,  11.58,  11.24,  10.89,  10.55,  10.21,  9.88,
    9.52,   9.18,   8.83,   8.5,    8.14,   7.78,   7.46,   7.11,   6.75,   6.39,   6.05,   5.7,
    5.33,   4.99,   4.64,   4.29,   3.94,   3.59,   3.24,   2.88,   2.52,   2.18,   1.81,   1.48,
    1.11,   0.76,   0.4,    0.05,   -0.3,   -0.67,  -1.01,  -1.37,  -1.75,  -2.08,  -2.43,  -2.79,
    -3.15,  -3.5,   -3.86,  -4.2,   -4.56,  -4.9,   -5.27,  -5.6,   -5.96,  -6.32,  -6.68,  -7.0,
    -7.38,  -7.71,  -8.05,  -8.41,  -8.77,  -9.11,  -9.45,  -9.79,  -10.16, -10.49, -10.83, -11.18,
    -11.54, -11.86, -12.2,  -12.55, -12.91, -13.24, -13.58, -13.89, -14.26, -14.58, -14.89, -15.21,
    -15.6,  -15.89, -16.22, -16.54, -16.88, -17.21, -17.52, -17.85, -18.2,  -18.5,  -18.82, -19.14,
    -19.47, -19.78, -20.09, -20.38, -20.72, -21.03, -21.33, -21.62};
constexpr std::array<double, 128> kOs1_128Azimuth = {
    4.27,  1.43,  -1.39, -4.23, 4.26,  1.45,  -1.38, -4.22, 4.28,  1.43,  -1.39, -4.24, 4.27,
    1.44,  -1.4,  -4.22, 4.28,  1.45,  -1.39, -4.23, 4.26,  1.44,  -1.4,  -4.23, 4.27,  1.43,
    -1.39, -4.23, 4.26,  1.43,  -1.4,  -4.24, 4.26,  1.44,  -1.4,  -4.23, 4.28,  1.43,  -1.4,
    -4.24, 4.26,  1.42,  -1.39, -4.24, 4.27,  1.43,  -1.42, -4.25, 4.26,  1.43,  -1.42, -4.25,
    4.28,  1.43,  -1.42, -4.25, 4.26,  1.43,  -1.44, -4.25, 4.27,  1.43,  -1.43, -4.26, 4.27,
    1.42,  -1.43, -4.26, 4.25,  1.42,  -1.43, -4.28, 4.25,  1.42,  -1.45, -4.28, 4.26,  1.42,
    -1.44, -4.26, 4.26,  1.4,   -1.46, -4.27, 4.24,  1.41,  -1.43, -4.28, 4.26,  1.4,   -1.44,
    -4.28, 4.22,  1.4,   -1.43, -4.29, 4.25,  1.41,  -1.45, -4.29, 4.24,  1.4,   -1.46, -4.28,
    4.24,  1.4,   -1.44, -4.28, 4.22,  1.41,  -1.45, -4.28, 4.25,  1.39,  -1.45, -4.29, 4.23,
    1.4,   -1.45, -4.3,  4.22,  1.39,  -1.47, -4.29, 4.22,  1.38,  -1.47, -4.3};
constexpr double kOs1_128BeamOriginMm = 15.806;

// Velodyne vertical angles (degrees) by data slot, from the manufacturers' default calibrations
// (VLP-16 and HDL-32E manuals; VLP-32C VeloView calibration, with its per-laser rot_correction).
constexpr std::array<double, 16> kVlp16Elevation = {-15, 1, -13, 3,  -11, 5,  -9, 7,
                                                    -7,  9, -5,  11, -3,  13, -1, 15};
constexpr std::array<double, 32> kVlp32cElevation = {
    -25.0,  -1.0,   -1.667, -15.639, -11.31, 0.0,    -0.667, -8.843, -7.254, 0.333,  -0.333,
    -6.148, -5.333, 1.333,  0.667,   -4.0,   -4.667, 1.667,  1.0,    -3.667, -3.333, 3.333,
    2.333,  -2.667, -3.0,   7.0,     4.667,  -2.333, -2.0,   15.0,   10.333, -1.333};
constexpr std::array<double, 32> kVlp32cRotCorrection = {
    -1.4, 4.2, -1.4, 1.4, -1.4, 1.4, -4.2, 1.4, -1.4, 4.2, -1.4, 1.4, -4.2, 1.4, -4.2, 1.4,
    -1.4, 4.2, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4, -1.4, 1.4, -1.4, 4.2, -4.2, 1.4, -1.4, 1.4};
constexpr std::array<double, 32> kHdl32eElevation = {
    -30.67, -9.33,  -29.33, -8.00,  -28.00, -6.67,  -26.67, -5.33,  -25.33, -4.00,  -24.00,
    -2.67,  -22.67, -1.33,  -21.33, 0.00,   -20.00, 1.33,   -18.67, 2.67,   -17.33, 4.00,
    -16.00, 5.33,   -14.67, 6.67,   -13.33, 8.00,   -12.00, 9.33,   -10.67, 10.67};

void assign_rings(LidarModel& m) {
  std::vector<std::size_t> order(m.beams.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return m.beams[a].elevation_rad < m.beams[b].elevation_rad;
  });
  m.ring_of_beam.assign(m.beams.size(), 0);
  for (std::size_t r = 0; r < order.size(); ++r) {
    m.ring_of_beam[order[r]] = static_cast<std::uint16_t>(r);
  }
}

template <std::size_t N>
void make_ouster(const std::array<double, N>& altitude, const std::array<double, N>& azimuth,
                 double origin_mm, int columns, double fps, LidarModel& m) {
  m.pattern = LidarPattern::kSpinning;
  m.frame_rate_hz = fps;
  m.groups_per_sweep = columns;
  m.group_period_ns = 1e9 / (fps * columns);
  m.clockwise = true;  // encoder angle theta_e = 2 pi - v 2 pi / W decreases with measurement id v
  m.beam_origin_offset_m = origin_mm * 1e-3;
  m.min_range_m = 0.3;
  m.max_range_m = 120.0;
  m.range_resolution_m = 0.001;
  m.range_sigma_m = 0.015;
  m.beams.clear();
  for (std::size_t i = 0; i < N; ++i) {
    // theta_a = -beam_azimuth_angles[u] (Ouster range-to-XYZ definition), counter-clockwise.
    m.beams.push_back(Beam{altitude[i] * kDeg, -azimuth[i] * kDeg, 0});
  }
  // Default lidar_to_sensor_transform: diag(-1, -1, 1), translation (0, 0, 36.18 mm).
  m.T_output_internal = Eigen::Isometry3d::Identity();
  m.T_output_internal.linear() = Eigen::Vector3d(-1.0, -1.0, 1.0).asDiagonal();
  m.T_output_internal.translation() = Eigen::Vector3d(0.0, 0.0, 0.03618);
  assign_rings(m);
}

bool parse_ouster_mode(std::string_view mode, int& columns, double& fps) {
  if (mode.empty()) mode = "1024x10";
  const auto x = mode.find('x');
  if (x == std::string_view::npos) return false;
  int c = 0;
  int f = 0;
  const auto r1 = std::from_chars(mode.data(), mode.data() + x, c);
  const auto r2 = std::from_chars(mode.data() + x + 1, mode.data() + mode.size(), f);
  if (r1.ec != std::errc() || r2.ec != std::errc() || r1.ptr != mode.data() + x ||
      r2.ptr != mode.data() + mode.size()) {
    return false;
  }
  const bool ok =
      (f == 10 && (c == 512 || c == 1024 || c == 2048)) || (f == 20 && (c == 512 || c == 1024));
  if (!ok) return false;
  columns = c;
  fps = f;
  return true;
}

bool parse_velodyne_rate(std::string_view mode, double& hz) {
  if (mode.empty()) {
    hz = 10.0;
    return true;
  }
  double v = 0.0;
  std::string_view num = mode;
  bool rpm = false;
  if (num.size() > 3 && num.substr(num.size() - 3) == "rpm") {
    num.remove_suffix(3);
    rpm = true;
  } else if (num.size() > 2 && num.substr(num.size() - 2) == "hz") {
    num.remove_suffix(2);
  }
  const auto r = std::from_chars(num.data(), num.data() + num.size(), v);
  if (r.ec != std::errc() || r.ptr != num.data() + num.size()) return false;
  if (rpm) v /= 60.0;
  if (v < 5.0 - 1e-9 || v > 20.0 + 1e-9) return false;  // 300 - 1200 rpm
  hz = v;
  return true;
}

template <std::size_t N>
void make_velodyne(const std::array<double, N>& elevation, const double* rot_correction,
                   double group_period_ns, double firing_ns, bool pairs, double hz, LidarModel& m) {
  m.pattern = LidarPattern::kSpinning;
  m.frame_rate_hz = hz;
  m.groups_per_sweep = 0;  // sweeps are cut at the azimuth wrap
  m.group_period_ns = group_period_ns;
  m.clockwise = true;
  m.beam_origin_offset_m = 0.0;
  m.range_resolution_m = 0.002;  // 2 mm distance resolution of the data packet
  m.range_sigma_m = 0.015;
  m.beams.clear();
  for (std::size_t j = 0; j < N; ++j) {
    const double slot = pairs ? static_cast<double>(j / 2) : static_cast<double>(j);
    // Decoders use alpha' = alpha - rot_correction with alpha clockwise, i.e. a counter-clockwise
    // offset of +rot_correction.
    const double rot = rot_correction != nullptr ? rot_correction[j] * kDeg : 0.0;
    m.beams.push_back(
        Beam{elevation[j] * kDeg, rot, static_cast<std::uint32_t>(std::llround(slot * firing_ns))});
  }
  m.T_output_internal = Eigen::Isometry3d::Identity();
  assign_rings(m);
}

}  // namespace

std::vector<std::string> lidar_model_names() {
  return {"OS1-64", "OS1-128", "VLP-16", "VLP-32C", "HDL-32E", "Mid-360"};
}

bool make_lidar_model(std::string_view name, std::string_view mode, LidarModel& out,
                      std::string& error) {
  LidarModel m;
  m.name = std::string(name);
  if (name == "OS1-64" || name == "OS1-128") {
    int columns = 0;
    double fps = 0.0;
    if (!parse_ouster_mode(mode, columns, fps)) {
      error = "lidar mode '" + std::string(mode) + "' for " + std::string(name) +
              ": allowed 512x10, 1024x10, 2048x10, 512x20, 1024x20";
      return false;
    }
    if (name == "OS1-64") {
      make_ouster(kOs1_64Altitude, kOs1_64Azimuth, kOs1_64BeamOriginMm, columns, fps, m);
    } else {
      make_ouster(kOs1_128Altitude, kOs1_128Azimuth, kOs1_128BeamOriginMm, columns, fps, m);
    }
  } else if (name == "VLP-16" || name == "VLP-32C" || name == "HDL-32E") {
    double hz = 0.0;
    if (!parse_velodyne_rate(mode, hz)) {
      error = "lidar mode '" + std::string(mode) + "' for " + std::string(name) +
              ": allowed a rotation rate of 5 - 20 (Hz) or 300rpm - 1200rpm";
      return false;
    }
    if (name == "VLP-16") {
      // 16 firings of 2.304 us + 18.43 us recharge = 55.296 us; two sequences per data block.
      make_velodyne(kVlp16Elevation, nullptr, 55296.0, 2304.0, false, hz, m);
      m.min_range_m = 0.5;
      m.max_range_m = 100.0;
    } else if (name == "VLP-32C") {
      // Lasers fire in pairs, 2.304 us apart; one sequence per block (55.296 us).
      make_velodyne(kVlp32cElevation, kVlp32cRotCorrection.data(), 55296.0, 2304.0, true, hz, m);
      m.min_range_m = 0.5;
      m.max_range_m = 200.0;
    } else {
      // 32 firings of 1.152 us + 9.216 us recharge = 46.08 us.
      make_velodyne(kHdl32eElevation, nullptr, 46080.0, 1152.0, false, hz, m);
      m.min_range_m = 1.0;
      m.max_range_m = 100.0;
    }
  } else if (name == "Mid-360") {
    if (!mode.empty() && mode != "10" && mode != "10hz") {
      error = "lidar mode '" + std::string(mode) + "' for Mid-360: allowed 10 (Hz)";
      return false;
    }
    m.pattern = LidarPattern::kLivox;
    m.frame_rate_hz = 10.0;
    m.points_per_second = 200'000.0;
    m.lines = 4;
    m.fov_min_elevation_rad = -7.0 * kDeg;
    m.fov_max_elevation_rad = 52.0 * kDeg;
    m.min_range_m = 0.1;
    m.max_range_m = 40.0;
    m.range_resolution_m = 0.001;
    m.range_sigma_m = 0.01;
  } else {
    error = "unknown lidar '" + std::string(name) +
            "': allowed OS1-64, OS1-128, VLP-16, VLP-32C, HDL-32E, Mid-360";
    return false;
  }
  out = std::move(m);
  return true;
}

}  // namespace liod::sim
