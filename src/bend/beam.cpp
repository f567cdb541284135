#include "src/bend/beam.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::bend {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kPivotStiffness = 1e9;  // [N/m] a hard pivot as a very stiff spring
constexpr int kMaxDof = 2 * (kMaxElements + 1);
constexpr double kGx[4] = {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526};
constexpr double kGw[4] = {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538};

/// Symmetric banded matrix, half-bandwidth 3, upper storage: a[i][k] = A(i, i + k).
struct Band {
  std::array<std::array<double, 4>, kMaxDof> a{};
  int n = 0;
  void add(int i, int j, double v) {
    if (j < i) std::swap(i, j);
    a[static_cast<std::size_t>(i)][static_cast<std::size_t>(j - i)] += v;
  }
  double& at(int i, int j) { return a[static_cast<std::size_t>(i)][static_cast<std::size_t>(j - i)]; }
  /// In-place Cholesky A = UᵀU (U in the same storage); false if not positive definite.
  bool factor() {
    for (int i = 0; i < n; ++i) {
      for (int j = i; j <= std::min(i + 3, n - 1); ++j) {
        double sum = at(i, j);
        for (int k = std::max(0, j - 3); k < i; ++k) sum -= at(k, i) * at(k, j);
        if (j == i) {
          if (!(sum > 0)) return false;
          at(i, i) = std::sqrt(sum);
        } else {
          at(i, j) = sum / at(i, i);
        }
      }
    }
    return true;
  }
  void solve(double* x) {  // x: right-hand side in, solution out
    for (int i = 0; i < n; ++i) {
      double s = x[i];
      for (int k = std::max(0, i - 3); k < i; ++k) s -= at(k, i) * x[k];
      x[i] = s / at(i, i);
    }
    for (int i = n - 1; i >= 0; --i) {
      double s = x[i];
      for (int j = i + 1; j <= std::min(i + 3, n - 1); ++j) s -= at(i, j) * x[j];
      x[i] = s / at(i, i);
    }
  }
};

/// Hermite shape functions on an element of length h at t ∈ [0, 1].
void shape(double t, double h, double* N) {
  const double t2 = t * t, t3 = t2 * t;
  N[0] = 1 - 3 * t2 + 2 * t3;
  N[1] = h * (t - 2 * t2 + t3);
  N[2] = 3 * t2 - 2 * t3;
  N[3] = h * (-t2 + t3);
}

/// Walks the tract by arc length from the puncture point (monotonic queries).
struct TractWalker {
  const BeamCase& c;
  int seg = 0;
  double seg_start = 0.0;  // arc length at tract[seg]
  Vec3 at(double d) {
    if (c.tract == nullptr || c.tract_count < 1) return c.puncture + d * c.axis;
    while (seg + 1 < c.tract_count) {
      const double len = (c.tract[seg + 1] - c.tract[seg]).norm();
      if (d <= seg_start + len) {
        const double f = len > 0 ? (d - seg_start) / len : 0.0;
        return c.tract[seg] + f * (c.tract[seg + 1] - c.tract[seg]);
      }
      seg_start += len;
      ++seg;
    }
    return c.tract[c.tract_count - 1] + std::max(0.0, d - seg_start) * c.axis;
  }
};

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

/// The linear system of one solve: the banded stiffness and the two lateral load vectors.
struct System {
  Band K;
  std::array<double, kMaxDof> f1{}, f2{};
  void add_load(int i, double v1, double v2) {
    f1[static_cast<std::size_t>(i)] += v1;
    f2[static_cast<std::size_t>(i)] += v2;
  }
};

/// The solve's geometry: element length, the lateral frame and where the axis crosses the skin.
struct Geometry {
  int n = 1;
  double L = 0, h = 0;
  Vec3 e1 = Vec3::UnitX(), e2 = Vec3::UnitY();
  double s_skin = 0;
  bool inserted = false;
};

