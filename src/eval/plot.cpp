#include "liod/eval/plot.hpp"

#include <cairo.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <span>
#include <vector>

namespace liod::eval {
namespace {

/// Layout [px].
constexpr double kTitleBand = 64.0;
constexpr double kMarginLeft = 84.0;
constexpr double kMarginRight = 28.0;
constexpr double kMarginBottom = 56.0;
constexpr double kTitleFont = 20.0;
constexpr double kTextFont = 14.0;
constexpr double kTickFont = 12.0;
constexpr double kTickLength = 5.0;
/// About this many tick intervals per axis.
constexpr double kTargetTicks = 6.0;
/// Fraction of the data range added around the trajectories.
constexpr double kPadding = 0.05;
/// Smallest axis range [m or s], so a constant signal still gets an axis.
constexpr double kMinRange = 1e-3;

struct Rgb {
  double r, g, b;
};
constexpr Rgb kGtColor{0.10, 0.10, 0.10};
constexpr Rgb kEstColor{0.12, 0.38, 0.85};
constexpr Rgb kErrColor{0.85, 0.20, 0.15};
constexpr Rgb kGridColor{0.88, 0.88, 0.88};
constexpr Rgb kAxisColor{0.30, 0.30, 0.30};

struct Range {
  double lo = 0.0;
  double hi = 1.0;
  double span() const { return hi - lo; }
};

/// A plot area on the surface and the data range it shows.
struct Panel {
  double left, top, right, bottom;  // [px]
  Range x, y;

  double px(double vx) const { return left + (vx - x.lo) / x.span() * (right - left); }
  double py(double vy) const { return bottom - (vy - y.lo) / y.span() * (bottom - top); }
};

/// Tick spacing: 1, 2 or 5 times a power of ten, about kTargetTicks intervals over the range.
double nice_step(double span) {
  const double raw = span / kTargetTicks;
  const double decade = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0}) {
    if (m * decade >= raw) return m * decade;
  }
  return 10.0 * decade;
}

std::string format_number(double value, double step) {
  const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
  std::array<char, 32> buffer{};
  std::snprintf(buffer.data(), buffer.size(), "%.*f", decimals, value);
  return std::string(buffer.data());
}

std::string format_figure(const char* fmt, double value) {
  if (!std::isfinite(value)) return "n/a";
  std::array<char, 48> buffer{};
  std::snprintf(buffer.data(), buffer.size(), fmt, value);
  return std::string(buffer.data());
}

void set_color(cairo_t* cr, const Rgb& c) {
  cairo_set_source_rgb(cr, c.r, c.g, c.b);
}

void text_at(cairo_t* cr, const std::string& text, double x, double y, double size,
             double align_x = 0.0, double align_y = 0.0) {
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, text.c_str(), &ext);
  cairo_move_to(cr, x - align_x * ext.width - ext.x_bearing,
                y - align_y * ext.height - ext.y_bearing);
  cairo_show_text(cr, text.c_str());
}

/// Grid, frame, ticks and axis labels of a panel.
void draw_axes(cairo_t* cr, const Panel& p, const std::string& x_label,
               const std::string& y_label) {
  const double step_x = nice_step(p.x.span());
  const double step_y = nice_step(p.y.span());
  cairo_set_line_width(cr, 1.0);
  for (double vx = std::ceil(p.x.lo / step_x) * step_x; vx <= p.x.hi + 1e-9 * step_x;
       vx += step_x) {
    set_color(cr, kGridColor);
    cairo_move_to(cr, p.px(vx), p.top);
    cairo_line_to(cr, p.px(vx), p.bottom);
    cairo_stroke(cr);
    set_color(cr, kAxisColor);
    cairo_move_to(cr, p.px(vx), p.bottom);
    cairo_line_to(cr, p.px(vx), p.bottom + kTickLength);
    cairo_stroke(cr);
    text_at(cr, format_number(std::abs(vx) < 1e-9 * step_x ? 0.0 : vx, step_x), p.px(vx),
            p.bottom + kTickLength + 4.0, kTickFont, 0.5, 0.0);
  }
  for (double vy = std::ceil(p.y.lo / step_y) * step_y; vy <= p.y.hi + 1e-9 * step_y;
       vy += step_y) {
    set_color(cr, kGridColor);
    cairo_move_to(cr, p.left, p.py(vy));
    cairo_line_to(cr, p.right, p.py(vy));
    cairo_stroke(cr);
    set_color(cr, kAxisColor);
    cairo_move_to(cr, p.left - kTickLength, p.py(vy));
    cairo_line_to(cr, p.left, p.py(vy));
    cairo_stroke(cr);
    text_at(cr, format_number(std::abs(vy) < 1e-9 * step_y ? 0.0 : vy, step_y),
            p.left - kTickLength - 4.0, p.py(vy), kTickFont, 1.0, 0.5);
  }
  set_color(cr, kAxisColor);
  cairo_rectangle(cr, p.left, p.top, p.right - p.left, p.bottom - p.top);
  cairo_stroke(cr);
  text_at(cr, x_label, 0.5 * (p.left + p.right), p.bottom + 30.0, kTextFont, 0.5, 0.0);
  cairo_save(cr);
  cairo_translate(cr, p.left - 62.0, 0.5 * (p.top + p.bottom));
  cairo_rotate(cr, -0.5 * M_PI);
  text_at(cr, y_label, 0.0, 0.0, kTextFont, 0.5, 0.5);
  cairo_restore(cr);
}

