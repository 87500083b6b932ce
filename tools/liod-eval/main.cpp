/// @file main.cpp
/// liod-eval: accuracy of an estimated trajectory against ground truth (ATE after Umeyama
/// alignment, KITTI-style relative error, drift), a PNG plot and a one-line JSON summary.

#include <cmath>
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "liod/dataset/trajectory_io.hpp"
#include "liod/eval/metrics.hpp"
#include "liod/eval/plot.hpp"
#include "liod/setup/cli.hpp"

/// fontconfig (used by cairo's toy text API) keeps its configuration in process-global caches that
/// are never freed; LeakSanitizer would report them in ASan builds.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libfontconfig.so\n";
}

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFileError = 1;
constexpr int kExitUsage = 2;
/// Largest accepted --max-dt [s].
constexpr double kMaxMaxDt_s = 3600.0;

constexpr const char* kUsage = R"(liod-eval: trajectory error of an estimate against ground truth

usage: liod-eval --gt GT --est EST [options]

Compares an estimated trajectory with ground truth: associates every estimate pose with the
ground truth interpolated at its time, aligns the estimate (Umeyama, SE(3) or Sim(3) with
--scale), and reports the absolute trajectory error (ATE), the KITTI-style relative error over
path segments and the final drift. The last line of the output is one JSON object.

options:
  --gt PATH             ground-truth trajectory (required)
  --est PATH            estimated trajectory (required)
  --gt-format F         tum | kitti | euroc | auto (default auto: by extension and content)
  --est-format F        tum | kitti | euroc | auto (default auto)
  --kitti-frame F       body | camera: KITTI poses as a z-up body (x forward, y left, z up; the
                        default, so the plot is a top view) or as the file's camera frame
  --max-dt S            association tolerance: the nearest gt sample must be within S seconds of
                        an estimate pose (default 0.05)
  --scale               align with scale (Sim(3)), for monocular estimates
  --align-gt PATH       with --align-est: fit the alignment on this other pair instead (e.g. the
  --align-est PATH      run that made a prior map and its ground truth) and apply it unchanged:
                        the error of a run localised on that map, in the map's frame
  --step-frames N       start a relative-error segment every N poses (default 10, as KITTI)
  --plot OUT.png        write a PNG: top view of gt and aligned estimate, error over time
  --title TEXT          title of the plot (default: the estimate's file name)
  --json OUT.json       also write the JSON summary to a file
  --help                this text

exit codes: 0 ok, 1 unreadable or unusable files, 2 bad arguments
)";

/// A JSON number, or null when not finite.
nlohmann::json number(double v) {
  return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
}

std::string fixed(double v, int decimals) {
  if (!std::isfinite(v)) return "n/a";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", decimals, v);
  return buffer;
}

nlohmann::json to_json(const liod::eval::EvaluationResult& r) {
  nlohmann::json per_length = nlohmann::json::array();
  nlohmann::json lengths = nlohmann::json::array();
  for (const auto& e : r.rpe.per_length) {
    lengths.push_back(e.length_m);
    per_length.push_back({{"length_m", e.length_m},
                          {"segments", e.num_segments},
                          {"trans_pct", number(e.trans_pct)},
                          {"rot_deg_per_m", number(e.rot_deg_per_m)}});
  }
  return {{"matched", r.matched},
          {"unmatched_outside_gt", r.num_outside},
          {"unmatched_in_gt_gaps", r.num_in_gap},
          {"num_gt", r.num_gt},
          {"num_est", r.num_est},
          {"duration_s", number(r.duration_s)},
          {"path_length_m", number(r.path_length_m)},
          {"scale", number(r.alignment.scale)},
          {"ate_rmse_m", number(r.ate_m.rmse)},
          {"ate_mean_m", number(r.ate_m.mean)},
          {"ate_median_m", number(r.ate_m.median)},
          {"ate_std_m", number(r.ate_m.std_dev)},
          {"ate_max_m", number(r.ate_m.max)},
          {"final_drift_m", number(r.final_drift_m)},
          {"final_drift_pct", number(r.final_drift_pct)},
          {"start_aligned_end_drift_m", number(r.start_aligned_end_drift_m)},
          {"rpe_trans_pct", number(r.rpe.trans_pct)},
          {"rpe_rot_deg_per_m", number(r.rpe.rot_deg_per_m)},
          {"rpe_segments", r.rpe.num_segments},
          {"segment_lengths_m", lengths},
          {"kitti_lengths", r.rpe.kitti_lengths},
          {"rpe_per_length", per_length}};
}

