#include <cairo.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "liod/eval/metrics.hpp"
#include "liod/eval/plot.hpp"

/// fontconfig (used by cairo's toy text API) keeps its configuration in process-global caches that
/// are never freed; LeakSanitizer would report them in ASan builds.
extern "C" const char* __lsan_default_suppressions() {
  return "leak:libfontconfig.so\n";
}

namespace liod::eval {
namespace {

namespace fs = std::filesystem;

constexpr std::array<unsigned char, 8> kPngSignature = {0x89, 'P',  'N',  'G',
                                                        '\r', '\n', 0x1a, '\n'};

EvaluationResult circle_result() {
  std::vector<StampedPose> gt, est;
  for (int i = 0; i < 400; ++i) {
    const double a = 0.02 * i;
    StampedPose p;
    p.stamp_ns = static_cast<StampNs>(i) * 50'000'000;
    p.p = Eigen::Vector3d(10.0 * std::cos(a), 4.0 * std::sin(a), 0.0);
    gt.push_back(p);
    p.p += Eigen::Vector3d(0.2 * std::sin(0.1 * i), 0.1, 0.0);
    est.push_back(p);
  }
  return evaluate(gt, est).value();
}

TEST(Plot, WritesAPngOfTheRequestedSize) {
  const fs::path png =
      fs::temp_directory_path() / ("liod_plot_" + std::to_string(::getpid()) + ".png");
  const EvaluationResult r = circle_result();
  ASSERT_TRUE(write_evaluation_plot(r, png, {.width_px = 1400, .height_px = 700, .title = "test"})
                  .has_value());
  std::ifstream in(png, std::ios::binary);
  std::array<unsigned char, 8> head{};
  in.read(reinterpret_cast<char*>(head.data()), head.size());
  EXPECT_EQ(head, kPngSignature);
  cairo_surface_t* image = cairo_image_surface_create_from_png(png.c_str());
  ASSERT_EQ(cairo_surface_status(image), CAIRO_STATUS_SUCCESS);
  EXPECT_EQ(cairo_image_surface_get_width(image), 1400);
  EXPECT_EQ(cairo_image_surface_get_height(image), 700);
  // Something was drawn: not every pixel is the white background.
  cairo_surface_flush(image);
  const unsigned char* data = cairo_image_surface_get_data(image);
  const int stride = cairo_image_surface_get_stride(image);
  int non_white = 0;
  for (int y = 0; y < 700; ++y) {
    for (int x = 0; x < 1400; ++x) {
      const unsigned char* px = data + y * stride + 4 * x;
      if (px[0] < 200 || px[1] < 200 || px[2] < 200) ++non_white;
    }
  }
  EXPECT_GT(non_white, 5000);
  cairo_surface_destroy(image);
  fs::remove(png);
}

TEST(Plot, ErrorsNameTheFile) {
  const EvaluationResult r = circle_result();
  const auto unwritable = write_evaluation_plot(r, "/nonexistent/dir/plot.png");
  ASSERT_FALSE(unwritable.has_value());
  EXPECT_NE(unwritable.error().find("/nonexistent/dir/plot.png"), std::string::npos);
  const auto empty = write_evaluation_plot(EvaluationResult{}, "/tmp/never_written.png");
  ASSERT_FALSE(empty.has_value());
  EXPECT_NE(empty.error().find("nothing to plot"), std::string::npos);
  EXPECT_FALSE(fs::exists("/tmp/never_written.png"));
}

}  // namespace
}  // namespace liod::eval