void draw_polyline(cairo_t* cr, const Panel& p, std::span<const double> xs,
                   std::span<const double> ys, const Rgb& color, double width) {
  if (xs.empty()) return;
  cairo_save(cr);
  cairo_rectangle(cr, p.left, p.top, p.right - p.left, p.bottom - p.top);
  cairo_clip(cr);
  set_color(cr, color);
  cairo_set_line_width(cr, width);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  cairo_move_to(cr, p.px(xs[0]), p.py(ys[0]));
  for (std::size_t i = 1; i < xs.size(); ++i) cairo_line_to(cr, p.px(xs[i]), p.py(ys[i]));
  cairo_stroke(cr);
  cairo_restore(cr);
}

struct LegendItem {
  Rgb color;
  std::string label;
  bool dashed = false;
};

/// Dash pattern of dashed lines [px on, px off].
constexpr std::array<double, 2> kDashes = {6.0, 4.0};

/// Legend entries in the top-left corner of a panel.
void draw_legend(cairo_t* cr, const Panel& p, std::span<const LegendItem> items) {
  const double row = 20.0;
  const double x = p.left + 12.0;
  double y = p.top + 12.0;
  double text_width = 0.0;
  cairo_set_font_size(cr, kTextFont);
  for (const auto& item : items) {
    cairo_text_extents_t ext;
    cairo_text_extents(cr, item.label.c_str(), &ext);
    text_width = std::max(text_width, ext.x_advance);
  }
  set_color(cr, Rgb{1.0, 1.0, 1.0});
  cairo_rectangle(cr, x - 6.0, y - 6.0, 36.0 + text_width + 14.0,
                  row * static_cast<double>(items.size()) + 8.0);
  cairo_fill_preserve(cr);
  set_color(cr, kGridColor);
  cairo_set_line_width(cr, 1.0);
  cairo_stroke(cr);
  for (const auto& [color, label, dashed] : items) {
    cairo_save(cr);
    set_color(cr, color);
    cairo_set_line_width(cr, dashed ? 1.5 : 2.5);
    if (dashed) cairo_set_dash(cr, kDashes.data(), static_cast<int>(kDashes.size()), 0.0);
    cairo_move_to(cr, x, y + 0.5 * row - 4.0);
    cairo_line_to(cr, x + 28.0, y + 0.5 * row - 4.0);
    cairo_stroke(cr);
    cairo_restore(cr);
    set_color(cr, kAxisColor);
    text_at(cr, label, x + 36.0, y + 0.5 * row - 4.0, kTextFont, 0.0, 0.5);
    y += row;
  }
}

Range padded(double lo, double hi) {
  const double span = std::max(hi - lo, kMinRange);
  const double mid = 0.5 * (lo + hi);
  return {mid - 0.5 * span * (1.0 + 2.0 * kPadding), mid + 0.5 * span * (1.0 + 2.0 * kPadding)};
}

}  // namespace

