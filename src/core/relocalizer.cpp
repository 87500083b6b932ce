#include "liod/core/relocalizer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <queue>
#include <unordered_map>
#include <vector>

#include "liod/core/ikd_tree.hpp"
#include "liod/core/point_to_plane.hpp"

namespace liod {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
/// Largest coarse grid of one search (the medium grid has 8 times as many cells, a byte each).
constexpr double kMaxCoarseCells = 8.0 * 1024.0 * 1024.0;

/// A pose hypothesis: world = Rz(yaw) * levelled + t.
struct Hypothesis {
  double score = 0.0;
  double yaw = 0.0;
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
};

/// A dense 3-D likelihood grid (bytes, 255 = on a map point) over a box.
class LikelihoodGrid {
 public:
  /// Cells of side `cell` over [lo, hi], filled from `points` (occupied) and dilated twice with
  /// decaying value (1, 0.6, 0.2).
  LikelihoodGrid(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, double cell,
                 std::span<const Eigen::Vector3f> points)
      : origin_(lo), cell_(cell) {
    for (int a = 0; a < 3; ++a) {
      n_[a] = std::max(1, static_cast<int>(std::ceil((hi[a] - lo[a]) / cell)) + 1);
    }
    const std::size_t total = static_cast<std::size_t>(n_[0]) * n_[1] * n_[2];
    std::vector<std::uint8_t> occ(total, 0);
    for (const Eigen::Vector3f& p : points) {
      const long i = index(p.cast<double>());
      if (i >= 0) occ[static_cast<std::size_t>(i)] = 1;
    }
    std::vector<std::uint8_t> d1 = occ;
    dilate(d1);
    std::vector<std::uint8_t> d2 = d1;
    dilate(d2);
    v_.assign(total, 0);
    for (std::size_t i = 0; i < total; ++i) {
      v_[i] = occ[i] != 0U ? 255 : d1[i] != 0U ? 153 : d2[i] != 0U ? 51 : 0;
    }
  }

  /// Flat index of the cell holding p, or -1 outside.
  long index(const Eigen::Vector3d& p) const {
    long idx[3];
    for (int a = 0; a < 3; ++a) {
      const double f = std::floor((p[a] - origin_[a]) / cell_);
      if (!(f >= 0.0 && f < n_[a])) return -1;
      idx[a] = static_cast<long>(f);
    }
    return (idx[2] * n_[1] + idx[1]) * n_[0] + idx[0];
  }
  /// Flat index of integer cell coordinates (no bounds check).
  long flat(long x, long y, long z) const { return (z * n_[1] + y) * n_[0] + x; }
  /// Likelihood of flat cell i (which must lie inside).
  int value(long i) const { return v_[static_cast<std::size_t>(i)]; }
  std::size_t cells() const { return v_.size(); }

 private:
  /// 3x3x3 max filter of a 0/1 grid, separably along each axis.
  void dilate(std::vector<std::uint8_t>& g) const {
    const long stride[3] = {1, n_[0], static_cast<long>(n_[0]) * n_[1]};
    std::vector<std::uint8_t> src;
    for (int a = 0; a < 3; ++a) {
      src = g;
      for (long z = 0; z < n_[2]; ++z) {
        for (long y = 0; y < n_[1]; ++y) {
          for (long x = 0; x < n_[0]; ++x) {
            const long c[3] = {x, y, z};
            const long i = (z * n_[1] + y) * n_[0] + x;
            std::uint8_t m = src[static_cast<std::size_t>(i)];
            if (c[a] > 0) m = std::max(m, src[static_cast<std::size_t>(i - stride[a])]);
            if (c[a] + 1 < n_[a]) m = std::max(m, src[static_cast<std::size_t>(i + stride[a])]);
            g[static_cast<std::size_t>(i)] = m;
          }
        }
      }
    }
  }

