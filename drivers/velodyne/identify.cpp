/// @file identify.cpp
/// Which Velodyne model sent a run of data packets (lidar.model: auto): firing-block duration from
/// the timestamp step, the calibration's laser count, the product id (drivers/FORMATS.md §1.2,
/// §1.4).

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "liod/drivers/velodyne/velodyne.hpp"
#include "packet_layout.hpp"

namespace liod::drivers::velodyne {
namespace {

using namespace layout;  // NOLINT(google-build-using-namespace): the decoder's layout
constexpr int kDualAzimuthsPerPacket = kBlocksPerPacket / 2;
/// How far a measured block duration may be from the nominal one.
constexpr double kTimingTolerance = 0.05;

constexpr Model kModels[] = {Model::kVlp16, Model::kVlp32c, Model::kHdl32e};

bool is_data_packet(Bytes p) {
  if (p.size() != kDataPacketSize) return false;
  for (int b = 0; b < kBlocksPerPacket; ++b) {
    if (load_le<std::uint16_t>(p.data() + kBlockStride * static_cast<std::size_t>(b)) !=
        kBlockFlag) {
      return false;
    }
  }
  return true;
}

/// Nominal time between two azimuths (one firing block; a block pair in dual mode) [us].
double block_us(Model model) {
  return static_cast<double>(firing_offset_ns(model, false, 1, 0)) * 1e-3;
}

std::string hex(std::uint8_t id) {
  char buf[8];
  std::snprintf(buf, sizeof(buf), "0x%02X", static_cast<unsigned>(id));
  return buf;
}

std::string fixed(double v, int decimals) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

/// The product id's model, if it is one of the decoder's (0x24 Puck Hi-Res decodes as VLP-16).
std::optional<Model> model_of_product(std::uint8_t id) {
  for (const Model m : kModels) {
    if (product_id(m) == id) return m;
  }
  if (id == 0x24) return Model::kVlp16;
  return std::nullopt;
}

}  // namespace

std::expected<Identification, std::string> identify_model(std::span<const Bytes> payloads,
                                                          int calibration_lasers) {
  std::vector<std::uint32_t> steps_us;
  bool have_previous = false;  // the payload before was a data packet stamped previous_us
  std::uint32_t previous_us = 0;
  std::optional<Bytes> first;
  for (const Bytes p : payloads) {
    if (!is_data_packet(p)) {
      have_previous = false;
      continue;
    }
    if (!first) first = p;
    const auto us = load_le<std::uint32_t>(p.data() + kTimestampOffset);
    if (have_previous && us < kUsPerHour && previous_us < kUsPerHour) {
      steps_us.push_back((kUsPerHour + us - previous_us) % kUsPerHour);
    }
    have_previous = true;
    previous_us = us;
  }
  if (!first) return std::unexpected("no Velodyne data packet (1206 bytes, 12 block flags 0xFFEE)");
  const std::uint8_t product = (*first)[kProductIdOffset];
  const bool dual = (*first)[kReturnModeOffset] == static_cast<std::uint8_t>(ReturnMode::kDual);
  const std::optional<Model> by_product = model_of_product(product);
  const std::string product_text =
      "product id " + hex(product) +
      (product_name(product).empty() ? "" : " (" + std::string(product_name(product)) + ")");

  std::optional<Model> by_timing;
  std::string timing_text;
  if (!steps_us.empty()) {
    std::nth_element(steps_us.begin(), steps_us.begin() + steps_us.size() / 2, steps_us.end());
    const double period_us = steps_us[steps_us.size() / 2];
    const int azimuths = dual ? kDualAzimuthsPerPacket : kBlocksPerPacket;
    const double measured = period_us / azimuths;
    for (const Model m : kModels) {
      if (std::abs(measured - block_us(m)) <= kTimingTolerance * block_us(m)) by_timing = m;
    }
    timing_text = "packet period " + fixed(period_us, 0) + " us = " + std::to_string(azimuths) +
                  " azimuths of " + fixed(measured, 1) + " us";
    if (!by_timing) {
      return std::unexpected(timing_text + " fits no model (VLP-16 110.6, VLP-32C 55.3, HDL-32E " +
                             "46.1 us); " + product_text);
    }
    timing_text += " (" + std::string(to_string(*by_timing)) + " firing)";
  }
  const bool sixteen = calibration_lasers == kSlotsPerBlock / 2;
  const std::string calibration_text =
      "calibration of " + std::to_string(calibration_lasers) + " lasers";
  if (calibration_lasers > 0 && calibration_lasers != kSlotsPerBlock &&
      calibration_lasers != kSlotsPerBlock / 2) {
    return std::unexpected(calibration_text + " fits no Velodyne model of this decoder");
  }

  Identification id;
  if (by_timing) {
    id.model = *by_timing;
    id.evidence = timing_text;
    if (calibration_lasers > 0 && sixteen != (*by_timing == Model::kVlp16)) {
      return std::unexpected(timing_text + " contradicts the " + calibration_text);
    }
    if (by_product == by_timing) {
      id.evidence += "; " + product_text + " agrees";
    } else if (*by_timing == Model::kVlp16 && product == product_id(Model::kHdl32e)) {
      id.evidence += "; " + product_text + " is what early VLP-16 firmware writes";
    } else {
      id.evidence += "; " + product_text + " overruled";
    }
  } else if (calibration_lasers > 0 && sixteen) {
    id.model = Model::kVlp16;
    id.evidence = calibration_text + " (one packet: no timing); " + product_text;
  } else if (by_product && (calibration_lasers == 0 || *by_product != Model::kVlp16)) {
    id.model = *by_product;
    id.evidence = product_text + " (one packet: no timing)";
  } else {
    return std::unexpected("one data packet with " + product_text +
                           ": no timing to decide the model from");
  }
  if (calibration_lasers > 0) id.evidence += "; " + calibration_text + " fits";
  return id;
}

}  // namespace liod::drivers::velodyne
