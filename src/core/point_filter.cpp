#include "liod/core/point_filter.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

#include "liod/core/buffer.hpp"

namespace liod {

int decimation_step(const PreprocessConfig& config, std::size_t sweep_points) {
  if (config.point_filter_num >= 1) return config.point_filter_num;
  const double n = std::round(static_cast<double>(sweep_points) /
                              static_cast<double>(std::max(config.target_points, 1)));
  return static_cast<int>(std::clamp(n, 1.0, 1000.0));
}

std::size_t range_filter(std::span<const LidarPoint> in, const PreprocessConfig& config,
                         std::vector<LidarPoint>& out) {
  out.clear();
  const int step = decimation_step(config, in.size());
  reserve_scratch(out, in.size() / static_cast<std::size_t>(step) + 1);
  const double blind2 = config.blind * config.blind;
  const double max2 = config.max_range * config.max_range;
  std::size_t rejected = 0;
  int phase = 0;
  for (const LidarPoint& p : in) {
    const double r2 = static_cast<double>(p.x) * p.x + static_cast<double>(p.y) * p.y +
                      static_cast<double>(p.z) * p.z;
    if (!std::isfinite(r2) || r2 < blind2 || r2 > max2) {
      ++rejected;
      continue;
    }
    if (phase == 0) out.push_back(p);
    if (++phase == step) phase = 0;
  }
  return rejected;
}

namespace {

constexpr std::int64_t kCellBias = 1 << 20;  // cells in [-2^20, 2^20) map to [0, 2^21)
constexpr std::uint64_t kCellMask = (1ULL << 21) - 1;

std::uint64_t cell_key(double x, double y, double z, double inv) {
  auto c = [inv](double v) {
    return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v * inv)) + kCellBias) &
           kCellMask;
  };
  // +1 keeps every valid key non-zero (0 marks an empty slot).
  return ((c(x) << 42) | (c(y) << 21) | c(z)) + 1;
}

std::uint64_t hash_key(std::uint64_t k) {
  k ^= k >> 33;
  k *= 0xff51afd7ed558ccdULL;
  k ^= k >> 33;
  return k;
}

}  // namespace

void VoxelFilter::filter(std::span<const LidarPoint> in, double voxel_m,
                         std::vector<LidarPoint>& out) {
  out.clear();
  if (in.empty()) return;
  if (!(voxel_m > 0.0)) {
    out.assign(in.begin(), in.end());
    return;
  }
  const double inv = 1.0 / voxel_m;
  const std::size_t capacity = std::bit_ceil(in.size() * 2);
  if (table_.size() < capacity) table_.resize(capacity);
  const std::size_t size = table_.size();  // a power of two
  for (Cell& c : table_) c.key = 0;
  sums_.clear();
  reserve_scratch(sums_, in.size());
  const std::size_t mask = size - 1;
  for (std::size_t i = 0; i < in.size(); ++i) {
    const LidarPoint& p = in[i];
    const std::uint64_t key = cell_key(p.x, p.y, p.z, inv);
    std::size_t slot = hash_key(key) & mask;
    while (table_[slot].key != 0 && table_[slot].key != key) slot = (slot + 1) & mask;
    if (table_[slot].key == 0) {
      table_[slot] = Cell{key, static_cast<std::uint32_t>(sums_.size())};
      sums_.push_back(Sum{0.0, 0.0, 0.0, 0.0, 0U, static_cast<std::uint32_t>(i)});
    }
    Sum& s = sums_[table_[slot].index];
    s.x += p.x;
    s.y += p.y;
    s.z += p.z;
    s.intensity += p.intensity;
    ++s.count;
  }
  reserve_scratch(out, sums_.size());
  for (const Sum& s : sums_) {
    const double n = static_cast<double>(s.count);
    LidarPoint q = in[s.first];
    q.x = static_cast<float>(s.x / n);
    q.y = static_cast<float>(s.y / n);
    q.z = static_cast<float>(s.z / n);
    q.intensity = static_cast<float>(s.intensity / n);
    out.push_back(q);
  }
}

}  // namespace liod