  Eigen::Vector3d origin_;
  double cell_;
  int n_[3] = {1, 1, 1};
  std::vector<std::uint8_t> v_;
};

/// Per point of `pts` turned by `yaw`, the flat index of its cell in `g` (cells of side `cell`)
/// when the body sits on the cell corner `reach` cells (x, y, z) from the grid's low corner.
/// Translations by whole cells then add a constant flat offset (LikelihoodGrid::flat).
void cell_indices(const LikelihoodGrid& g, double cell, std::span<const Eigen::Vector3d> pts,
                  double yaw, const Eigen::Vector3i& reach, std::vector<long>& out) {
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  out.resize(pts.size());
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Eigen::Vector3d q = Rz * pts[i] / cell;
    out[i] = g.flat(static_cast<long>(std::floor(q.x())) + reach.x(),
                    static_cast<long>(std::floor(q.y())) + reach.y(),
                    static_cast<long>(std::floor(q.z())) + reach.z());
  }
}

/// Mean likelihood (0-1) of the cells `base` shifted by `offset`.
double aligned_score(const LikelihoodGrid& g, std::span<const long> base, long offset) {
  long sum = 0;
  for (const long b : base) sum += g.value(b + offset);
  return base.empty() ? 0.0 : static_cast<double>(sum) / (255.0 * static_cast<double>(base.size()));
}

double wrap_angle(double a) {
  a = std::fmod(a + std::numbers::pi, 2.0 * std::numbers::pi);
  if (a < 0.0) a += 2.0 * std::numbers::pi;
  return a - std::numbers::pi;
}

bool same_hypothesis(const Hypothesis& a, const Hypothesis& b, double dist_m, double yaw_rad) {
  return (a.t - b.t).head<2>().norm() < dist_m && std::abs(wrap_angle(a.yaw - b.yaw)) < yaw_rad;
}

/// Greedy non-maximum suppression: the best first, each kept when distinct from all kept.
std::vector<Hypothesis> suppress(std::vector<Hypothesis> all, std::size_t keep, double dist_m,
                                 double yaw_rad) {
  std::stable_sort(all.begin(), all.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score > b.score; });
  std::vector<Hypothesis> out;
  for (const Hypothesis& h : all) {
    if (out.size() >= keep) break;
    const bool dup = std::any_of(out.begin(), out.end(), [&](const Hypothesis& o) {
      return same_hypothesis(h, o, dist_m, yaw_rad);
    });
    if (!dup) out.push_back(h);
  }
  return out;
}

/// Voxel filter (first point per voxel, in input order), then at most `cap` by uniform stride.
std::vector<Eigen::Vector3d> subsample(std::span<const Eigen::Vector3d> pts, double voxel,
                                       int cap) {
  std::unordered_map<std::uint64_t, bool> seen;
  std::vector<Eigen::Vector3d> kept;
  for (const Eigen::Vector3d& p : pts) {
    const auto q = [&](double v) {
      return static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(v / voxel)) +
                                        (1 << 20)) &
             0x1FFFFFULL;
    };
    const std::uint64_t key = q(p.x()) | (q(p.y()) << 21) | (q(p.z()) << 42);
    if (seen.emplace(key, true).second) kept.push_back(p);
  }
  if (cap <= 0 || kept.size() <= static_cast<std::size_t>(cap)) return kept;
  std::vector<Eigen::Vector3d> out;
  out.reserve(static_cast<std::size_t>(cap));
  const double stride = static_cast<double>(kept.size()) / cap;
  for (int i = 0; i < cap; ++i) {
    out.push_back(kept[static_cast<std::size_t>(std::floor(i * stride))]);
  }
  return out;
}

struct PointKey {
  std::array<std::uint32_t, 3> bits;
  bool operator==(const PointKey&) const = default;
};
struct PointKeyHash {
  std::size_t operator()(const PointKey& k) const {
    return (k.bits[0] * 73856093ULL) ^ (k.bits[1] * 19349663ULL) ^ (k.bits[2] * 83492791ULL);
  }
};
PointKey key_of(const Eigen::Vector3f& p) {
  PointKey k{};
  std::memcpy(k.bits.data(), p.data(), sizeof(float) * 3);
  return k;
}

struct Region;

}  // namespace

struct Relocalizer::Impl {
  RelocalizerConfig config;
  IkdTree tree;
  std::vector<Eigen::Vector3f> points;
  std::vector<Eigen::Vector3f> normals;  ///< per point; zero where no plane fits
  std::unordered_map<PointKey, std::uint32_t, PointKeyHash> index_of;
  Eigen::AlignedBox3f box;