/// Layer boundaries along s (absolute arc), for the piecewise-exact foundation integral.
int layer_bounds(const TissueParams& tissue, const Geometry& g, std::array<double, kMaxLayers + 1>& bounds) {
  int nb = 0;
  if (!g.inserted) return nb;
  double top = g.s_skin;
  bounds[static_cast<std::size_t>(nb++)] = top;
  for (int k = 0; k + 1 < tissue.layer_count; ++k) {
    top += tissue.layers[static_cast<std::size_t>(k)].thickness;
    bounds[static_cast<std::size_t>(nb++)] = top;
  }
  return nb;
}

using Matrix4 = std::array<std::array<double, 4>, 4>;

/// One element's bending stiffness: EI/h³ [12 6h −12 6h; 6h 4h² −6h 2h²; −12 −6h 12 −6h; 6h 2h² −6h 4h²].
Matrix4 bending_stiffness(double ei, double h) {
  const double b = ei / (h * h * h);
  return {{{12 * b, 6 * h * b, -12 * b, 6 * h * b},
           {6 * h * b, 4 * h * h * b, -6 * h * b, 2 * h * h * b},
           {-12 * b, -6 * h * b, 12 * b, -6 * h * b},
           {6 * h * b, 2 * h * h * b, -6 * h * b, 4 * h * h * b}}};
}

/// Element e's bending stiffness ke and its share of the uniform load.
void add_element(System& sys, const Geometry& g, int e, const Matrix4& ke, const BeamCase& c) {
  const double h = g.h;
  const int d0 = 2 * e;
  for (int i = 0; i < 4; ++i) {
    for (int j = i; j < 4; ++j) sys.K.add(d0 + i, d0 + j, ke[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)]);
  }
  // Uniform load: [qh/2, qh²/12, qh/2, −qh²/12].
  const double ql[4] = {h / 2, h * h / 12, h / 2, -h * h / 12};
  for (int i = 0; i < 4; ++i) sys.add_load(d0 + i, c.uniform_load.x() * ql[i], c.uniform_load.y() * ql[i]);
}

/// The tissue foundation over the inserted part of element e, split at the layer boundaries,
/// each piece by 4-point Gauss on the tissue's rest line (the tract).
void add_foundation(System& sys, const Geometry& g, int e, const TissueParams& tissue,
                    const std::array<double, kMaxLayers + 1>& bounds, int nb, TractWalker& tract, const BeamCase& c) {
  const int d0 = 2 * e;
  const double h = g.h, sa = e * h, sb = sa + h;
  if (!g.inserted || sb <= g.s_skin) return;
  std::array<double, kMaxLayers + 3> cuts{};
  int nc = 0;
  cuts[static_cast<std::size_t>(nc++)] = std::max(sa, g.s_skin);
  for (int k = 0; k < nb; ++k) {
    if (bounds[static_cast<std::size_t>(k)] > cuts[0] && bounds[static_cast<std::size_t>(k)] < sb) {
      cuts[static_cast<std::size_t>(nc++)] = bounds[static_cast<std::size_t>(k)];
    }
  }
  cuts[static_cast<std::size_t>(nc++)] = sb;
  for (int q = 0; q + 1 < nc; ++q) {
    const double a = cuts[static_cast<std::size_t>(q)], bb = cuts[static_cast<std::size_t>(q + 1)];
    if (bb - a <= 0) continue;
    const double k_tissue = tissue.stiffness_at(0.5 * (a + bb) - g.s_skin);
    if (!(k_tissue > 0)) continue;
    for (int gp = 0; gp < 4; ++gp) {
      const double s = 0.5 * (a + bb) + 0.5 * (bb - a) * kGx[gp], w = 0.5 * (bb - a) * kGw[gp] * k_tissue;
      double N[4];
      shape((s - sa) / h, h, N);
      const Vec3 rest = tract.at(s - g.s_skin) - (c.base + s * c.axis);
      const double r1 = rest.dot(g.e1), r2 = rest.dot(g.e2);
      for (int i = 0; i < 4; ++i) {
        for (int j = i; j < 4; ++j) sys.K.add(d0 + i, d0 + j, w * N[i] * N[j]);
        sys.add_load(d0 + i, w * N[i] * r1, w * N[i] * r2);
      }
    }
  }
}

