// The daemon's /diagnostics "liod: estimator" status: the weak axis of the last update in the
// odom frame, its information, the degenerate flag and the running counts.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <string>

#include "diagnostics.hpp"

namespace liod::app {
namespace {

std::map<std::string, std::string> estimator_values(const PipelineSnapshot& s,
                                                    const DiagnosticsContext& c) {
  for (const publish::DiagnosticEntry& e : diagnostic_entries(s, c)) {
    if (e.name == "liod: estimator") return {e.values.begin(), e.values.end()};
  }
  ADD_FAILURE() << "no estimator status";
  return {};
}

TEST(Diagnostics, ReportsTheWeakAxisInTheOdomFrame) {
  PipelineSnapshot s;
  s.status_counts[static_cast<std::size_t>(OdometryStatus::kDegenerate)] = 7;
  s.map_points_carved = 120;
  s.points_not_inserted = 45;
  Output last;
  last.status = OdometryStatus::kDegenerate;
  last.min_info_pos = 12.5;
  last.remapped_pos_dims = 1;
  // A corridor along 30 deg in the world; the odom frame is yawed by 30 deg (the base started
  // facing down the corridor), so the weak axis is odom's x. The eigenvector's sign is
  // arbitrary: it is reported with its largest component positive.
  const double yaw = 30.0 * 3.14159265358979323846 / 180.0;
  last.weak_pos_dir = -Eigen::Vector3d(std::cos(yaw), std::sin(yaw), 0.0);
  DiagnosticsContext c;
  c.last = &last;
  c.odom_origin.R_odom_world = Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  auto v = estimator_values(s, c);
  EXPECT_NEAR(std::stod(v.at("weak_axis_x")), 1.0, 1e-6);
  EXPECT_NEAR(std::stod(v.at("weak_axis_y")), 0.0, 1e-6);
  EXPECT_NEAR(std::stod(v.at("weak_axis_z")), 0.0, 1e-6);
  EXPECT_EQ(v.at("degenerate"), "true");
  EXPECT_EQ(v.at("weak_axes_left_to_imu"), "1");
  EXPECT_NEAR(std::stod(v.at("min_info_pos")), 12.5, 1e-6);
  EXPECT_EQ(v.at("degenerate_scans"), "7");
  EXPECT_EQ(v.at("map_points_carved"), "120");
  EXPECT_EQ(v.at("points_not_inserted"), "45");

  last.status = OdometryStatus::kTracking;
  last.remapped_pos_dims = 0;
  v = estimator_values(s, c);
  EXPECT_EQ(v.at("degenerate"), "false");
  EXPECT_EQ(v.at("weak_axes_left_to_imu"), "0");
}

}  // namespace
}  // namespace liod::app