  /// The search region of a guess (or of the whole map at height guess_z_m); an error message
  /// when it cannot be searched.
  std::string region_for(const std::optional<RelocalizationGuess>& guess, double guess_z_m,
                         double max_abs_z, Region& region) const;
  /// Steps 4-5: ICP of each hypothesis, the fine scores, the best and the verdict into res.
  void refine_and_judge(std::span<const Hypothesis> hypotheses,
                        std::span<const Eigen::Vector3d> fine_pts, const Eigen::Matrix3d& R_level,
                        RelocalizationResult& res) const;

  /// Nearest map point within max_dist and its plane normal (false: none or no plane).
  bool nearest_plane(const Eigen::Vector3d& q, double max_dist, Eigen::Vector3d& m,
                     Eigen::Vector3d& n, std::vector<Eigen::Vector3f>& nn,
                     std::vector<float>& d2) const {
    if (tree.knn(q.cast<float>(), 1, static_cast<float>(max_dist), nn, d2) == 0) return false;
    const auto it = index_of.find(key_of(nn[0]));
    if (it == index_of.end()) return false;
    const Eigen::Vector3f& nf = normals[it->second];
    if (nf.squaredNorm() < 0.5F) return false;
    m = nn[0].cast<double>();
    n = nf.cast<double>();
    return true;
  }

  /// Robust point-to-plane ICP of levelled points from (R, t): 4 DOF (yaw, t) or 6 DOF.
  void icp(std::span<const Eigen::Vector3d> pts, Eigen::Matrix3d& R, Eigen::Vector3d& t,
           int iterations, bool six_dof) const {
    std::vector<Eigen::Vector3f> nn;
    std::vector<float> d2;
    const double c2 = config.icp_robust_scale_m * config.icp_robust_scale_m;
    for (int it = 0; it < iterations; ++it) {
      Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
      Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
      int used = 0;
      for (const Eigen::Vector3d& p : pts) {
        const Eigen::Vector3d rp = R * p;
        const Eigen::Vector3d q = rp + t;
        Eigen::Vector3d m;
        Eigen::Vector3d n;
        if (!nearest_plane(q, config.icp_max_distance_m, m, n, nn, d2)) continue;
        const double r = n.dot(q - m);
        const double w = 1.0 / (1.0 + r * r / c2);
        Eigen::Matrix<double, 6, 1> J;
        J.head<3>() = rp.cross(n);
        J.tail<3>() = n;
        if (!six_dof) J.head<2>().setZero();
        H += w * J * J.transpose();
        g += w * J * r;
        ++used;
      }
      if (used < 6) return;
      if (!six_dof) {
        H(0, 0) += 1.0;  // the fixed roll and pitch
        H(1, 1) += 1.0;
      }
      H.diagonal().array() += 1e-6;
      const Eigen::Matrix<double, 6, 1> dx = -H.ldlt().solve(g);
      if (!dx.allFinite()) return;
      const Eigen::Vector3d dtheta = dx.head<3>();
      if (dtheta.norm() > 1e-12) {
        R = Eigen::AngleAxisd(dtheta.norm(), dtheta.normalized()).toRotationMatrix() * R;
      }
      t += dx.tail<3>();
      if (dtheta.norm() < 1e-5 && dx.tail<3>().norm() < 1e-4) return;
    }
  }

  /// Fine score: inlier fraction and inlier RMS of levelled points under (R, t).
  void fine_score(std::span<const Eigen::Vector3d> pts, const Eigen::Matrix3d& R,
                  const Eigen::Vector3d& t, double& fraction, double& rms) const {
    std::vector<Eigen::Vector3f> nn;
    std::vector<float> d2;
    std::size_t in = 0;
    double sum2 = 0.0;
    for (const Eigen::Vector3d& p : pts) {
      const Eigen::Vector3d q = R * p + t;
      Eigen::Vector3d m;
      Eigen::Vector3d n;
      if (!nearest_plane(q, config.inlier_neighbor_m, m, n, nn, d2)) continue;
      const double r = n.dot(q - m);
      if (std::abs(r) > config.inlier_distance_m) continue;
      ++in;
      sum2 += r * r;
    }
    fraction = pts.empty() ? 0.0 : static_cast<double>(in) / static_cast<double>(pts.size());
    rms = in == 0 ? 0.0 : std::sqrt(sum2 / static_cast<double>(in));
  }
};

