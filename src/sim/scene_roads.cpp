/// @file scene_roads.cpp
/// Tunnel and highway scenes: long structures that follow the guide path in tiles.

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include "scene_builder.hpp"

namespace liod::sim::detail {
namespace {

/// Tiles of long structures along the guide are at most this long [m], and turn by at most
/// kTileTurn_rad over their length.
constexpr double kTile_m = 10.0;
constexpr double kTileTurn_rad = 0.02;

/// Adds a structural box (no occupancy) unless it would come closer to the path than the
/// clearance (tiles at the inside of a sharp turn): there the structure has a gap.
bool add_structural(Builder& b, const Box& box) {
  if (!b.clear_of_path(footprint(box), b.clearance_m())) return false;
  b.scene.add(box);
  return true;
}

/// A vertical strip along the guide from arc s0 to s1: boxes of at most kTile_m, centred
/// `lateral` left of the guide, `half_width` thick, from z_lo to z_hi above the local ground.
/// Added to the scene directly (structural: no occupancy), returns the number of tiles.
int add_strip(Builder& b, const Guide& guide, double s0, double s1, double lateral,
              double half_width, double z_lo, double z_hi, float reflectivity) {
  int n = 0;
  double sb = s0;
  for (double sa = s0; sa < s1 - 1e-6; sa = sb) {
    sb = std::min(s1, sa + kGuideStep_m);
    while (sb < std::min(s1, sa + kTile_m) &&
           std::acos(std::clamp(guide.at(sa).tangent.dot(guide.at(sb + kGuideStep_m).tangent), -1.0,
                                1.0)) < kTileTurn_rad) {
      sb = std::min(s1, sb + kGuideStep_m);
    }
    const GuideSample& ga = guide.at(sa);
    const GuideSample& gb = guide.at(sb);
    const Eigen::Vector2d pa = ga.offset(sa - std::round(sa), lateral);
    const Eigen::Vector2d pb = gb.offset(sb - std::round(sb), lateral);
    const Eigen::Vector2d d = pb - pa;
    if (d.norm() < 1e-6) continue;
    const double ground = 0.5 * (ga.ground_z + gb.ground_z);
    if (add_structural(
            b, make_box(0.5 * (pa + pb), ground + z_lo, ground + z_hi, std::atan2(d.y(), d.x()),
                        0.5 * d.norm() + 0.05, half_width, reflectivity))) {
      ++n;
    }
  }
  return n;
}

/// [s0, s1] minus the (sorted, disjoint) gaps.
std::vector<std::pair<double, double>> minus_gaps(double s0, double s1,
                                                  std::vector<std::pair<double, double>> gaps) {
  std::sort(gaps.begin(), gaps.end());
  std::vector<std::pair<double, double>> out;
  double at = s0;
  for (const auto& [a, e] : gaps) {
    if (a > at) out.emplace_back(at, std::min(a, s1));
    at = std::max(at, e);
  }
  if (at < s1) out.emplace_back(at, s1);
  return out;
}

/// A box across the guide at arc s: from lateral l0 to l1, `half_along` thick along the guide.
Box cross_box(const GuideSample& g, double along, double l0, double l1, double half_along,
              double z_lo, double z_hi, float reflectivity) {
  return make_box(g.offset(along, 0.5 * (l0 + l1)), g.ground_z + z_lo, g.ground_z + z_hi, g.yaw(),
                  half_along, 0.5 * std::abs(l1 - l0), reflectivity);
}

}  // namespace

/// Tunnel: a two-lane tube (road, walls, flat ceiling in tiles) following the guide; the sensor
/// drives in the right lane, the oncoming lane lies 3.6 m to its left. Features (niches, signs,
/// lamp groups, cross-passages) only every 40-80 m.
void generate_tunnel(Builder& b, Guide& guide, const Extent& path_extent) {
  Random& rng = b.rng;
  add_ground(b, guide, path_extent, 40.0);
  const double c = b.clearance_m();
  const double right_face = -(c + 0.3);
  const double left_face = std::max(c + 0.3, 5.85);
  const double height = rng.uniform(5.5, 6.2);
  const float wall_refl = rng.uniform_f(0.45, 0.65);
  const float ceiling_refl = rng.uniform_f(0.3, 0.5);
  constexpr double kWall_m = 0.4;
  const double s_end = guide.length();
  const double path_s0 = std::ceil(kTunnelGuideExtension_m / kGuideStep_m) * kGuideStep_m;

  // Features first: they cut gaps into the walls.
  std::vector<std::pair<double, double>> gaps_left;
  std::vector<std::pair<double, double>> gaps_right;
  double s = rng.uniform(20.0, 60.0);
  while (s < s_end - 20.0) {
    const GuideSample& g = guide.at(s);
    const double kind = rng.uniform();
    const char* name = "";
    if (kind < 0.3) {  // an emergency niche in the right wall, 3 m wide, 1.2 m deep, 2.5 m high
      name = "niche";
      gaps_right.emplace_back(s - 1.5, s + 1.5);
      const double back = right_face - 1.2;
      add_structural(b,
                     cross_box(g, 0.0, back - kWall_m, back, 1.5 + kWall_m, -0.5, 2.6, wall_refl));
      for (const double along : {-1.5 - 0.5 * kWall_m, 1.5 + 0.5 * kWall_m}) {
        add_structural(b, cross_box(g, along, back - kWall_m, right_face, 0.5 * kWall_m, -0.5,
                                    height + 0.5, wall_refl));
      }
      add_structural(b, cross_box(g, 0.0, right_face - kWall_m, right_face, 1.5, 2.5, height + 0.5,
                                  wall_refl));
    } else if (kind < 0.55) {  // a reflective sign on one wall
      name = "sign";
      const bool left = rng.chance(0.5);
      const double face = left ? left_face : right_face;
      const double proud = left ? -0.1 : 0.1;
      add_structural(b, cross_box(g, 0.0, face, face + proud, 1.0, 3.0, 4.0, kSignReflectivity));
    } else if (kind < 0.8) {  // a group of three lamps under the ceiling, above the other lane
      name = "lamps";
      for (const double along : {-3.0, 0.0, 3.0}) {
        add_structural(b, cross_box(g, along, left_face - 1.3, left_face - 1.0, 0.6, height - 0.4,
                                    height - 0.25, 0.8F));
      }
    } else {  // a cross-passage through the left wall: 4 m wide, 3 m high, 15 m long
      name = "cross_passage";
      gaps_left.emplace_back(s - 2.0, s + 2.0);
      const double end = left_face + 15.0;
      for (const double along : {-2.0 - 0.5 * kWall_m, 2.0 + 0.5 * kWall_m}) {
        add_structural(
            b, cross_box(g, along, left_face, end, 0.5 * kWall_m, -0.5, height + 0.5, wall_refl));
      }
      add_structural(b, cross_box(g, 0.0, end, end + kWall_m, 2.0 + kWall_m, -0.5, 3.5, wall_refl));
      add_structural(
          b, cross_box(g, 0.0, left_face, left_face + kWall_m, 2.0, 3.0, height + 0.5, wall_refl));
      Rect roof = horizontal_rect({0.0, 0.0, g.ground_z + 3.0}, 1.0, 1.0, ceiling_refl);
      const Eigen::Vector2d mid = g.offset(0.0, 0.5 * (left_face + end));
      roof.center.head<2>() = mid;
      roof.axis_u = {g.tangent.x(), g.tangent.y(), 0.0};
      roof.axis_v = {-g.tangent.y(), g.tangent.x(), 0.0};
      roof.half_u = 2.0 + kWall_m;
      roof.half_v = 0.5 * (end - left_face);
      b.scene.add(roof);
    }
    b.features.push_back({s - path_s0, g.p.head<2>(), name});
    s += rng.uniform(40.0, 80.0);
  }

  // Walls with their gaps, the ceiling in tiles, and end walls.
  for (const auto& [a, e] : minus_gaps(0.0, s_end, gaps_right)) {
    add_strip(b, guide, a, e, right_face - 0.5 * kWall_m, 0.5 * kWall_m, -0.5, height + 0.5,
              wall_refl);
  }
  for (const auto& [a, e] : minus_gaps(0.0, s_end, gaps_left)) {
    add_strip(b, guide, a, e, left_face + 0.5 * kWall_m, 0.5 * kWall_m, -0.5, height + 0.5,
              wall_refl);
  }
  for (double sa = 0.0; sa < s_end - 1e-6; sa += kTile_m) {
    const double sb = std::min(s_end, sa + kTile_m);
    const GuideSample& ga = guide.at(sa);
    const GuideSample& gb = guide.at(sb);
    const double mid_lat = 0.5 * (left_face + right_face);
    const Eigen::Vector2d pa = ga.offset(0.0, mid_lat);
    const Eigen::Vector2d pb = gb.offset(0.0, mid_lat);
    const Eigen::Vector2d d = pb - pa;
    if (d.norm() < 1e-6) continue;
    Rect r = horizontal_rect({0.0, 0.0, 0.5 * (ga.ground_z + gb.ground_z) + height}, 1.0, 1.0,
                             ceiling_refl);
    r.center.head<2>() = 0.5 * (pa + pb);
    const Eigen::Vector2d u = d.normalized();
    r.axis_u = {u.x(), u.y(), 0.0};
    r.axis_v = {-u.y(), u.x(), 0.0};
    r.half_u = 0.5 * d.norm() + 0.05;
    r.half_v = 0.5 * (left_face - right_face) + kWall_m;
    b.scene.add(r);
  }
  for (const double s_wall : {0.0, s_end}) {
    add_structural(b, cross_box(guide.at(s_wall), 0.0, right_face - kWall_m, left_face + kWall_m,
                                0.5 * kWall_m, -0.5, height + 0.5, wall_refl));
  }
}

/// Highway: the sensor in the right lane of a dual carriageway. Guard rail on the right, a
/// median barrier with light poles on the left, the far carriageway and its rail beyond; sparse
/// signs, noise-wall stretches and trees.
void generate_highway(Builder& b, Guide& guide, const Extent& path_extent) {
  Random& rng = b.rng;
  add_ground(b, guide, path_extent, 80.0);
  const double c = b.clearance_m();
  const double rail = -std::max(c + 0.2, 3.2);
  const double median = std::max(c + 0.5, 6.0);
  const double s_end = guide.length();
  add_strip(b, guide, 0.0, s_end, rail, 0.05, 0.5, 0.85, 0.6F);          // guard rail
  add_strip(b, guide, 0.0, s_end, median, 0.3, 0.0, 0.9, 0.45F);         // median barrier
  add_strip(b, guide, 0.0, s_end, median + 8.8, 0.05, 0.5, 0.85, 0.6F);  // far rail
  // Light poles on the median.
  for (double s = rng.uniform(0.0, 60.0); s < s_end; s += rng.uniform(50.0, 70.0)) {
    const GuideSample& g = guide.at(s);
    Object pole;
    pole.cylinders.push_back(make_post(g.offset(0.0, median), g.ground_z, 10.0, 0.12, 0.5F));
    b.commit(pole, true, 0.1);
  }
  // Signs on two posts beyond the rail.
  for (double s = rng.uniform(50.0, 300.0); s < s_end; s += rng.uniform(200.0, 500.0)) {
    const GuideSample& g = guide.at(s);
    Object sign;
    const double lat = rail - rng.uniform(1.5, 3.0);
    for (const double along : {-1.4, 1.4}) {
      sign.cylinders.push_back(make_post(g.offset(along, lat), g.ground_z, 4.5, 0.08, 0.5F));
    }
    sign.boxes.push_back(make_box(g.offset(0.0, lat + 0.15), g.ground_z + 2.5, g.ground_z + 4.5,
                                  g.yaw(), 1.6, 0.05, kSignReflectivity));
    b.commit(sign);
  }
  // Noise walls on some 300 m sections, trees elsewhere.
  for (double s0 = 0.0; s0 < s_end; s0 += 300.0) {
    const double s1 = std::min(s_end, s0 + 300.0);
    if (rng.chance(0.3)) {
      add_strip(b, guide, s0 + rng.uniform(0.0, 50.0), s1, rail - 6.0, 0.15, -0.2, 4.0, 0.4F);
      continue;
    }
    for (double s = s0 + rng.uniform(0.0, 30.0); s < s1; s += rng.uniform(15.0, 50.0)) {
      const GuideSample& g = guide.at(s);
      add_tree(b, g.offset(0.0, rail - rng.uniform(8.0, 35.0)), g.ground_z);
    }
  }
  for (double s = rng.uniform(0.0, 30.0); s < s_end; s += rng.uniform(20.0, 60.0)) {
    const GuideSample& g = guide.at(s);
    add_tree(b, g.offset(0.0, median + rng.uniform(14.0, 40.0)), g.ground_z);
  }
}

}  // namespace liod::sim::detail