/// The skin: a lateral spring toward the puncture point at s_skin (stiffness ks, on element
/// ee with shape values Ne; re: the puncture's offset from the straight axis there).
struct SkinSpring {
  double ks = 0, re1 = 0, re2 = 0, Ne[4] = {0, 0, 0, 0};
  int ee = 0;
};

SkinSpring add_skin(System& sys, const Geometry& g, const TissueParams& tissue, const BeamCase& c) {
  SkinSpring sk;
  if (!g.inserted) return sk;
  sk.ks = tissue.pivot ? kPivotStiffness : tissue.entry_stiffness;
  sk.ee = std::min(static_cast<int>(g.s_skin / g.h), g.n - 1);
  shape((g.s_skin - sk.ee * g.h) / g.h, g.h, sk.Ne);
  const Vec3 off = c.puncture - (c.base + g.s_skin * c.axis);
  sk.re1 = off.dot(g.e1), sk.re2 = off.dot(g.e2);
  for (int i = 0; i < 4; ++i) {
    for (int j = i; j < 4; ++j) sys.K.add(2 * sk.ee + i, 2 * sk.ee + j, sk.ks * sk.Ne[i] * sk.Ne[j]);
    sys.add_load(2 * sk.ee + i, sk.ks * sk.Ne[i] * sk.re1, sk.ks * sk.Ne[i] * sk.re2);
  }
  return sk;
}

/// The largest |w''| (curvature w'' is linear along each element: its extremes are at the nodes).
double peak_curvature(const System& sys, const Geometry& g) {
  double peak = 0.0;
  const double h = g.h;
  for (int e = 0; e < g.n; ++e) {
    const double* a1 = &sys.f1[static_cast<std::size_t>(2 * e)];
    const double* a2 = &sys.f2[static_cast<std::size_t>(2 * e)];
    for (double t : {0.0, 1.0}) {
      const double N2[4] = {(-6 + 12 * t) / (h * h), (-4 + 6 * t) / h, (6 - 12 * t) / (h * h), (-2 + 6 * t) / h};
      double k1 = 0, k2 = 0;
      for (int i = 0; i < 4; ++i) k1 += N2[i] * a1[i], k2 += N2[i] * a2[i];
      peak = std::max(peak, std::hypot(k1, k2));
    }
  }
  return peak;
}

}  // namespace

double ToolParams::ei() const {
  const double o = outer_diameter, i = inner_diameter;
  return youngs_modulus * kPi * (o * o * o * o - i * i * i * i) / 64.0;
}

double TissueParams::stiffness_at(double depth) const {
  if (layer_count <= 0 || depth < 0) return 0.0;
  double top = 0.0;
  for (int k = 0; k < layer_count; ++k) {
    const Layer& l = layers[static_cast<std::size_t>(k)];
    if (k == layer_count - 1 || depth < top + l.thickness) return l.stiffness * stiffness_scale;
    top += l.thickness;
  }
  return 0.0;
}

BeamModel::BeamModel(const ToolParams& tool, const TissueParams& tissue, int elements)
    : tool_(tool), tissue_(tissue), n_(std::clamp(elements, 1, kMaxElements)), ei_(tool.ei()) {}