Relocalizer::Relocalizer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Relocalizer::Relocalizer(Relocalizer&&) noexcept = default;
Relocalizer& Relocalizer::operator=(Relocalizer&&) noexcept = default;
Relocalizer::~Relocalizer() = default;

const RelocalizerConfig& Relocalizer::config() const {
  return impl_->config;
}
std::size_t Relocalizer::map_size() const {
  return impl_->points.size();
}
Eigen::AlignedBox3f Relocalizer::bounds() const {
  return impl_->box;
}

std::expected<Relocalizer, std::string> Relocalizer::create(
    std::span<const Eigen::Vector3f> map_world, const RelocalizerConfig& c) {
  const auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(c.coarse_cell_m) || !positive(c.coarse_yaw_step_deg) || c.z_radius_m < 0.0 ||
      !positive(c.distinct_distance_m) || !positive(c.distinct_yaw_deg) ||
      !positive(c.max_range_m) || !(c.min_range_m >= 0.0 && c.min_range_m < c.max_range_m) ||
      !positive(c.icp_max_distance_m) || !positive(c.icp_robust_scale_m) ||
      !positive(c.plane_thickness_m) || !positive(c.inlier_distance_m) ||
      !positive(c.inlier_neighbor_m) || c.coarse_hypotheses < 1 || c.fine_hypotheses < 1 ||
      c.coarse_points < 10 || c.fine_points < 10 || c.icp_iterations < 0 || c.plane_neighbors < 3 ||
      !(c.min_inlier_fraction >= 0.0 && c.min_inlier_fraction <= 1.0) || !positive(c.max_rms_m) ||
      !(c.max_ambiguity_ratio > 0.0 && c.max_ambiguity_ratio <= 1.0)) {
    return std::unexpected(
        "relocalizer config: cells, steps, ranges, distances and thresholds must be positive "
        "and finite (min_range < max_range, fractions and ratios in (0, 1], counts >= 1)");
  }
  auto impl = std::make_unique<Impl>();
  impl->config = c;
  for (const Eigen::Vector3f& p : map_world) {
    if (p.allFinite()) impl->points.push_back(p);
  }
  if (impl->points.size() < 100) {
    return std::unexpected("relocalizer: the map has " + std::to_string(impl->points.size()) +
                           " finite points (at least 100 needed)");
  }
  IkdTreeConfig tc;
  tc.background_rebuild = false;
  auto tree = IkdTree::create(tc);
  if (!tree) return std::unexpected(tree.error());
  impl->tree = std::move(*tree);
  impl->tree.build(impl->points);
  impl->normals.assign(impl->points.size(), Eigen::Vector3f::Zero());
  std::vector<Eigen::Vector3f> nn;
  std::vector<float> d2;
  for (std::size_t i = 0; i < impl->points.size(); ++i) {
    const Eigen::Vector3f& p = impl->points[i];
    impl->box.extend(p);
    impl->index_of.emplace(key_of(p), static_cast<std::uint32_t>(i));
    const std::size_t k = impl->tree.knn(p, static_cast<std::size_t>(c.plane_neighbors),
                                         static_cast<float>(2.5 * c.inlier_neighbor_m), nn, d2);
    Plane plane;
    if (k >= 3 && fit_plane(nn, c.plane_thickness_m, plane)) {
      impl->normals[i] = plane.normal.cast<float>();
    }
  }
  return Relocalizer(std::move(impl));
}

