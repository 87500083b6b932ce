#pragma once
/// @file plot.hpp
/// PNG figure of an evaluation (cairo): left, the top view (x-y, equal axis scales) of the ground
/// truth and the aligned estimate; right, the translation error after alignment over time.
/// Thread-safe (no shared state; cairo surfaces are per call).

#include <expected>
#include <filesystem>
#include <string>

#include "liod/eval/metrics.hpp"

namespace liod::eval {

struct PlotOptions {
  int width_px = 1400;
  int height_px = 700;
  std::string title;  ///< first line of the figure; empty: "Trajectory evaluation"
};

/// Draws `result` (gt_matched, est_aligned, times_s, ate_errors_m and the summary figures) and
/// writes it as PNG to `png_path`. Error naming the file when it cannot be written or the result
/// holds no poses.
std::expected<void, std::string> write_evaluation_plot(const EvaluationResult& result,
                                                       const std::filesystem::path& png_path,
                                                       const PlotOptions& options = {});

}  // namespace liod::eval
