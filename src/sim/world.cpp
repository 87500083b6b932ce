/// @file world.cpp
/// Agents' motion as functions of time, foliage spans and the rough-ground height field.

#include "liod/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "smootherstep.hpp"

namespace liod::sim {
namespace {

using detail::kSmootherstepPeakSlope;
using detail::smootherstep;
using detail::smootherstep_integral;
using detail::smootherstep_slope;

/// Parked cars: peak acceleration while pulling out [m/s^2] and the lane change's duration [s].
constexpr double kPullOutAccel_mps2 = 2.0;
constexpr double kPullOutLateral_s = 4.0;
/// An agent is active while it is farther than this from the guide's ends [m].
constexpr double kGuideEndMargin_m = 3.0;
/// Cars ride this high above the ground (the box's underside) [m].
constexpr double kCarGroundGap_m = 0.2;

}  // namespace

std::string_view agent_kind_name(AgentKind kind) {
  switch (kind) {
    case AgentKind::kCar:
      return "car";
    case AgentKind::kParkedCar:
      return "parked_car";
    case AgentKind::kPedestrian:
      return "pedestrian";
  }
  return "unknown";
}

Agent::State Agent::state(StampNs t_ns) const {
  State out;
  if (!guide || guide->size() < 2) return out;
  const double tau = to_seconds(t_ns - t_ref_ns);
  double s = s0_m;
  double s_rate = speed_mps;  // |ds/dt|
  double lat = lateral_m;
  double lat_rate = 0.0;
  if (kind == AgentKind::kParkedCar) {
    const double t_acc = kSmootherstepPeakSlope * speed_mps / kPullOutAccel_mps2;
    if (tau <= 0.0) {
      lat = parked_lateral_m;
      s_rate = 0.0;
    } else {
      const double dist = tau < t_acc ? speed_mps * t_acc * smootherstep_integral(tau / t_acc)
                                      : speed_mps * (0.5 * t_acc + tau - t_acc);
      s = s0_m + direction * dist;
      s_rate = speed_mps * smootherstep(tau / t_acc);
      const double x = tau / kPullOutLateral_s;
      lat = parked_lateral_m + (lateral_m - parked_lateral_m) * smootherstep(x);
      lat_rate = (lateral_m - parked_lateral_m) * smootherstep_slope(x) / kPullOutLateral_s;
    }
  } else {
    s = s0_m + direction * speed_mps * tau;
  }
  const auto n = static_cast<double>(guide->size() - 1);
  out.s_m = s;
  out.lateral_m = lat;
  out.active = s >= kGuideEndMargin_m && s <= n - kGuideEndMargin_m;
  const double sc = std::clamp(s, 0.0, n);
  const auto i = static_cast<std::size_t>(std::min(std::floor(sc), n - 1.0));
  const double f = sc - static_cast<double>(i);
  const LanePoint& a = (*guide)[i];
  const LanePoint& b = (*guide)[i + 1];
  const Eigen::Vector2d xy = a.xy + f * (b.xy - a.xy);
  Eigen::Vector2d tangent = a.tangent + f * (b.tangent - a.tangent);
  tangent = tangent.norm() > 1e-9 ? tangent.normalized() : a.tangent;
  const Eigen::Vector2d left(-tangent.y(), tangent.x());
  const double ground_z = a.ground_z + f * (b.ground_z - a.ground_z);
  const Eigen::Vector2d velocity = direction * s_rate * tangent + lat_rate * left;
  const Eigen::Vector2d heading = velocity.norm() > 1e-6 ? velocity : direction * tangent;
  const double z = ground_z + half_extents.z() + (cylinder ? 0.0 : kCarGroundGap_m);
  const Eigen::Vector2d p = xy + lat * left;
  out.T_world_agent =
      Eigen::Translation3d(p.x(), p.y(), z) *
      Eigen::AngleAxisd(std::atan2(heading.y(), heading.x()), Eigen::Vector3d::UnitZ());
  return out;
}

Box Agent::box_at(const Eigen::Isometry3d& T_world_agent) const {
  Box b;
  b.T_world_box = T_world_agent;
  b.half_extents = half_extents;
  b.material.reflectivity = reflectivity;
  return b;
}

Cylinder Agent::cylinder_at(const Eigen::Isometry3d& T_world_agent) const {
  Cylinder c;
  c.base_center = T_world_agent.translation() - Eigen::Vector3d(0.0, 0.0, half_extents.z());
  c.axis = Eigen::Vector3d::UnitZ();
  c.radius = half_extents.x();
  c.height = 2.0 * half_extents.z();
  c.material.reflectivity = reflectivity;
  return c;
}

bool Agent::intersect(const Ray& ray, StampNs t_ns, double t_min, double t_max, Hit& hit) const {
  const State s = state(t_ns);
  if (!s.active) return false;
  const bool ok = cylinder
                      ? intersect_primitive(cylinder_at(s.T_world_agent), ray, t_min, t_max, hit)
                      : intersect_primitive(box_at(s.T_world_agent), ray, t_min, t_max, hit);
  if (ok) hit.primitive_id = id;
  return ok;
}

double RoughGround::height(const Eigen::Vector2d& xy) const {
  double sum = 0.0;
  for (const Term& k : terms) sum += k.weight * std::sin(k.k.dot(xy) + k.phase);
  return amplitude_m * (1.0 + sum);
}

Eigen::Vector2d RoughGround::gradient(const Eigen::Vector2d& xy) const {
  Eigen::Vector2d g = Eigen::Vector2d::Zero();
  for (const Term& k : terms) g += k.weight * std::cos(k.k.dot(xy) + k.phase) * k.k;
  return amplitude_m * g;
}

bool RoughGround::is_ground(std::uint32_t primitive_id) const {
  return std::binary_search(ground_ids.begin(), ground_ids.end(), primitive_id);
}

bool WorldEffects::intersect_agents(const Ray& ray, StampNs t_ns, double t_min, double t_max,
                                    Hit& hit, std::size_t* which) const {
  bool found = false;
  double best = t_max;
  for (std::size_t i = 0; i < agents.size(); ++i) {
    Hit h;
    if (agents[i].intersect(ray, t_ns, t_min, best, h)) {
      hit = h;
      best = h.distance;
      found = true;
      if (which != nullptr) *which = i;
    }
  }
  return found;
}

bool WorldEffects::foliage_span(std::uint32_t id, const Ray& ray, double t_min, double& t_in,
                                double& t_out) const {
  Hit entry;
  if (!foliage.intersect_one(id, ray, t_min, 1e30, entry)) return false;
  Hit exit;
  if (foliage.intersect_one(id, ray, entry.distance, 1e30, exit)) {
    t_in = entry.distance;
    t_out = exit.distance;
  } else {  // the ray started inside: the first hit is where it leaves
    t_in = t_min;
    t_out = entry.distance;
  }
  return true;
}

double WorldEffects::rough_ground_hit(const Ray& ray, double t, Eigen::Vector3d& normal) const {
  const RoughGround& g = rough_ground;
  const double c = -normal.dot(ray.direction);  // normal faces the ray: c > 0
  if (!(c > 1e-6)) return t;
  // gap(s) = height above the flat ground - h: >= 0 where the ray is 2A above the ground, <= 0
  // at the flat hit (h >= 0). March with steps that cannot pass a root (gap / (c + |grad h|
  // bound)), but at least kMinStep_m (a crest thinner than that along the ray may be missed),
  // to the first sign change, then refine.
  const auto gap = [&](double s) {
    return (t - s) * c - g.height((ray.origin + s * ray.direction).head<2>());
  };
  constexpr double kMinStep_m = 0.02;
  constexpr int kMaxSteps = 1000;
  const double slope = c + g.lipschitz;
  double lo = std::max(0.0, t - 2.0 * g.amplitude_m / c);
  double hi = t;
  double g_lo = gap(lo);
  double g_hi = gap(hi);
  for (int i = 0; i < kMaxSteps && g_lo > 0.0; ++i) {
    const double next = std::min(t, lo + std::max(g_lo / slope, kMinStep_m));
    const double g_next = next < t ? gap(next) : g_hi;
    if (g_next <= 0.0) {
      hi = next;
      g_hi = g_next;
      break;
    }
    lo = next;
    g_lo = g_next;
  }
  // Regula falsi with the Illinois modification (superlinear, keeps the bracket).
  constexpr int kRefinements = 30;
  constexpr double kTolerance_m = 1e-6;
  int side = 0;
  for (int i = 0; i < kRefinements && g_lo > 0.0 && hi - lo > 1e-9; ++i) {
    const double m = lo + (hi - lo) * g_lo / (g_lo - g_hi);
    const double g_m = gap(m);
    if (std::abs(g_m) < kTolerance_m) {
      lo = hi = m;
      break;
    }
    if (g_m > 0.0) {
      lo = m;
      g_lo = g_m;
      if (side == 1) g_hi *= 0.5;
      side = 1;
    } else {
      hi = m;
      g_hi = g_m;
      if (side == -1) g_lo *= 0.5;
      side = -1;
    }
  }
  const double tc = hi;
  const Eigen::Vector2d grad = g.gradient((ray.origin + tc * ray.direction).head<2>());
  const Eigen::Vector3d n = (normal - Eigen::Vector3d(grad.x(), grad.y(), 0.0)).normalized();
  normal = n.dot(ray.direction) > 0.0 ? Eigen::Vector3d(-n) : n;
  return tc;
}

}  // namespace liod::sim
