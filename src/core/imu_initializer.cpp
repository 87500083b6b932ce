#include "liod/core/imu_initializer.hpp"

#include <cmath>
#include <string>

namespace liod {

using math::Mat3;
using math::Vec3;

ImuInitializer::ImuInitializer(const InitConfig& init, const ImuNoiseConfig& imu,
                               const ExtrinsicConfig& extrinsic, const ImuInitStd& std_dev)
    : init_(init), imu_(imu), extrinsic_(extrinsic), std_(std_dev) {}

bool ImuInitializer::add(const ImuSample& sample) {
  if (!sample.gyro_radps.allFinite() || !sample.accel_mps2.allFinite()) return ready();
  if (n_ > 0 && sample.stamp_ns < last_ns_) return ready();
  if (n_ == 0) first_ns_ = sample.stamp_ns;
  last_ns_ = sample.stamp_ns;
  ++n_;
  const double inv_n = 1.0 / static_cast<double>(n_);
  const Vec3 dg = sample.gyro_radps - mean_gyro_;
  mean_gyro_ += dg * inv_n;
  m2_gyro_ += dg.cwiseProduct(sample.gyro_radps - mean_gyro_);
  const Vec3 da = sample.accel_mps2 - mean_acc_;
  mean_acc_ += da * inv_n;
  m2_acc_ += da.cwiseProduct(sample.accel_mps2 - mean_acc_);
  return ready();
}

bool ImuInitializer::ready() const {
  return n_ >= 2 && to_seconds(last_ns_ - first_ns_) >= init_.window;
}

void ImuInitializer::reset() {
  n_ = 0;
  mean_gyro_.setZero();
  mean_acc_.setZero();
  m2_gyro_.setZero();
  m2_acc_.setZero();
}

std::expected<ImuInitResult, std::string> ImuInitializer::initialize() const {
  if (!ready()) {
    return std::unexpected("imu_initializer: " + std::to_string(n_) + " samples over " +
                           std::to_string(n_ > 0 ? to_seconds(last_ns_ - first_ns_) : 0.0) +
                           " s, need init.window = " + std::to_string(init_.window) + " s");
  }
  const double f_norm = mean_acc_.norm();
  if (!(f_norm > 0.1 * imu_.gravity)) {
    return std::unexpected("imu_initializer: mean specific force " + std::to_string(f_norm) +
                           " m/s^2 is too small to give a gravity direction (gravity " +
                           std::to_string(imu_.gravity) + " m/s^2)");
  }
  ImuInitResult out;
  out.samples = n_;
  const double var_scale = 1.0 / static_cast<double>(n_ - 1);
  out.gyro_std_radps = (m2_gyro_ * var_scale).cwiseSqrt();
  out.acc_std_mps2 = (m2_acc_ * var_scale).cwiseSqrt();
  out.static_init = out.gyro_std_radps.maxCoeff() < init_.static_gyro_std &&
                    out.acc_std_mps2.maxCoeff() < init_.static_acc_std;

  const Vec3 f = mean_acc_ / f_norm;
  const double roll = std::atan2(f.y(), f.z());
  const double pitch = std::atan2(-f.x(), std::hypot(f.y(), f.z()));
  NavState& x = out.state;
  x.stamp_ns = last_ns_;
  x.R_world_imu = (Eigen::AngleAxisd(pitch, Vec3::UnitY()) * Eigen::AngleAxisd(roll, Vec3::UnitX()))
                      .toRotationMatrix();
  x.p_world_imu.setZero();
  x.v_world.setZero();
  x.bg = out.static_init ? mean_gyro_ : Vec3::Zero();
  x.ba.setZero();
  x.gravity = math::S2::create(Vec3(0.0, 0.0, -1.0), imu_.gravity, math::S2::default_pole())
                  .value_or(math::S2(Vec3(0.0, 0.0, -imu_.gravity)));
  x.R_imu_lidar = extrinsic_.extrinsic_R;
  x.t_imu_lidar = extrinsic_.extrinsic_T;
  x.time_offset_s = extrinsic_.time_offset;

  Vec24 sigma = Vec24::Zero();
  sigma.segment<3>(ErrIdx::kRot).setConstant(std_.rot_rad);
  sigma.segment<3>(ErrIdx::kPos).setConstant(init_.init_pos_std);
  sigma.segment<3>(ErrIdx::kVel)
      .setConstant(out.static_init ? std_.vel_static_mps : std_.vel_moving_mps);
  sigma.segment<3>(ErrIdx::kBg).setConstant(init_.init_bias_gyr_std);
  sigma.segment<3>(ErrIdx::kBa).setConstant(init_.init_bias_acc_std);
  sigma.segment<2>(ErrIdx::kGrav).setConstant(std_.gravity_rad);
  if (extrinsic_.extrinsic_est_en) {
    sigma.segment<3>(ErrIdx::kRotExt).setConstant(std_.rot_ext_rad);
    sigma.segment<3>(ErrIdx::kPosExt).setConstant(std_.pos_ext_m);
  }
  if (extrinsic_.time_offset_est_en) sigma(ErrIdx::kTimeOffset) = std_.time_offset_s;
  out.covariance = sigma.cwiseAbs2().asDiagonal();
  return out;
}

}  // namespace liod