BeamResult BeamModel::solve(const BeamCase& c) const noexcept {
  BeamResult r;
  r.elements = n_;
  Geometry g;
  g.n = n_, g.L = tool_.length, g.h = g.L / n_;
  if (!finite(c.base) || !finite(c.axis) || !finite(c.e1) || !finite(c.skin_point) || !finite(c.puncture) ||
      std::abs(c.axis.norm() - 1.0) > 1e-6 || !(ei_ > 0)) {
    return r;
  }
  g.e1 = (c.e1 - c.e1.dot(c.axis) * c.axis).normalized();
  g.e2 = c.axis.cross(g.e1);
  // Where the axis crosses the skin.
  const double an = c.axis.dot(c.skin_normal);
  g.s_skin = g.L;
  if (an < -1e-9) g.s_skin = std::clamp((c.skin_point - c.base).dot(c.skin_normal) / an, 0.0, g.L);
  r.skin_s = g.s_skin;
  r.depth = g.L - g.s_skin;
  g.inserted = r.depth > 1e-9;

  System sys;
  sys.K.n = 2 * (n_ + 1);
  TractWalker tract{c};
  std::array<double, kMaxLayers + 1> bounds{};
  const int nb = layer_bounds(tissue_, g, bounds);
  const Matrix4 ke = bending_stiffness(ei_, g.h);
  for (int e = 0; e < n_; ++e) {
    add_element(sys, g, e, ke, c);
    add_foundation(sys, g, e, tissue_, bounds, nb, tract, c);
  }
  const SkinSpring sk = add_skin(sys, g, tissue_, c);
  // Tip force and moment (the bevel's force only acts in tissue).
  const int tw = 2 * n_, tt = 2 * n_ + 1;
  sys.add_load(tw, c.tip_force.x() + (g.inserted ? tool_.bevel_force : 0.0), c.tip_force.y());
  sys.add_load(tt, c.tip_moment.x(), c.tip_moment.y());
  // Clamp at the flange: w = θ = 0 at node 0.
  for (int i = 0; i < 2; ++i) {
    sys.K.a[static_cast<std::size_t>(i)] = {1.0, 0.0, 0.0, 0.0};
    sys.f1[static_cast<std::size_t>(i)] = sys.f2[static_cast<std::size_t>(i)] = 0.0;
  }
  if (!sys.K.factor()) return r;
  sys.K.solve(sys.f1.data());
  sys.K.solve(sys.f2.data());
  r.w1 = sys.f1, r.w2 = sys.f2;

  r.nominal_tip = c.base + g.L * c.axis;
  r.tip_deflection = Vec2(sys.f1[static_cast<std::size_t>(tw)], sys.f2[static_cast<std::size_t>(tw)]);
  r.tip = r.nominal_tip + r.tip_deflection.x() * g.e1 + r.tip_deflection.y() * g.e2;
  if (g.inserted) {
    double w1 = 0, w2 = 0;
    for (int i = 0; i < 4; ++i) {
      w1 += sk.Ne[i] * sys.f1[static_cast<std::size_t>(2 * sk.ee + i)],
          w2 += sk.Ne[i] * sys.f2[static_cast<std::size_t>(2 * sk.ee + i)];
    }
    r.entry_stretch = std::hypot(w1 - sk.re1, w2 - sk.re2);
    r.entry_energy = 0.5 * (tissue_.pivot ? 0.0 : sk.ks) * r.entry_stretch * r.entry_stretch;
  }
  r.peak_curvature = peak_curvature(sys, g);
  r.peak_stress = tool_.youngs_modulus * 0.5 * tool_.outer_diameter * r.peak_curvature;
  r.ok = std::isfinite(r.tip.x()) && std::isfinite(r.tip.y()) && std::isfinite(r.tip.z());
  return r;
}

Vec3 BeamModel::point(const BeamCase& c, const BeamResult& r, double s) const noexcept {
  const double L = tool_.length, h = L / n_;
  s = std::clamp(s, 0.0, L);
  const int e = std::min(static_cast<int>(s / h), n_ - 1);
  double N[4];
  shape((s - e * h) / h, h, N);
  double w1 = 0, w2 = 0;
  for (int i = 0; i < 4; ++i) {
    w1 += N[i] * r.w1[static_cast<std::size_t>(2 * e + i)];
    w2 += N[i] * r.w2[static_cast<std::size_t>(2 * e + i)];
  }
  const Vec3 e1 = (c.e1 - c.e1.dot(c.axis) * c.axis).normalized();
  return c.base + s * c.axis + w1 * e1 + w2 * c.axis.cross(e1);
}

}  // namespace pcnl::bend
