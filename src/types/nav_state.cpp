#include "liod/types/nav_state.hpp"

namespace liod {

NavState boxplus(const NavState& x, const Vec24& dx) {
  NavState out = x;
  out.R_world_imu = math::boxplus(x.R_world_imu, dx.segment<3>(ErrIdx::kRot));
  out.p_world_imu += dx.segment<3>(ErrIdx::kPos);
  out.v_world += dx.segment<3>(ErrIdx::kVel);
  out.bg += dx.segment<3>(ErrIdx::kBg);
  out.ba += dx.segment<3>(ErrIdx::kBa);
  out.gravity = math::boxplus(x.gravity, dx.segment<2>(ErrIdx::kGrav));
  out.R_imu_lidar = math::boxplus(x.R_imu_lidar, dx.segment<3>(ErrIdx::kRotExt));
  out.t_imu_lidar += dx.segment<3>(ErrIdx::kPosExt);
  out.time_offset_s += dx(ErrIdx::kTimeOffset);
  return out;
}

Vec24 boxminus(const NavState& x1, const NavState& x2) {
  Vec24 d;
  d.segment<3>(ErrIdx::kRot) = math::boxminus(x1.R_world_imu, x2.R_world_imu);
  d.segment<3>(ErrIdx::kPos) = x1.p_world_imu - x2.p_world_imu;
  d.segment<3>(ErrIdx::kVel) = x1.v_world - x2.v_world;
  d.segment<3>(ErrIdx::kBg) = x1.bg - x2.bg;
  d.segment<3>(ErrIdx::kBa) = x1.ba - x2.ba;
  d.segment<2>(ErrIdx::kGrav) = math::boxminus(x1.gravity, x2.gravity);
  d.segment<3>(ErrIdx::kRotExt) = math::boxminus(x1.R_imu_lidar, x2.R_imu_lidar);
  d.segment<3>(ErrIdx::kPosExt) = x1.t_imu_lidar - x2.t_imu_lidar;
  d(ErrIdx::kTimeOffset) = x1.time_offset_s - x2.time_offset_s;
  return d;
}

Mat24 boxminus_jacobian(const NavState& x, const NavState& x0) {
  Mat24 J = Mat24::Identity();
  J.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) =
      math::boxminus_jacobians(x.R_world_imu, x0.R_world_imu).J_diff_R1;
  J.block<2, 2>(ErrIdx::kGrav, ErrIdx::kGrav) = math::boxminus_jacobian(x.gravity, x0.gravity);
  J.block<3, 3>(ErrIdx::kRotExt, ErrIdx::kRotExt) =
      math::boxminus_jacobians(x.R_imu_lidar, x0.R_imu_lidar).J_diff_R1;
  return J;
}

Mat24 reset_jacobian(const NavState& x, const Vec24& dx) {
  Mat24 J = Mat24::Identity();
  J.block<3, 3>(ErrIdx::kRot, ErrIdx::kRot) = math::right_jacobian(dx.segment<3>(ErrIdx::kRot));
  J.block<2, 2>(ErrIdx::kGrav, ErrIdx::kGrav) =
      math::reset_jacobian(x.gravity, dx.segment<2>(ErrIdx::kGrav));
  J.block<3, 3>(ErrIdx::kRotExt, ErrIdx::kRotExt) =
      math::right_jacobian(dx.segment<3>(ErrIdx::kRotExt));
  return J;
}

}  // namespace liod
