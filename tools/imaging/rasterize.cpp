// Crossing parity along +i rows in fixed-point index space, with exact integer predicates and the
// fixed symbolic perturbation documented in rasterize.hpp.
#include "tools/imaging/rasterize.hpp"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include <Eigen/LU>

namespace pcnl::imaging {
namespace {

__extension__ typedef __int128 i128;  // products of 37-bit differences: up to 2¹¹³

struct Q3 {
  std::int64_t i, j, k;  ///< ξ × kRasterScale
};

int sign(i128 v) { return (v > 0) - (v < 0); }

/// Sign of orient((a_j, a_k), (b_j, b_k), (J + ε, K + ε²)): D₀, then −(b_k − a_k), then (b_j − a_j).
int orient(const Q3& a, const Q3& b, std::int64_t J, std::int64_t K) {
  const i128 dj = b.j - a.j, dk = b.k - a.k;
  const i128 d0 = dj * (K - a.k) - dk * (J - a.j);
  if (d0 != 0) return sign(d0);
  if (dk != 0) return -sign(dk);
  return sign(dj);
}

/// floor(n / d) for d > 0.
i128 floor_div(i128 n, i128 d) {
  const i128 q = n / d;
  return (n % d != 0 && n < 0) ? q - 1 : q;
}

/// One triangle's crossings with the rows it covers: for each row, the first node index c whose
/// perturbed position is not before the crossing (nodes i < c see this crossing ahead of them).
class TriangleCrossings {
 public:
  TriangleCrossings(const Q3& a, const Q3& b, const Q3& c) : a_(a), b_(b), c_(c) {
    const i128 ui = b.i - a.i, uj = b.j - a.j, uk = b.k - a.k;
    const i128 vi = c.i - a.i, vj = c.j - a.j, vk = c.k - a.k;
    ni_ = uj * vk - uk * vj;  // twice the projected area onto (j, k)
    nj_ = uk * vi - ui * vk;
    nk_ = ui * vj - uj * vi;
    if (ni_ < 0) {  // make f(x) = N·(x − a) increase along +i
      ni_ = -ni_;
      nj_ = -nj_;
      nk_ = -nk_;
    }
    na_ = ni_ * a.i + nj_ * a.j + nk_ * a.k;
  }
  /// A triangle seen edge-on from the rays is never crossed by a perturbed ray.
  bool edge_on() const { return ni_ == 0; }

  /// Whether the perturbed row (J + ε, K + ε²) passes through the triangle's interior.
  bool covers(std::int64_t J, std::int64_t K) const {
    const int s0 = orient(a_, b_, J, K), s1 = orient(b_, c_, J, K), s2 = orient(c_, a_, J, K);
    return s0 == s1 && s1 == s2;
  }

  /// The smallest node index i whose perturbed position (i·S + ε³, J + ε, K + ε²) has f ≥ 0,
  /// i.e. lies at or past the crossing. f = ni·i·S + nj·J + nk·K − N·a (+ nj ε + nk ε² + ni ε³).
  i128 first_past(std::int64_t J, std::int64_t K) const {
    const i128 num = na_ - nj_ * J - nk_ * K;  // f ≥ 0 ⇔ ni·S·i ≥ num
    const i128 den = ni_ * kRasterScale;
    i128 c = -floor_div(-num, den);  // ceil(num / den)
    if (c * den == num) {             // the node lies on the plane: the perturbation decides
      const int tie = nj_ != 0 ? sign(nj_) : nk_ != 0 ? sign(nk_) : 1;  // ni > 0 last
      if (tie < 0) ++c;
    }
    return c;
  }