void print_report(const liod::eval::EvaluationResult& r, bool scale, double max_dt_s,
                  bool fixed_alignment) {
  std::cout << "matched poses      : " << r.matched << " of " << r.num_est << " (" << r.num_outside
            << " outside the ground truth's time span, " << r.num_in_gap << " farther than "
            << max_dt_s << " s from a gt sample); gt has " << r.num_gt << " poses\n";
  std::cout << "duration           : " << fixed(r.duration_s, 3) << " s\n";
  std::cout << "path length (gt)   : " << fixed(r.path_length_m, 3) << " m\n";
  std::cout << "alignment          : " << (scale ? "Sim(3)" : "SE(3)")
            << (fixed_alignment ? " Umeyama on --align-gt / --align-est, applied unchanged"
                                : " Umeyama on all matched positions")
            << ", scale " << fixed(r.alignment.scale, 6) << "\n";
  std::cout << "ATE [m]            : rmse " << fixed(r.ate_m.rmse, 4) << "  mean "
            << fixed(r.ate_m.mean, 4) << "  median " << fixed(r.ate_m.median, 4) << "  std "
            << fixed(r.ate_m.std_dev, 4) << "  max " << fixed(r.ate_m.max, 4) << "\n";
  std::cout << "relative error     : " << fixed(r.rpe.trans_pct, 3) << " %  "
            << fixed(r.rpe.rot_deg_per_m, 5) << " deg/m over " << r.rpe.num_segments
            << " segments, " << (r.rpe.kitti_lengths ? "KITTI" : "shortened") << " lengths [m]:";
  for (double l : r.rpe.lengths_m) std::cout << " " << l;
  std::cout << "\n";
  for (const auto& e : r.rpe.per_length) {
    std::cout << "  L = " << e.length_m << " m: " << e.num_segments << " segments, "
              << fixed(e.trans_pct, 3) << " %, " << fixed(e.rot_deg_per_m, 5) << " deg/m\n";
  }
  std::cout << "final drift        : " << fixed(r.final_drift_m, 4) << " m after alignment ("
            << fixed(r.final_drift_pct, 3) << " % of the path); "
            << fixed(r.start_aligned_end_drift_m, 4) << " m anchored at the first pose only\n";
}

