#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <vector>

#include "liod/core/imu_initializer.hpp"
#include "liod/sim/imu_model.hpp"
#include "liod/sim/trajectory.hpp"

namespace liod {
namespace {

using math::Vec3;

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

sim::ImuModel realistic_imu() {
  sim::ImuModel m;  // the defaults are a typical MEMS IMU at 200 Hz
  m.gyro_bias_initial = Vec3(0.012, -0.02, 0.006);
  return m;
}

TEST(ImuInitializer, StaticTiltedStartRecoversGravityAndGyroBias) {
  const Eigen::Quaterniond q_true(Eigen::AngleAxisd(0.4, Vec3::UnitZ()) *
                                  Eigen::AngleAxisd(0.15, Vec3::UnitY()) *
                                  Eigen::AngleAxisd(-0.25, Vec3::UnitX()));
  const sim::Trajectory rest = sim::Trajectory::from_control_poses(
      0, 100'000'000, std::vector<Eigen::Quaterniond>(30, q_true),
      std::vector<Vec3>(30, Vec3(1, 2, 3)));
  const sim::ImuSimulation imu = sim::simulate_imu(rest, realistic_imu(), 7);
  ImuInitializer init(InitConfig{}, ImuNoiseConfig{}, ExtrinsicConfig{});
  bool ready = false;
  for (const ImuSample& s : imu.samples) {
    ready = init.add(s);
    if (ready) break;
  }
  ASSERT_TRUE(ready);
  const auto res = init.initialize();
  ASSERT_TRUE(res.has_value()) << res.error();
  EXPECT_TRUE(res->static_init);
  // Gravity in the IMU frame: estimated vs true.
  const Vec3 g_imu_est = res->state.R_world_imu.transpose() * res->state.gravity.vec();
  const Vec3 g_imu_true = q_true.toRotationMatrix().transpose() * Vec3(0, 0, -1);
  const double angle_deg = std::atan2(g_imu_est.normalized().cross(g_imu_true).norm(),
                                      g_imu_est.normalized().dot(g_imu_true)) *
                           kRadToDeg;
  const Vec3 bias_err = res->state.bg - realistic_imu().gyro_bias_initial;
  std::cout << "gravity direction error " << angle_deg << " deg, gyro bias error "
            << bias_err.transpose() << " rad/s\n";
  EXPECT_LT(angle_deg, 0.1);
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(bias_err(i)), 0.1 * std::abs(realistic_imu().gyro_bias_initial(i))) << i;
  }
  // World z up, gravity (0, 0, -g), yaw 0.
  EXPECT_NEAR((res->state.gravity.vec() - Vec3(0, 0, -ImuNoiseConfig{}.gravity)).norm(), 0.0,
              1e-12);
  const Vec3 x_axis_world = res->state.R_world_imu.col(0);
  EXPECT_NEAR(x_axis_world.y(), 0.0, 1e-12);  // heading of the IMU x axis is 0
  EXPECT_GT(x_axis_world.x(), 0.0);
  EXPECT_EQ(res->state.ba, Vec3::Zero());
  EXPECT_EQ(res->state.v_world, Vec3::Zero());
  // Covariance from InitConfig.
  const InitConfig ic;
  EXPECT_NEAR(res->covariance(ErrIdx::kBg, ErrIdx::kBg),
              ic.init_bias_gyr_std * ic.init_bias_gyr_std, 1e-15);
  EXPECT_NEAR(res->covariance(ErrIdx::kBa, ErrIdx::kBa),
              ic.init_bias_acc_std * ic.init_bias_acc_std, 1e-15);
  EXPECT_EQ(res->covariance(ErrIdx::kRotExt, ErrIdx::kRotExt), 0.0);  // not estimated
  EXPECT_EQ(res->state.stamp_ns, imu.samples[res->samples - 1].stamp_ns);
}

TEST(ImuInitializer, MovingStartIsNotStatic) {
  std::vector<Eigen::Quaterniond> q;
  std::vector<Vec3> p;
  for (int i = 0; i < 30; ++i) {
    q.emplace_back(Eigen::AngleAxisd(0.1 * i, Vec3::UnitZ()) *
                   Eigen::AngleAxisd(0.2 * std::sin(0.7 * i), Vec3::UnitX()));
    p.emplace_back(0.3 * std::sin(0.5 * i), 0.1 * i, 0.0);
  }
  const sim::Trajectory moving = sim::Trajectory::from_control_poses(0, 100'000'000, q, p);
  const sim::ImuSimulation imu = sim::simulate_imu(moving, realistic_imu(), 8);
  ImuInitializer init(InitConfig{}, ImuNoiseConfig{}, ExtrinsicConfig{});
  for (const ImuSample& s : imu.samples) {
    if (init.add(s)) break;
  }
  const auto res = init.initialize();
  ASSERT_TRUE(res.has_value()) << res.error();
  EXPECT_FALSE(res->static_init);
  EXPECT_EQ(res->state.bg, Vec3::Zero());
  EXPECT_GT(res->gyro_std_radps.maxCoeff(), InitConfig{}.static_gyro_std);
  // Gravity still points down in world.
  EXPECT_LT(res->state.gravity.direction().z(), -0.999);
}

TEST(ImuInitializer, ErrorsBeforeTheWindowAndInFreeFall) {
  ImuInitializer init(InitConfig{}, ImuNoiseConfig{}, ExtrinsicConfig{});
  EXPECT_FALSE(init.initialize().has_value());
  for (int i = 0; i < 100; ++i) {
    init.add(ImuSample{i * 5'000'000, Vec3::Zero(), Vec3(0, 0, 9.8), false});
  }
  EXPECT_FALSE(init.ready());  // 0.495 s < 1 s
  const auto early = init.initialize();
  ASSERT_FALSE(early.has_value());
  EXPECT_NE(early.error().find("init.window"), std::string::npos);
  ImuInitializer falling(InitConfig{}, ImuNoiseConfig{}, ExtrinsicConfig{});
  for (int i = 0; i < 300; ++i)
    falling.add(ImuSample{i * 5'000'000, Vec3::Zero(), Vec3::Zero(), false});
  ASSERT_TRUE(falling.ready());
  EXPECT_FALSE(falling.initialize().has_value());
}

}  // namespace
}  // namespace liod