 private:
  Q3 a_, b_, c_;
  i128 ni_ = 0, nj_ = 0, nk_ = 0, na_ = 0;
};

std::int64_t clamp_row(double v, std::int32_t n) {
  return static_cast<std::int64_t>(std::clamp(v, -1.0, static_cast<double>(n)));
}

}  // namespace

anatomy::LabelVolume rasterize(const Mesh& mesh, const anatomy::Grid3& grid, std::uint16_t label) {
  const std::string at = mesh.source + ": rasterise: ";
  if (label == 0) throw MeshError(at + "label: expected a value 1…65535, found 0 (the background)");
  const auto& d = grid.dims;
  if (d[0] < 1 || d[1] < 1 || d[2] < 1 || grid.voxels() >= (std::size_t{1} << 31))
    throw MeshError(at + "grid: expected 1…2³¹ voxels with every dimension ≥ 1, found " + std::to_string(d[0]) + " × " +
                    std::to_string(d[1]) + " × " + std::to_string(d[2]));
  const double det = grid.axes.determinant();
  if (!grid.axes.allFinite() || !grid.origin.allFinite() || !(std::fabs(det) > 0))
    throw MeshError(at + "grid: expected finite, invertible axes and a finite origin");
  const anatomy::Mat3 inv = grid.axes.inverse();

  std::vector<Q3> q;
  q.reserve(mesh.vertices.size());
  for (const Vec3& p : mesh.vertices) {
    const Vec3 xi = inv * (p - grid.origin);
    if (!(xi.cwiseAbs().maxCoeff() <= kRasterMaxIndex))
      throw MeshError(at + "vertex (" + std::to_string(p.x()) + ", " + std::to_string(p.y()) + ", " +
                      std::to_string(p.z()) + ") mm: expected within ±2²⁰ voxels of the grid, found index (" +
                      std::to_string(xi.x()) + ", " + std::to_string(xi.y()) + ", " + std::to_string(xi.z()) + ")");
    const auto fx = [](double v) { return std::llround(v * static_cast<double>(kRasterScale)); };
    q.push_back({fx(xi.x()), fx(xi.y()), fx(xi.z())});
  }

  // Crossings as (row, first node past the crossing), row = j + n_j·k; c clamped to [0, n_i].
  std::vector<std::uint64_t> keys;
  const auto width = static_cast<std::uint64_t>(d[0]) + 1;
  const double s = static_cast<double>(kRasterScale);
  for (const auto& t : mesh.triangles) {
    const Q3 &a = q[static_cast<std::size_t>(t[0])], &b = q[static_cast<std::size_t>(t[1])],
             &c = q[static_cast<std::size_t>(t[2])];
    const TriangleCrossings tri(a, b, c);
    if (tri.edge_on()) continue;
    // Rows the projection can touch (a superset: the exact test decides each).
    const auto j0 = std::max<std::int64_t>(0, clamp_row(std::floor(static_cast<double>(std::min({a.j, b.j, c.j})) / s), d[1]));
    const auto j1 = std::min<std::int64_t>(d[1] - 1, clamp_row(std::ceil(static_cast<double>(std::max({a.j, b.j, c.j})) / s), d[1]));
    const auto k0 = std::max<std::int64_t>(0, clamp_row(std::floor(static_cast<double>(std::min({a.k, b.k, c.k})) / s), d[2]));
    const auto k1 = std::min<std::int64_t>(d[2] - 1, clamp_row(std::ceil(static_cast<double>(std::max({a.k, b.k, c.k})) / s), d[2]));
    for (std::int64_t k = k0; k <= k1; ++k)
      for (std::int64_t j = j0; j <= j1; ++j) {
        if (!tri.covers(j * kRasterScale, k * kRasterScale)) continue;
        const i128 first = std::clamp<i128>(tri.first_past(j * kRasterScale, k * kRasterScale), 0, d[0]);
        const auto row = static_cast<std::uint64_t>(j + static_cast<std::int64_t>(d[1]) * k);
        keys.push_back(row * width + static_cast<std::uint64_t>(first));
      }
  }
  std::sort(keys.begin(), keys.end());

  anatomy::LabelVolume out;
  out.grid = grid;
  out.values.assign(grid.voxels(), 0);
  out.source = mesh.source;
  out.fnv1a = mesh.fnv1a;
  // Node i is inside when an odd number of its row's crossings lie ahead of it (c > i): sweep
  // each row from its end, toggling at every c.
  for (std::size_t e = keys.size(); e > 0;) {
    const std::uint64_t row = keys[e - 1] / width;
    const std::size_t base = static_cast<std::size_t>(row) * static_cast<std::size_t>(d[0]);
    bool inside = false;
    std::int64_t i = d[0] - 1;
    for (; e > 0 && keys[e - 1] / width == row; --e) {
      const auto c = static_cast<std::int64_t>(keys[e - 1] % width);
      if (inside)
        for (; i >= c; --i) out.values[base + static_cast<std::size_t>(i)] = label;
      i = std::min(i, c - 1);
      inside = !inside;
    }
    if (inside)  // never for a closed mesh: a whole line crosses it an even number of times
      for (; i >= 0; --i) out.values[base + static_cast<std::size_t>(i)] = label;
  }
  return out;
}

}  // namespace pcnl::imaging
