/// @file model.cpp
/// Hesai packet layouts, model names, built-in correction tables, calibration validation and
/// point timing. Layout facts: drivers/FORMATS.md §4.1-§4.4 and the real captures (payload sizes
/// 1080 / 568 / 1198 / 1262 / 1072 bytes); firing times: the vendor firetime sheets of
/// HesaiLidar_SDK_2.0 `correction/firetime_correction/` (PandarXT-32, PandarXT-16, Pandar64,
/// Pandar40P, PandarQT), block offsets as in drivers/FORMATS.md §4.1/§4.2/§4.4.

#include <algorithm>
#include <cmath>
#include <numeric>

#include "liod/drivers/hesai/hesai.hpp"

namespace liod::drivers::hesai {
namespace {

// Tail bytes without the optional 4-byte UDP sequence.
constexpr std::size_t kTailXt = 24;
constexpr std::size_t kTailQt = 24;
constexpr std::size_t kTail64 = 22;
constexpr std::size_t kSequenceSize = 4;

constexpr PacketLayout make_layout(int channels, int blocks, std::size_t header,
                                   std::size_t block_prefix, std::size_t unit, std::size_t tail,
                                   double min_r, double max_r, double column_ns) {
  PacketLayout l;
  l.channels = channels;
  l.blocks = blocks;
  l.header_size = header;
  l.unit_size = unit;
  l.block_size = block_prefix + unit * static_cast<std::size_t>(channels);
  l.tail_size = tail;
  l.size_without_sequence = header + l.block_size * static_cast<std::size_t>(blocks) + tail;
  l.size_with_sequence = l.size_without_sequence + kSequenceSize;
  l.min_range_m = min_r;
  l.max_range_m = max_r;
  l.column_period_ns = column_ns;
  return l;
}

// Column periods at 600 rpm: XT 50 us, Pandar64/40P 55.56 us, QT64 500/3 us.
constexpr PacketLayout kXt32 = make_layout(32, 8, 12, 2, 4, kTailXt, 0.05, 120.0, 50000.0);
constexpr PacketLayout kXt16 = make_layout(16, 8, 12, 2, 4, kTailXt, 0.05, 120.0, 50000.0);
constexpr PacketLayout k64 = make_layout(64, 6, 8, 2, 3, kTail64, 0.3, 200.0, 55560.0);
constexpr PacketLayout k40p = make_layout(40, 10, 0, 4, 3, kTail64, 0.3, 200.0, 55560.0);
constexpr PacketLayout kQt64 = make_layout(64, 4, 12, 2, 4, kTailQt, 0.1, 60.0, 500000.0 / 3.0);

constexpr std::array<double, 64> kPandar64FiretimeUs = {
    -23.18,  -21.876, -20.572, -19.268, -17.964, -16.66,  -11.444, -46.796, -7.532,  -36.956,
    -50.732, -54.668, -40.892, -44.828, -31.052, -34.988, -48.764, -52.7,   -38.924, -42.86,
    -29.084, -33.02,  -46.796, -25.148, -36.956, -50.732, -27.116, -40.892, -44.828, -31.052,
    -34.988, -48.764, -25.148, -38.924, -42.86,  -29.084, -33.02,  -52.7,   -6.228,  -54.668,
    -15.356, -27.116, -10.14,  -23.18,  -4.924,  -21.876, -14.052, -17.964, -8.836,  -19.268,
    -3.62,   -20.572, -12.748, -16.66,  -7.532,  -11.444, -6.228,  -15.356, -10.14,  -4.924,
    -3.62,   -14.052, -8.836,  -12.748};
constexpr std::array<double, 40> kPandar40pFiretimeUs = {
    -42.22, -28.47, -16.04, -3.62,  -45.49, -31.74, -47.46, -54.67, -20.62, -33.71,
    -40.91, -8.19,  -20.62, -27.16, -50.73, -8.19,  -14.74, -36.98, -45.49, -52.7,
    -23.89, -31.74, -38.95, -11.47, -18.65, -25.19, -48.76, -6.23,  -12.77, -35.01,
    -21.92, -9.5,   -43.52, -29.77, -17.35, -4.92,  -42.22, -28.47, -16.04, -3.62};
constexpr std::array<double, 64> kQt64FiretimeUs = {
    2.31,  4.37,   6.43,   8.49,   10.54,  12.6,   14.66,  16.71,  19.16,  21.22,  23.28,
    25.34, 27.39,  29.45,  31.5,   33.56,  36.61,  38.67,  40.73,  42.78,  44.84,  46.9,
    48.95, 51.01,  53.45,  55.52,  57.58,  59.63,  61.69,  63.74,  65.8,   67.86,  70.9,
    72.97, 75.02,  77.08,  79.14,  81.19,  83.25,  85.3,   87.75,  89.82,  91.87,  93.93,
    95.98, 98.04,  100.1,  102.15, 105.2,  107.26, 109.32, 111.38, 113.43, 115.49, 117.54,
    119.6, 122.05, 124.11, 126.17, 128.22, 130.28, 132.34, 134.39, 136.45};

// XT firetimes: 6 us + a fixed step per channel (PandarXT-32 / PandarXT-16 sheets).
constexpr double kXtFirstFiretimeUs = 6.0;
constexpr double kXt32FiretimeStepUs = 1.512;
constexpr double kXt16FiretimeStepUs = 3.024;

// Block offsets [ns] (drivers/FORMATS.md §4.1/§4.2/§4.4; QT64 from its firetime sheet + 10 us).
constexpr std::int64_t kXtColumnNs = 50000;
constexpr std::int64_t k64BaseNs = -42580;
constexpr std::int64_t k40pBaseNs = -28580;
constexpr std::int64_t kPandarColumnNs = 55560;
constexpr std::int64_t kQtBaseNs = 35710;
constexpr std::int64_t kQtThreeColumnsNs = 500000;

}  // namespace

std::expected<Model, std::string> parse_model(std::string_view name) {
  constexpr std::array<Model, 5> kAll = {Model::kPandarXT32, Model::kPandarXT16, Model::kPandar64,
                                         Model::kPandar40P, Model::kPandarQT64};
  for (Model m : kAll) {
    if (name == to_string(m)) return m;
  }
  return std::unexpected("unknown Hesai model '" + std::string(name) +
                         "' (expected PandarXT32, PandarXT16, Pandar64, Pandar40P or PandarQT64)");
}

std::string_view to_string(Model model) {
  switch (model) {
    case Model::kPandarXT32:
      return "PandarXT32";
    case Model::kPandarXT16:
      return "PandarXT16";
    case Model::kPandar64:
      return "Pandar64";
    case Model::kPandar40P:
      return "Pandar40P";
    case Model::kPandarQT64:
      return "PandarQT64";
  }
  return "unknown";
}

const PacketLayout& layout(Model model) {
  switch (model) {
    case Model::kPandarXT32:
      return kXt32;
    case Model::kPandarXT16:
      return kXt16;
    case Model::kPandar64:
      return k64;
    case Model::kPandar40P:
      return k40p;
    case Model::kPandarQT64:
      return kQt64;
  }
  return kXt32;
}

int returns_of(std::uint8_t mode_byte) {
  switch (static_cast<ReturnMode>(mode_byte)) {
    case ReturnMode::kFirst:
    case ReturnMode::kSecond:
    case ReturnMode::kStrongest:
    case ReturnMode::kLast:
      return 1;
    case ReturnMode::kLastStrongest:
    case ReturnMode::kFirstSecond:
    case ReturnMode::kFirstLast:
    case ReturnMode::kFirstStrongest:
    case ReturnMode::kStrongestSecondStrongest:
      return 2;
  }
  return 0;
}

std::expected<AngleCorrection, std::string> default_angle_correction(Model model) {
  AngleCorrection a;
  double step = 0.0;
  if (model == Model::kPandarXT32) {
    step = 1.0;
  } else if (model == Model::kPandarXT16) {
    step = 2.0;
  } else {
    return std::unexpected(std::string(to_string(model)) +
                           " has no built-in angle correction: load the unit's angle "
                           "correction CSV");
  }
  constexpr double kTopElevationDeg = 15.0;
  const int n = layout(model).channels;
  for (int c = 0; c < n; ++c) {
    a.elevation_deg.push_back(kTopElevationDeg - step * c);
    a.azimuth_offset_deg.push_back(0.0);
  }
  return a;
}

FiretimeCorrection default_firetime_correction(Model model) {
  FiretimeCorrection f;
  switch (model) {
    case Model::kPandarXT32:
    case Model::kPandarXT16: {
      const double step = model == Model::kPandarXT32 ? kXt32FiretimeStepUs : kXt16FiretimeStepUs;
      for (int c = 0; c < layout(model).channels; ++c) {
        f.firetime_us.push_back(kXtFirstFiretimeUs + step * c);
      }
      break;
    }
    case Model::kPandar64:
      f.firetime_us.assign(kPandar64FiretimeUs.begin(), kPandar64FiretimeUs.end());
      break;
    case Model::kPandar40P:
      f.firetime_us.assign(kPandar40pFiretimeUs.begin(), kPandar40pFiretimeUs.end());
      break;
    case Model::kPandarQT64:
      f.firetime_us.assign(kQt64FiretimeUs.begin(), kQt64FiretimeUs.end());
      break;
  }
  return f;
}

std::expected<Calibration, std::string> make_calibration(Model model, AngleCorrection angles,
                                                         FiretimeCorrection firetimes) {
  const std::size_t n = static_cast<std::size_t>(layout(model).channels);
  const std::string name(to_string(model));
  if (angles.elevation_deg.size() != n || angles.azimuth_offset_deg.size() != n) {
    return std::unexpected(name + ": angle correction has " +
                           std::to_string(angles.elevation_deg.size()) + " channels, expected " +
                           std::to_string(n));
  }
  if (firetimes.firetime_us.size() != n) {
    return std::unexpected(name + ": firetime correction has " +
                           std::to_string(firetimes.firetime_us.size()) + " channels, expected " +
                           std::to_string(n));
  }
  Calibration c;
  c.model = model;
  c.angles = std::move(angles);
  c.firetimes = std::move(firetimes);
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return c.angles.elevation_deg[a] < c.angles.elevation_deg[b];
  });
  c.rings.assign(n, 0);
  for (std::size_t rank = 0; rank < n; ++rank) {
    c.rings[order[rank]] = static_cast<std::uint16_t>(rank);
  }
  return c;
}

