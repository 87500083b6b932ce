#include "liod/core/free_space_carver.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>

#include "liod/core/buffer.hpp"

namespace liod {
namespace {

constexpr float kPi = 3.14159265358979323846F;
constexpr float kInf = std::numeric_limits<float>::infinity();
/// Probes of the miss table before a point is given up on for this scan.
constexpr std::size_t kMaxProbes = 16;
/// Reservation of the map points of the carving cube: this many voxel layers over its face, at
/// most kMaxReservedCandidates points; and of the points deleted by one call.
constexpr double kReservedLayers = 8.0;
constexpr double kMaxReservedCandidates = 4194304.0;
constexpr std::size_t kReservedDeletes = 8192;

/// atan2(y, x) to about 1e-5 rad (a minimax polynomial of atan on [0, 1] with octant
/// reduction): plenty for degree-sized bins, several times cheaper than std::atan2.
float fast_atan2(float y, float x) {
  const float ax = std::abs(x);
  const float ay = std::abs(y);
  const float mx = std::max(ax, ay);
  if (mx == 0.0F) return 0.0F;
  const float a = std::min(ax, ay) / mx;
  const float s = a * a;
  float r = ((-0.0464964749F * s + 0.15931422F) * s - 0.327622764F) * s * a + a;
  if (ay > ax) r = 0.5F * kPi - r;
  if (x < 0.0F) r = kPi - r;
  return y < 0.0F ? -r : r;
}

std::size_t hash_point(const Eigen::Vector3f& p) {
  std::uint64_t h = std::bit_cast<std::uint32_t>(p.x());
  h = h * 0x9E3779B97F4A7C15ULL ^ std::bit_cast<std::uint32_t>(p.y());
  h = h * 0x9E3779B97F4A7C15ULL ^ std::bit_cast<std::uint32_t>(p.z());
  h ^= h >> 29;
  return static_cast<std::size_t>(h * 0xBF58476D1CE4E5B9ULL);
}

}  // namespace

FreeSpaceCarver::FreeSpaceCarver(const CarveConfig& config) : config_(config) {
  const double bin = std::clamp(config_.bin_deg, 0.1, 10.0);
  n_az_ = static_cast<int>(std::ceil(360.0 / bin));
  n_el_ = static_cast<int>(std::ceil(180.0 / bin));
  inv_bin_rad_ = static_cast<float>(180.0 / (bin * 3.14159265358979323846));
  if (enabled()) {
    nearest_.assign(static_cast<std::size_t>(n_az_) * static_cast<std::size_t>(n_el_), kInf);
    dilated_ = nearest_;
    row_min_ = nearest_;
    table_.resize(std::bit_ceil(std::max<std::size_t>(config_.table_slots, 64)));
    // The map points of the carving cube: a few surface layers of voxels over its face (the
    // pages stay untouched until used), so that a growing map does not reallocate per scan.
    const double per_side = 2.0 * config_.range / std::max(config_.voxel_m, 0.05);
    candidates_.reserve(static_cast<std::size_t>(
        std::min(kReservedLayers * per_side * per_side, kMaxReservedCandidates)));
    to_delete_.reserve(kReservedDeletes);
  }
}

int FreeSpaceCarver::bin_of(const Eigen::Vector3f& p, float& range) const {
  const float horizontal = std::sqrt(p.x() * p.x() + p.y() * p.y());
  range = std::sqrt(horizontal * horizontal + p.z() * p.z());
  if (!(range > 0.0F) || !std::isfinite(range)) return -1;
  const float az = fast_atan2(p.y(), p.x()) + kPi;              // [0, 2 pi]
  const float el = fast_atan2(p.z(), horizontal) + 0.5F * kPi;  // [0, pi]
  const int a = std::min(static_cast<int>(az * inv_bin_rad_), n_az_ - 1);
  const int e = std::min(static_cast<int>(el * inv_bin_rad_), n_el_ - 1);
  return e * n_az_ + a;
}

FreeSpaceCarver::Slot* FreeSpaceCarver::slot_of(const Eigen::Vector3f& p, bool claim) {
  const std::size_t mask = table_.size() - 1;
  std::size_t i = hash_point(p) & mask;
  for (std::size_t probe = 0; probe < kMaxProbes; ++probe, i = (i + 1) & mask) {
    Slot& s = table_[i];
    if (s.used && s.p == p) return &s;
    if (!s.used) {
      if (!claim) return nullptr;
      s.used = true;
      s.p = p;
      s.misses = 0;
      ++used_slots_;
      return &s;
    }
  }
  return nullptr;
}

CarveStats FreeSpaceCarver::carve(LocalMap& map, const Eigen::Matrix3d& R_map_lidar,
                                  const Eigen::Vector3d& t_map_lidar,
                                  std::span<const LidarPoint> points_lidar) {
  CarveStats stats;
  if (!enabled() || points_lidar.empty()) return stats;
  ++scan_;
  // The scan's range image and its 3x3 minimum (azimuth wraps around, elevation does not). Only
  // the elevation rows that hold returns (a LiDAR's vertical field of view) and their neighbours
  // are filled and filtered; the rest of both images stays at infinity from the last call's reset.
  const std::size_t n_az = static_cast<std::size_t>(n_az_);
  std::fill(nearest_.begin() + static_cast<std::ptrdiff_t>(rows_lo_ * n_az),
            nearest_.begin() + static_cast<std::ptrdiff_t>(rows_hi_ * n_az), kInf);
  std::fill(dilated_.begin() + static_cast<std::ptrdiff_t>(dilated_lo_ * n_az),
            dilated_.begin() + static_cast<std::ptrdiff_t>(dilated_hi_ * n_az), kInf);
  int e_lo = n_el_;
  int e_hi = -1;
  for (const LidarPoint& lp : points_lidar) {
    float r = 0.0F;
    const int b = bin_of(Eigen::Vector3f(lp.x, lp.y, lp.z), r);
    if (b < 0) continue;
    float& n = nearest_[static_cast<std::size_t>(b)];
    n = std::min(n, r);
    const int e = b / n_az_;
    e_lo = std::min(e_lo, e);
    e_hi = std::max(e_hi, e);
  }
  rows_lo_ = 0;
  rows_hi_ = 0;
  dilated_lo_ = 0;
  dilated_hi_ = 0;
  if (e_hi >= e_lo) {
    rows_lo_ = static_cast<std::size_t>(e_lo);
    rows_hi_ = static_cast<std::size_t>(e_hi) + 1;
    dilated_lo_ = static_cast<std::size_t>(std::max(e_lo - 1, 0));
    dilated_hi_ = static_cast<std::size_t>(std::min(e_hi + 1, n_el_ - 1)) + 1;
    // Separable: the azimuth minimum of three per row, then the elevation minimum of three rows.
    for (std::size_t e = rows_lo_; e < rows_hi_; ++e) {
      const float* row = &nearest_[e * n_az];
      float* out = &row_min_[e * n_az];
      out[0] = std::min({row[n_az - 1], row[0], row[n_az > 1 ? 1 : 0]});
      for (std::size_t a = 1; a + 1 < n_az; ++a)
        out[a] = std::min({row[a - 1], row[a], row[a + 1]});
      if (n_az > 1) out[n_az - 1] = std::min({row[n_az - 2], row[n_az - 1], row[0]});
    }
    for (std::size_t e = dilated_lo_; e < dilated_hi_; ++e) {
      float* out = &dilated_[e * n_az];
      const std::size_t de_lo = std::max(e, rows_lo_ + 1) - 1;  // max(e - 1, rows_lo_)
      const std::size_t de_hi = std::min(e + 2, rows_hi_);      // min(e + 1, rows_hi_ - 1) + 1
      for (std::size_t de = de_lo; de < de_hi; ++de) {
        const float* in = &row_min_[de * n_az];
        for (std::size_t a = 0; a < n_az; ++a) out[a] = std::min(out[a], in[a]);
      }
    }
  }
  if (used_slots_ * 2 > table_.size()) {
    std::fill(table_.begin(), table_.end(), Slot{});
    used_slots_ = 0;
    ++table_resets_;
  }

  // The map points around the sensor.
  const Eigen::Vector3f c = t_map_lidar.cast<float>();
  const float range = static_cast<float>(config_.range);
  Aabb3f box;
  box.min = c.array() - range;
  box.max = c.array() + range;
  reserve_scratch(candidates_, map.valid_size() / 4);  // past the reservation: rarely
  map.box_search(box, candidates_);
  const Eigen::Matrix3f R_lidar_map = R_map_lidar.transpose().cast<float>();
  const float margin = static_cast<float>(config_.margin);
  const float blind = static_cast<float>(config_.blind);
  // Squares a little past the bounds: the exact test on the range follows.
  const float range_sq = range * range * (1.0F + 1e-5F);
  const float blind_sq = blind * blind * (1.0F - 1e-5F);
  to_delete_.clear();
  for (const Eigen::Vector3f& p : candidates_) {
    const Eigen::Vector3f q = R_lidar_map * (p - c);
    // Out of the carving sphere or in the blind zone: rejected before the angles are computed.
    const float d2 = q.squaredNorm();
    if (!(d2 <= range_sq) || d2 < blind_sq) continue;
    float d = 0.0F;
    const int b = bin_of(q, d);
    if (b < 0 || d > range || d < blind) continue;
    ++stats.tested;
    const float around = dilated_[static_cast<std::size_t>(b)];
    if (around == kInf) continue;  // no return near this direction: no evidence
    if (d + margin < around) {
      ++stats.missed;
      Slot* s = slot_of(p, true);
      if (s == nullptr || s->scan == scan_) continue;  // no room, or counted (a duplicate)
      s->scan = scan_;
      if (++s->misses >= config_.misses) {
        to_delete_.push_back(p);
        // A tombstone until the next reset: a NaN key matches nothing, and the slot stays in
        // use so that the probe chains through it stay intact.
        s->p = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
      }
    } else if (std::abs(d - nearest_[static_cast<std::size_t>(b)]) <= margin) {
      if (Slot* s = slot_of(p, false); s != nullptr) {
        s->misses = 0;
        s->scan = scan_;
      }
    }
  }
  if (!to_delete_.empty()) stats.deleted = map.delete_points(to_delete_);
  return stats;
}

}  // namespace liod