std::expected<void, std::string> write_evaluation_plot(const EvaluationResult& result,
                                                       const std::filesystem::path& png_path,
                                                       const PlotOptions& options) {
  const std::size_t n = result.gt_matched.size();
  if (n == 0 || result.est_aligned.size() != n || result.ate_errors_m.size() != n ||
      result.times_s.size() != n) {
    return std::unexpected(png_path.string() + ": nothing to plot (the evaluation holds no poses)");
  }
  if (options.width_px < 400 || options.height_px < 250) {
    return std::unexpected(png_path.string() + ": plot size " + std::to_string(options.width_px) +
                           "x" + std::to_string(options.height_px) +
                           " px is below the minimum 400x250");
  }
  const double width = options.width_px;
  const double height = options.height_px;

  std::unique_ptr<cairo_surface_t, decltype(&cairo_surface_destroy)> surface(
      cairo_image_surface_create(CAIRO_FORMAT_RGB24, options.width_px, options.height_px),
      &cairo_surface_destroy);
  std::unique_ptr<cairo_t, decltype(&cairo_destroy)> context(cairo_create(surface.get()),
                                                             &cairo_destroy);
  cairo_t* cr = context.get();
  if (cairo_status(cr) != CAIRO_STATUS_SUCCESS) {
    return std::unexpected(png_path.string() +
                           ": cairo: " + cairo_status_to_string(cairo_status(cr)));
  }
  set_color(cr, Rgb{1.0, 1.0, 1.0});
  cairo_paint(cr);
  cairo_select_font_face(cr, "sans-serif", CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);

  // Title and summary.
  set_color(cr, kAxisColor);
  text_at(cr, options.title.empty() ? std::string("Trajectory evaluation") : options.title, 20.0,
          12.0, kTitleFont);
  const std::string summary = "matched " + std::to_string(result.matched) + " poses, path " +
                              format_figure("%.2f", result.path_length_m) + " m, ATE RMSE " +
                              format_figure("%.4f", result.ate_m.rmse) + " m (max " +
                              format_figure("%.4f", result.ate_m.max) + " m), RPE " +
                              format_figure("%.3f", result.rpe.trans_pct) + " % / " +
                              format_figure("%.5f", result.rpe.rot_deg_per_m) +
                              " deg/m, final drift " + format_figure("%.4f", result.final_drift_m) +
                              " m";
  text_at(cr, summary, 20.0, 40.0, kTextFont);

  // Left panel: top view with equal axis scales.
  std::vector<double> gx(n), gy(n), ex(n), ey(n);
  for (std::size_t i = 0; i < n; ++i) {
    gx[i] = result.gt_matched[i].p.x();
    gy[i] = result.gt_matched[i].p.y();
    ex[i] = result.est_aligned[i].p.x();
    ey[i] = result.est_aligned[i].p.y();
  }
  const auto [gx_min, gx_max] = std::minmax_element(gx.begin(), gx.end());
  const auto [gy_min, gy_max] = std::minmax_element(gy.begin(), gy.end());
  const auto [ex_min, ex_max] = std::minmax_element(ex.begin(), ex.end());
  const auto [ey_min, ey_max] = std::minmax_element(ey.begin(), ey.end());
  Panel top{kMarginLeft,
            kTitleBand + 16.0,
            0.5 * width - kMarginRight,
            height - kMarginBottom,
            padded(std::min(*gx_min, *ex_min), std::max(*gx_max, *ex_max)),
            padded(std::min(*gy_min, *ey_min), std::max(*gy_max, *ey_max))};
  const double scale_px_per_m =
      std::min((top.right - top.left) / top.x.span(), (top.bottom - top.top) / top.y.span());
  const auto widen = [](Range r, double span) {
    const double mid = 0.5 * (r.lo + r.hi);
    return Range{mid - 0.5 * span, mid + 0.5 * span};
  };
  top.x = widen(top.x, (top.right - top.left) / scale_px_per_m);
  top.y = widen(top.y, (top.bottom - top.top) / scale_px_per_m);
  draw_axes(cr, top, "x [m]", "y [m]");
  draw_polyline(cr, top, gx, gy, kGtColor, 2.0);
  draw_polyline(cr, top, ex, ey, kEstColor, 1.5);
  set_color(cr, kGtColor);
  cairo_arc(cr, top.px(gx.front()), top.py(gy.front()), 5.0, 0.0, 2.0 * M_PI);
  cairo_fill(cr);
  const std::array<LegendItem, 2> legend_top = {LegendItem{kGtColor, "ground truth"},
                                                LegendItem{kEstColor, "estimate (aligned)"}};
  draw_legend(cr, top, legend_top);

  // Right panel: translation error over time.
  const double err_max = *std::max_element(result.ate_errors_m.begin(), result.ate_errors_m.end());
  const Panel err{0.5 * width + kMarginLeft,
                  kTitleBand + 16.0,
                  width - kMarginRight,
                  height - kMarginBottom,
                  Range{0.0, std::max(result.times_s.back(), kMinRange)},
                  Range{0.0, std::max(err_max * (1.0 + 2.0 * kPadding), kMinRange)}};
  draw_axes(cr, err, "time since start [s]", "translation error after alignment [m]");
  draw_polyline(cr, err, result.times_s, result.ate_errors_m, kErrColor, 1.5);
  if (std::isfinite(result.ate_m.rmse)) {
    cairo_save(cr);
    set_color(cr, kErrColor);
    cairo_set_dash(cr, kDashes.data(), static_cast<int>(kDashes.size()), 0.0);
    cairo_set_line_width(cr, 1.0);
    cairo_move_to(cr, err.left, err.py(result.ate_m.rmse));
    cairo_line_to(cr, err.right, err.py(result.ate_m.rmse));
    cairo_stroke(cr);
    cairo_restore(cr);
  }
  const std::array<LegendItem, 2> legend_err = {
      LegendItem{kErrColor, "|p_gt - p_est| after alignment"},
      LegendItem{kErrColor, "RMSE " + format_figure("%.4f", result.ate_m.rmse) + " m", true}};
  draw_legend(cr, err, legend_err);

  cairo_surface_flush(surface.get());
  const cairo_status_t status = cairo_surface_write_to_png(surface.get(), png_path.c_str());
  if (status != CAIRO_STATUS_SUCCESS) {
    return std::unexpected(png_path.string() +
                           ": cannot write PNG: " + cairo_status_to_string(status));
  }
  return {};
}

}  // namespace liod::eval