std::expected<Calibration, std::string> default_calibration(Model model) {
  auto angles = default_angle_correction(model);
  if (!angles) return std::unexpected(angles.error());
  return make_calibration(model, std::move(*angles), default_firetime_correction(model));
}

std::int32_t point_offset_ns(const Calibration& calibration, int returns, int block, int channel) {
  const PacketLayout& l = layout(calibration.model);
  const int r = returns < 1 ? 1 : returns;
  std::int64_t block_ns = 0;
  switch (calibration.model) {
    case Model::kPandarXT32:
    case Model::kPandarXT16:
      block_ns = -kXtColumnNs * ((l.blocks - 1 - block) / r);
      break;
    case Model::kPandar64:
      block_ns = k64BaseNs - kPandarColumnNs * ((l.blocks - 1 - block) / r);
      break;
    case Model::kPandar40P:
      block_ns = k40pBaseNs - kPandarColumnNs * ((l.blocks - 1 - block) / r);
      break;
    case Model::kPandarQT64:
      block_ns = kQtBaseNs + kQtThreeColumnsNs * (block / r) / 3;
      break;
  }
  double fire_us = 0.0;
  if (channel >= 0 &&
      static_cast<std::size_t>(channel) < calibration.firetimes.firetime_us.size()) {
    fire_us = calibration.firetimes.firetime_us[static_cast<std::size_t>(channel)];
  }
  constexpr double kNsPerUs = 1000.0;
  return static_cast<std::int32_t>(block_ns + std::llround(fire_us * kNsPerUs));
}

}  // namespace liod::drivers::hesai