int run(int argc, char** argv) {
  using liod::setup::Cli;
  using liod::setup::CliError;
  const Cli cli(argc, argv,
                {"gt", "est", "gt-format", "est-format", "kitti-frame", "max-dt", "step-frames",
                 "align-gt", "align-est", "plot", "title", "json"},
                {"scale", "help"});
  if (cli.flag("help")) {
    std::cout << kUsage;
    return kExitOk;
  }
  if (!cli.positional().empty()) {
    throw CliError("unexpected argument '" + cli.positional().front() + "' (see --help)");
  }
  const std::string gt_path = cli.required("gt");
  const std::string est_path = cli.required("est");
  const std::string gt_format = cli.str("gt-format", "auto");
  const std::string est_format = cli.str("est-format", "auto");
  for (const auto& [name, value] :
       {std::pair{"gt-format", gt_format}, {"est-format", est_format}}) {
    if (value != "auto" && !liod::dataset::parse_trajectory_format(value)) {
      throw CliError(std::string("--") + name + " '" + value +
                     "' is not one of tum, kitti, euroc, auto");
    }
  }
  const std::string kitti_frame = cli.str("kitti-frame", "body");
  if (kitti_frame != "body" && kitti_frame != "camera") {
    throw CliError("--kitti-frame '" + kitti_frame + "' is not one of body, camera");
  }
  liod::eval::EvaluationOptions options;
  options.max_dt_s = cli.real("max-dt", liod::eval::kDefaultMaxDt_s, 0.0, kMaxMaxDt_s);
  if (!std::isfinite(options.max_dt_s)) throw CliError("--max-dt must be a finite number");
  options.align_scale = cli.flag("scale");
  options.rpe.step_frames = static_cast<std::size_t>(cli.integer("step-frames", 10, 1, 1000000));

  liod::dataset::TrajectoryReadOptions read_options;
  read_options.kitti_frame = kitti_frame == "body" ? liod::dataset::KittiFrame::kBodyZUp
                                                   : liod::dataset::KittiFrame::kCamera;
  const auto gt = liod::dataset::read_trajectory(gt_path, gt_format, read_options);
  if (!gt) {
    std::cerr << "liod-eval: ground truth: " << gt.error() << "\n";
    return kExitFileError;
  }
  const auto est = liod::dataset::read_trajectory(est_path, est_format, read_options);
  if (!est) {
    std::cerr << "liod-eval: estimate: " << est.error() << "\n";
    return kExitFileError;
  }
  std::cout << "ground truth       : " << gt_path << " (" << gt->size() << " poses)\n";
  std::cout << "estimate           : " << est_path << " (" << est->size() << " poses)\n";

  if (cli.has("align-gt") != cli.has("align-est")) {
    throw CliError("--align-gt and --align-est go together");
  }
  if (cli.has("align-gt")) {
    const auto agt =
        liod::dataset::read_trajectory(cli.str("align-gt", ""), gt_format, read_options);
    const auto aest =
        liod::dataset::read_trajectory(cli.str("align-est", ""), est_format, read_options);
    if (!agt || !aest) {
      std::cerr << "liod-eval: --align-gt / --align-est: " << (agt ? aest.error() : agt.error())
                << "\n";
      return kExitFileError;
    }
    const auto fit = liod::eval::evaluate(*agt, *aest, options);
    if (!fit) {
      std::cerr << "liod-eval: --align-gt / --align-est: " << fit.error() << "\n";
      return kExitFileError;
    }
    options.fixed_alignment = fit->alignment;
  }
  const auto result = liod::eval::evaluate(*gt, *est, options);
  if (!result) {
    std::cerr << "liod-eval: " << result.error() << "\n";
    return kExitFileError;
  }
  print_report(*result, options.align_scale, options.max_dt_s, options.fixed_alignment.has_value());

  const nlohmann::json summary = to_json(*result);
  if (cli.has("plot")) {
    liod::eval::PlotOptions plot_options;
    plot_options.title =
        cli.str("title", std::filesystem::path(est_path).filename().string() + " vs " +
                             std::filesystem::path(gt_path).filename().string());
    const auto written =
        liod::eval::write_evaluation_plot(*result, cli.str("plot", ""), plot_options);
    if (!written) {
      std::cerr << "liod-eval: " << written.error() << "\n";
      return kExitFileError;
    }
    std::cout << "plot               : " << cli.str("plot", "") << "\n";
  }
  if (cli.has("json")) {
    const std::string json_path = cli.str("json", "");
    std::ofstream out(json_path);
    out << summary.dump(2) << "\n";
    if (!out) {
      std::cerr << "liod-eval: " << json_path << ": cannot write JSON\n";
      return kExitFileError;
    }
  }
  std::cout << summary.dump() << std::endl;
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const liod::setup::CliError& e) {
    std::cerr << "liod-eval: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    std::cerr << "liod-eval: " << e.what() << "\n";
    return kExitFileError;
  }
}