namespace {

/// The scan levelled by the attitude's roll and pitch (its yaw removed), within the range gate.
std::vector<Eigen::Vector3d> level_scan(std::span<const Eigen::Vector3f> scan_body,
                                        const Eigen::Quaterniond& attitude,
                                        const RelocalizerConfig& c, Eigen::Matrix3d& R_level) {
  const Eigen::Matrix3d Ra = attitude.normalized().toRotationMatrix();
  const double yaw_a = std::atan2(Ra(1, 0), Ra(0, 0));
  R_level = Eigen::AngleAxisd(-yaw_a, Eigen::Vector3d::UnitZ()).toRotationMatrix() * Ra;
  std::vector<Eigen::Vector3d> level;
  level.reserve(scan_body.size());
  for (const Eigen::Vector3f& p : scan_body) {
    if (!p.allFinite()) continue;
    const double r = p.cast<double>().norm();
    if (r < c.min_range_m || r > c.max_range_m) continue;
    level.push_back(R_level * p.cast<double>());
  }
  return level;
}

/// Where one search looks: the guess, the grids' extent in whole coarse cells (the guess on a
/// cell corner, so translations by whole cells are integer index offsets) and the map there.
struct Region {
  RelocalizationGuess guess;
  double cell = 1.0;                                ///< coarse cell [m]
  Eigen::Vector3i reach = Eigen::Vector3i::Zero();  ///< coarse cells from the guess to the edge
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
};

/// The yaws of the coarse search.
std::vector<double> coarse_yaws(const RelocalizationGuess& guess, double step) {
  std::vector<double> yaws;
  if (guess.yaw_radius_rad >= std::numbers::pi) {
    for (double y = 0.0; y < 2.0 * std::numbers::pi - 1e-9; y += step) yaws.push_back(y);
  } else {
    const int k = static_cast<int>(std::ceil(guess.yaw_radius_rad / step));
    for (int i = -k; i <= k; ++i) yaws.push_back(guess.yaw_rad + i * step);
  }
  return yaws;
}

/// Step 2: every yaw step x every whole-cell translation within the guess's radius; the best
/// (a bounded heap), then the distinct best of those.
std::vector<Hypothesis> coarse_search(const LikelihoodGrid& grid, const Region& region,
                                      std::span<const Eigen::Vector3d> pts,
                                      const RelocalizerConfig& c, std::size_t& poses) {
  struct Offset {
    Eigen::Vector3d t;
    long flat;
  };
  const double cc = region.cell;
  std::vector<Offset> offsets;
  const int kr = static_cast<int>(std::ceil(region.guess.radius_m / cc));
  const int kz = static_cast<int>(std::floor(c.z_radius_m / cc));
  for (int iz = -kz; iz <= kz; ++iz) {
    for (int iy = -kr; iy <= kr; ++iy) {
      for (int ix = -kr; ix <= kr; ++ix) {
        if (ix * ix + iy * iy > kr * kr) continue;
        offsets.push_back({Eigen::Vector3d(ix * cc, iy * cc, iz * cc), grid.flat(ix, iy, iz)});
      }
    }
  }
  const auto worse = [](const Hypothesis& a, const Hypothesis& b) { return a.score > b.score; };
  std::priority_queue<Hypothesis, std::vector<Hypothesis>, decltype(worse)> best(worse);
  constexpr std::size_t kHeap = 4096;
  std::vector<long> base;
  for (const double yaw : coarse_yaws(region.guess, c.coarse_yaw_step_deg * kDeg)) {
    cell_indices(grid, cc, pts, yaw, region.reach, base);
    for (const Offset& off : offsets) {
      const double s = aligned_score(grid, base, off.flat);
      ++poses;
      if (best.size() < kHeap) {
        best.push({s, yaw, region.guess.position + off.t});
      } else if (s > best.top().score) {
        best.pop();
        best.push({s, yaw, region.guess.position + off.t});
      }
    }
  }
  std::vector<Hypothesis> pool;
  while (!best.empty()) {
    pool.push_back(best.top());
    best.pop();
  }
  return suppress(std::move(pool), static_cast<std::size_t>(c.coarse_hypotheses),
                  c.distinct_distance_m, c.distinct_yaw_deg * kDeg);
}

/// Step 3: around each coarse hypothesis, cells and translation steps of half a coarse cell
/// within one coarse cell, yaw steps of a fifth of the coarse step within one coarse step.
std::vector<Hypothesis> medium_search(const LikelihoodGrid& grid, const Region& region,
                                      std::span<const Hypothesis> coarse,
                                      std::span<const Eigen::Vector3d> pts,
                                      const RelocalizerConfig& c, std::size_t& poses) {
  std::vector<Hypothesis> out;
  const double mc = 0.5 * region.cell;
  const double my = 0.2 * c.coarse_yaw_step_deg * kDeg;
  const Eigen::Vector3i reach = 2 * region.reach;
  std::vector<long> base;
  for (const Hypothesis& h : coarse) {
    Hypothesis top = h;
    top.score = -1.0;
    const Eigen::Vector3d rel = (h.t - region.guess.position) / mc;
    const Eigen::Vector3i hc(static_cast<int>(std::lround(rel.x())),
                             static_cast<int>(std::lround(rel.y())),
                             static_cast<int>(std::lround(rel.z())));
    for (int iy = -5; iy <= 5; ++iy) {
      const double yaw = h.yaw + iy * my;
      cell_indices(grid, mc, pts, yaw, reach, base);
      for (int dz = -1; dz <= 1; ++dz) {
        for (int dy = -2; dy <= 2; ++dy) {
          for (int dx = -2; dx <= 2; ++dx) {
            const Eigen::Vector3i cell = hc + Eigen::Vector3i(dx, dy, dz);
            const double s = aligned_score(grid, base, grid.flat(cell.x(), cell.y(), cell.z()));
            ++poses;
            if (s > top.score) top = {s, yaw, region.guess.position + mc * cell.cast<double>()};
          }
        }
      }
    }
    out.push_back(top);
  }
  return suppress(std::move(out), static_cast<std::size_t>(c.fine_hypotheses),
                  c.distinct_distance_m, c.distinct_yaw_deg * kDeg);
}

}  // namespace

std::string Relocalizer::Impl::region_for(const std::optional<RelocalizationGuess>& guess_in,
                                          double guess_z_m, double max_abs_z,
                                          Region& region) const {
  RelocalizationGuess& guess = region.guess;
  if (guess_in) {
    guess = *guess_in;
  } else {
    guess.position = Eigen::Vector3d(0.5 * (box.min().x() + box.max().x()),
                                     0.5 * (box.min().y() + box.max().y()), guess_z_m);
    guess.radius_m = 0.5 * (box.max() - box.min()).head<2>().cast<double>().norm();
    guess.yaw_radius_rad = std::numbers::pi;
  }
  if (!guess.position.allFinite() || !(guess.radius_m >= 0.0) || !std::isfinite(guess.radius_m) ||
      !(guess.yaw_radius_rad >= 0.0)) {
    return "invalid guess (non-finite position or negative radius)";
  }
  const double cc = config.coarse_cell_m;
  region.cell = cc;
  const double reach_xy = std::ceil((config.max_range_m + guess.radius_m) / cc) + 3.0;
  const double reach_z = std::ceil((max_abs_z + config.z_radius_m) / cc) + 3.0;
  const double cells = (2.0 * reach_xy + 1.0) * (2.0 * reach_xy + 1.0) * (2.0 * reach_z + 1.0);
  if (cells > kMaxCoarseCells) {
    return "search region too large (" + std::to_string(cells) +
           " coarse cells): give a guess with a smaller radius";
  }
  region.reach = Eigen::Vector3i(static_cast<int>(reach_xy), static_cast<int>(reach_xy),
                                 static_cast<int>(reach_z));
  const Eigen::Vector3d half = cc * region.reach.cast<double>();
  region.lo = guess.position - half;
  region.hi = guess.position + half;
  return {};
}

void Relocalizer::Impl::refine_and_judge(std::span<const Hypothesis> hypotheses,
                                         std::span<const Eigen::Vector3d> fine_pts,
                                         const Eigen::Matrix3d& R_level,
                                         RelocalizationResult& res) const {
  const RelocalizerConfig& c = config;
  struct Refined {
    Hypothesis h;
    Eigen::Matrix3d R;
    double fraction = 0.0;
    double rms = 0.0;
  };
  std::vector<Refined> refined;
  const std::vector<Eigen::Vector3d> icp_pts = subsample(fine_pts, 0.5, c.fine_points / 2);
  for (const Hypothesis& h : hypotheses) {
    Refined r;
    r.R = Eigen::AngleAxisd(h.yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Vector3d t = h.t;
    icp(icp_pts, r.R, t, c.icp_iterations, false);
    fine_score(fine_pts, r.R, t, r.fraction, r.rms);
    r.h = {r.fraction, std::atan2(r.R(1, 0), r.R(0, 0)), t};
    refined.push_back(r);
  }
  std::stable_sort(refined.begin(), refined.end(),
                   [](const Refined& a, const Refined& b) { return a.fraction > b.fraction; });
  Refined& top = refined.front();
  icp(fine_pts, top.R, top.h.t, std::max(1, c.icp_iterations / 2), true);
  fine_score(fine_pts, top.R, top.h.t, top.fraction, top.rms);
  double runner_up = 0.0;
  bool have_runner_up = false;
  for (std::size_t i = 1; i < refined.size(); ++i) {
    if (same_hypothesis(refined[i].h, top.h, c.distinct_distance_m, c.distinct_yaw_deg * kDeg)) {
      continue;
    }
    runner_up = std::max(runner_up, refined[i].fraction);
    have_runner_up = true;
  }
  res.world_T_body.linear() = top.R * R_level;
  res.world_T_body.translation() = top.h.t;
  res.inlier_fraction = top.fraction;
  res.rms_m = top.rms;
  // Unexplained points of the best over the runner-up's, one point's share added to both.
  const double one = 1.0 / static_cast<double>(fine_pts.size());
  res.score_ratio = top.fraction > 0.0 ? runner_up / top.fraction : 0.0;
  res.ambiguity_ratio = have_runner_up ? (1.0 - top.fraction + one) / (1.0 - runner_up + one) : 0.0;
  if (top.fraction < c.min_inlier_fraction) {
    res.reason = "inlier fraction " + std::to_string(top.fraction) + " below " +
                 std::to_string(c.min_inlier_fraction);
  } else if (top.rms > c.max_rms_m) {
    res.reason =
        "inlier RMS " + std::to_string(top.rms) + " m above " + std::to_string(c.max_rms_m);
  } else if (res.ambiguity_ratio > c.max_ambiguity_ratio) {
    res.reason = "ambiguous: the best leaves " + std::to_string(res.ambiguity_ratio) +
                 " times the runner-up's unexplained points";
  } else {
    res.verdict = RelocalizationResult::Verdict::kSuccess;
  }
}

RelocalizationResult Relocalizer::localize(std::span<const Eigen::Vector3f> scan_body,
                                           const Eigen::Quaterniond& attitude,
                                           const std::optional<RelocalizationGuess>& guess,
                                           double guess_z_m) const {
  const RelocalizerConfig& c = impl_->config;
  RelocalizationResult res;

  // 1. Level the scan; the coarse and the fine subsample.
  Eigen::Matrix3d R_level;
  const std::vector<Eigen::Vector3d> level = level_scan(scan_body, attitude, c, R_level);
  const std::vector<Eigen::Vector3d> coarse_pts =
      subsample(level, c.coarse_cell_m, c.coarse_points);
  const std::vector<Eigen::Vector3d> fine_pts = subsample(level, 0.25, c.fine_points);
  res.points_used = fine_pts.size();
  if (fine_pts.size() < static_cast<std::size_t>(c.min_points) || coarse_pts.size() < 10) {
    res.reason = "too few scan points in range (" + std::to_string(fine_pts.size()) + ")";
    return res;
  }

  // The search region and the map in it, rasterised at two resolutions.
  double max_abs_z = 0.0;
  for (const Eigen::Vector3d& p : level) max_abs_z = std::max(max_abs_z, std::abs(p.z()));
  Region region;
  res.reason = impl_->region_for(guess, guess_z_m, max_abs_z, region);
  if (!res.reason.empty()) return res;
  std::vector<Eigen::Vector3f> local;
  Aabb3f box;
  box.min = region.lo.cast<float>();
  box.max = region.hi.cast<float>();
  impl_->tree.box_search(box, local);
  if (local.size() < 100) {
    res.reason = "the map has " + std::to_string(local.size()) + " points near the guess";
    return res;
  }
  const LikelihoodGrid coarse(region.lo, region.hi, region.cell, local);
  const LikelihoodGrid medium(region.lo, region.hi, 0.5 * region.cell, local);

  // 2-3. Coarse, then medium search.
  const std::vector<Hypothesis> coarse_best =
      coarse_search(coarse, region, coarse_pts, c, res.poses_scored);
  if (coarse_best.empty()) {
    res.reason = "no coarse hypothesis";
    return res;
  }
  res.coarse_score = coarse_best.front().score;
  const std::vector<Hypothesis> medium_best =
      medium_search(medium, region, coarse_best, coarse_pts, c, res.poses_scored);

  // 4-5. ICP, the fine score, the verdict.
  impl_->refine_and_judge(medium_best, fine_pts, R_level, res);
  return res;
}

}  // namespace liod
