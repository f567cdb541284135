#include "src/field/field_builder.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "src/config/config_error.hpp"
#include "src/field/kd_tree.hpp"
#include "src/parallel/parallel_for.hpp"

namespace pcnl::field {

// ------------------------------------------------------------------------------ stiffness

double Stiffness::at(const kin::Vec3& p) const {
  if (kind == Kind::constant) return outside;
  // Signed distance to the tissue surface, negative inside.
  const double d = kind == Kind::tissue_sphere ? (p - center).norm() - radius : (p - center).dot(normal.normalized());
  const double u = std::clamp(0.5 - d / std::max(transition, 1e-12), 0.0, 1.0);
  const double smooth = u * u * (3.0 - 2.0 * u);
  return outside + (inside - outside) * smooth;
}

// ------------------------------------------------------------------------------ kernel points

std::vector<KernelPoint> kernel_points(const std::vector<Demonstration>& demos, const FieldParams& p) {
  std::vector<KernelPoint> out;
  for (const Demonstration& raw : demos) {
    const Demonstration d = resample(raw, p.resample_spacing);
    if (d.points.size() < 3) {
      throw config::ConfigError(
          raw.source, "", 0, 0,
          "the path is shorter than two resampling spacings (" + std::to_string(p.resample_spacing * 1e3) + " mm)");
    }
    const std::size_t n = d.points.size();
    // Arc length from each point to the goal (the last point).
    std::vector<double> to_goal(n, 0.0);
    for (std::size_t i = n - 1; i-- > 0;) to_goal[i] = to_goal[i + 1] + (d.points[i + 1] - d.points[i]).norm();
    for (std::size_t i = 0; i < n; ++i) {
      const double prev = i > 0 ? (d.points[i] - d.points[i - 1]).norm() : 0.0;
      const double next = i + 1 < n ? (d.points[i + 1] - d.points[i]).norm() : 0.0;
      // The ends take the nominal spacing: the last interval may be up to 1.5 × longer.
      const double local = (i == 0 || i + 1 == n) ? p.resample_spacing : 0.5 * (prev + next);
      KernelPoint k;
      k.p = d.points[i];
      k.sigma = p.sigma_factor * std::max(local, 1e-9);
      k.phi0 = p.push * to_goal[i];
      k.stiffness = p.stiffness.at(k.p);
      k.damping = p.damping;
      out.push_back(k);
    }
  }
  return out;
}

// ------------------------------------------------------------------------------ one node

namespace {

/// Streaming log-sum-exp accumulator of the sums of eqs 2.22–2.24 and the gradient.
struct Accumulator {
  double m = -INFINITY;  // largest log-weight so far
  double W = 0, Wphi = 0, Wpsi = 0;
  kin::Vec3 A = kin::Vec3::Zero();  // Σ w S (ξ − ξⁿ)
  kin::Vec3 B = kin::Vec3::Zero();  // Σ w φ (ξ − ξⁿ)/σ²
  kin::Vec3 C = kin::Vec3::Zero();  // Σ w (ξ − ξⁿ)/σ²

  void add(const KernelPoint& k, const kin::Vec3& x, double e) {
    if (e > m) {  // rescale what was summed relative to the new maximum
      const double r = std::isinf(m) ? 0.0 : std::exp(m - e);
      W *= r, Wphi *= r, Wpsi *= r, A *= r, B *= r, C *= r;
      m = e;
    }
    add_weighted(k, x, std::exp(e - m));
  }

  /// When the maximum is known beforehand (w = exp(e − m) ≤ 1): no rescaling.
  void add_weighted(const KernelPoint& k, const kin::Vec3& x, double w) {
    const kin::Vec3 dx = x - k.p;
    const double phi = k.phi0 + 0.5 * k.stiffness * dx.squaredNorm();
    const double inv_s2 = 1.0 / (k.sigma * k.sigma);
    W += w;
    Wphi += w * phi;
    Wpsi += w * k.damping;
    A += (w * k.stiffness) * dx;
    B += (w * phi * inv_s2) * dx;
    C += (w * inv_s2) * dx;
  }

  FieldValue value() const {
    FieldValue v;
    if (!(W > 0)) return v;
    v.phi = Wphi / W;
    // ∇Φ = [Σ w S dx + Σ φ ∇w − Φ Σ ∇w] / W with ∇w = −w dx/σ².
    v.grad = (A - B + v.phi * C) / W;
    v.psi = Wpsi / W;
    return v;
  }
};

}  // namespace

namespace {

/// e^x for x ≤ 0: 2^n · e^r with n = round(x / ln 2), |r| ≤ ln 2 / 2, Taylor to r^13 (error
/// < 1e-16). n is rounded with the 1.5·2^52 trick, whose low mantissa bits then hold n, so
/// 2^n is built from integer adds and shifts: no branch, no libm call, and loops over it
/// vectorise with plain SSE2.
inline double exp_np(double x) {
  x = x < -700.0 ? -700.0 : (x > 0.0 ? 0.0 : x);
  constexpr double kShift = 6755399441055744.0;  // 1.5 · 2^52
  const double t = x * 1.4426950408889634 + kShift;
  const double n = t - kShift;
  const double r = (x - n * 0.6931471803691238) - n * 1.9082149292705877e-10;
  double p = 1.0 / 6227020800.0;
  p = p * r + 1.0 / 479001600.0;
  p = p * r + 1.0 / 39916800.0;
  p = p * r + 1.0 / 3628800.0;
  p = p * r + 1.0 / 362880.0;
  p = p * r + 1.0 / 40320.0;
  p = p * r + 1.0 / 5040.0;
  p = p * r + 1.0 / 720.0;
  p = p * r + 1.0 / 120.0;
  p = p * r + 1.0 / 24.0;
  p = p * r + 1.0 / 6.0;
  p = p * r + 0.5;
  p = p * r + 1.0;
  p = p * r + 1.0;
  std::uint64_t bits;
  std::memcpy(&bits, &t, sizeof bits);
  bits = (bits + 1023) << 52;  // n + 1023 in the exponent field
  double scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace

double exp_nonpositive(double x) noexcept { return exp_np(x); }

namespace {

double log_weight(const KernelPoint& k, const kin::Vec3& x) { return -(x - k.p).squaredNorm() / (2.0 * k.sigma * k.sigma); }

struct Extremes {
  double s_max = 0, sigma_max = 0, sigma_min = INFINITY, phi_range = 0, d_range = 0;
};

Extremes extremes(const std::vector<KernelPoint>& pts) {
  Extremes e;
  double phi_lo = INFINITY, phi_hi = -INFINITY, d_lo = INFINITY, d_hi = -INFINITY;
  for (const KernelPoint& k : pts) {
    e.s_max = std::max(e.s_max, k.stiffness);
    e.sigma_max = std::max(e.sigma_max, k.sigma);
    e.sigma_min = std::min(e.sigma_min, k.sigma);
    phi_lo = std::min(phi_lo, k.phi0), phi_hi = std::max(phi_hi, k.phi0);
    d_lo = std::min(d_lo, k.damping), d_hi = std::max(d_hi, k.damping);
  }
  e.phi_range = phi_hi - phi_lo;
  e.d_range = std::max(d_hi - d_lo, d_hi);
  return e;
}

void store(const FieldValue& v, float* out) {
  const kin::Vec3 f = -v.grad;
  out[0] = static_cast<float>(f.x());
  out[1] = static_cast<float>(f.y());
  out[2] = static_cast<float>(f.z());
  out[3] = static_cast<float>(v.psi);
}

}  // namespace

FieldValue evaluate(const std::vector<KernelPoint>& pts, const kin::Vec3& x) {
  Accumulator acc;
  for (const KernelPoint& k : pts) acc.add(k, x, log_weight(k, x));
  return acc.value();
}

// ------------------------------------------------------------------------------ the build

namespace {

using detail::KdTree;

/// What every worker reads: the points, the grid and the cut-off's constants.
struct BuildSetup {
  const std::vector<KernelPoint>& pts;
  const GridSpec& grid;
  const FieldParams& params;
  bool dense = true;
  double L = 0.0;  ///< −ln ε: the cut in log-weight below a node's largest
  double K = 0.0;  ///< the bound's point-independent factor, 2·s_max·σ_max + 4·Δφ·σ_max/σ_min²
  const KdTree& tree;
};

/// One worker's state: the candidate arrays (structure of arrays, sized for every point, so
/// a block never grows them), the hint point and its tallies (order-free sums of counts and a
/// maximum, so their totals do not depend on which worker built which slab). Each worker's
/// state starts on its own cache line: the tallies and the hint are written at every node, and
/// beside another worker's array headers they would bounce the line between the cores.
struct alignas(64) Worker {
  std::vector<std::uint32_t> cidx, sel;
  std::vector<double> se;  // selected log-weights relative to the maximum, then weights
  std::vector<double> cx, cy, cz, cw, ce, cs, cphi, cd;
  std::uint32_t hint = 0;  // the strongest point of the last node: the next block's hint
  double contributions = 0, candidates = 0, bound = 0;

  void allocate(std::size_t n) {
    if (cidx.size() == n) return;
    for (auto* v : {&cx, &cy, &cz, &cw, &ce, &cs, &cphi, &cd, &se}) v->resize(n);
    cidx.resize(n), sel.resize(n);
  }
};

/// A block of at most kBlock³ nodes, [i0, i1) × [j0, j1) × [k0, k1).
struct Block {
  int i0, i1, j0, j1, k0, k1;
  std::int64_t nodes() const { return std::int64_t{i1 - i0} * (j1 - j0) * (k1 - k0); }
};

float* cell_of(FieldGrid& out, int i, int j, int k) {
  const std::int64_t nx = out.grid.dims[0], ny = out.grid.dims[1];
  return &out.data[4 * static_cast<std::size_t>(i + nx * (j + ny * k))];
}

/// The block's candidates into the worker's arrays: a superset of the points within the cut
/// of every node. A lower bound on every node's largest log-weight (from the hint point at the
/// far corner of the block) bounds the radius that holds them. Returns how many.
std::size_t gather_candidates(const BuildSetup& b, const Block& blk, Worker& w) {
  const kin::Vec3 lo = b.grid.node(blk.i0, blk.j0, blk.k0), hi = b.grid.node(blk.i1 - 1, blk.j1 - 1, blk.k1 - 1);
  const kin::Vec3 c = 0.5 * (lo + hi);
  const double half_diag = 0.5 * (hi - lo).norm();
  const KernelPoint& h = b.pts[w.hint];
  const double dh = (c - h.p).norm() + half_diag;
  const double m_lb = -dh * dh / (2.0 * h.sigma * h.sigma);
  std::size_t nc = 0;  // the arrays hold every point: no growth, no checks
  b.tree.within(c, half_diag, std::sqrt(2.0 * (b.L - m_lb)), [&](std::uint32_t idx) {
    const KernelPoint& q = b.pts[idx];
    w.cidx[nc] = idx, w.cx[nc] = q.p.x(), w.cy[nc] = q.p.y(), w.cz[nc] = q.p.z();
    w.cw[nc] = 1.0 / (2.0 * q.sigma * q.sigma);
    w.cs[nc] = q.stiffness, w.cphi[nc] = q.phi0, w.cd[nc] = q.damping;
    ++nc;
  });
  return nc;
}

/// The kernel: the cut-off field at node x from the block's nc candidates — the points within
/// the cut (log-weight ≥ m − L), summed with weights relative to the largest — and the node's
/// error bound N_X · ε · sqrt(2(L − m)) · K. Updates the worker's hint and tallies.
// Flattened: GCC would otherwise call Eigen's assignment loop out of line (it is inlined in
// one big loop body, not here), where its stores may alias the expression's operands.
[[gnu::flatten]] FieldValue cutoff_node(const BuildSetup& b, Worker& wk, std::size_t nc, const kin::Vec3& x) {
  const double xx = x.x(), xy = x.y(), xz = x.z();
  // Eigen maps: SIMD over the candidates, no allocation.
  using Arr = Eigen::Map<Eigen::ArrayXd>;
  const auto n = static_cast<Eigen::Index>(nc);
  Arr e(wk.ce.data(), n);
  e = -((xx - Arr(wk.cx.data(), n)).square() + (xy - Arr(wk.cy.data(), n)).square() + (xz - Arr(wk.cz.data(), n)).square()) *
      Arr(wk.cw.data(), n);
  const double m = nc > 0 ? e.maxCoeff() : -std::numeric_limits<double>::infinity();
  // The points within the cut (and the strongest, the next block's hint), then their weights.
  std::size_t used = 0;
  const double cut = m - b.L;
  const double* ep = wk.ce.data();
  const std::uint32_t* cidx = wk.cidx.data();
  std::uint32_t* selp = wk.sel.data();
  double* sep = wk.se.data();
  std::uint32_t hint = wk.hint;  // a local: the stores to selp could alias the member
  for (std::size_t q = 0; q < nc; ++q) {
    if (ep[q] >= cut) {
      if (ep[q] == m) hint = cidx[q];
      selp[used] = static_cast<std::uint32_t>(q), sep[used++] = ep[q] - m;
    }
  }
  wk.hint = hint;
  for (std::size_t q = 0; q < used; ++q) sep[q] = exp_np(sep[q]);
  // The sums of eqs 2.22–2.24 and of the gradient, on the block's arrays.
  double W = 0, Wphi = 0, Wpsi = 0, ax = 0, ay = 0, az = 0, bx = 0, by = 0, bz = 0, cx_ = 0, cy_ = 0, cz_ = 0;
  const double *px = wk.cx.data(), *py = wk.cy.data(), *pz = wk.cz.data(), *pw = wk.cw.data(), *ps = wk.cs.data(),
               *pphi = wk.cphi.data(), *pd = wk.cd.data();
  for (std::size_t s = 0; s < used; ++s) {
    const std::uint32_t q = selp[s];
    const double w = sep[s];
    const double dx = xx - px[q], dy = xy - py[q], dz = xz - pz[q];
    const double inv_s2 = 2.0 * pw[q];
    const double phi = pphi[q] + 0.5 * ps[q] * (dx * dx + dy * dy + dz * dz);
    const double ws = w * ps[q], wb = w * phi * inv_s2, wc = w * inv_s2;
    W += w, Wphi += w * phi, Wpsi += w * pd[q];
    ax += ws * dx, ay += ws * dy, az += ws * dz;
    bx += wb * dx, by += wb * dy, bz += wb * dz;
    cx_ += wc * dx, cy_ += wc * dy, cz_ += wc * dz;
  }
  Accumulator acc;
  acc.m = m, acc.W = W, acc.Wphi = Wphi, acc.Wpsi = Wpsi;
  acc.A = kin::Vec3(ax, ay, az), acc.B = kin::Vec3(bx, by, bz), acc.C = kin::Vec3(cx_, cy_, cz_);
  wk.contributions += static_cast<double>(used);
  const double n_out = static_cast<double>(b.pts.size() - used);
  wk.bound = std::max(wk.bound, n_out * b.params.cutoff_weight * std::sqrt(2.0 * (b.L - m)) * b.K);
  return acc.value();
}

/// One block: every node dense (every point), or cut off from the block's shared candidates.
void build_block(const BuildSetup& b, const Block& blk, Worker& w, FieldGrid& out) {
  if (b.dense) {
    for (int k = blk.k0; k < blk.k1; ++k)
      for (int j = blk.j0; j < blk.j1; ++j)
        for (int i = blk.i0; i < blk.i1; ++i) {
          store(evaluate(b.pts, b.grid.node(i, j, k)), cell_of(out, i, j, k));
          w.contributions += static_cast<double>(b.pts.size());
        }
    return;
  }
  const std::size_t nc = gather_candidates(b, blk, w);
  w.candidates += static_cast<double>(nc) * static_cast<double>(blk.nodes());
  for (int k = blk.k0; k < blk.k1; ++k)
    for (int j = blk.j0; j < blk.j1; ++j)
      for (int i = blk.i0; i < blk.i1; ++i) store(cutoff_node(b, w, nc, b.grid.node(i, j, k)), cell_of(out, i, j, k));
}

// Work comes in slabs of kBlock z-slices; inside a slab, blocks of kBlock³ nodes share one
// k-d tree query (their candidate set), and each node then scans the candidates.
constexpr int kBlock = 2;

void build_slab(const BuildSetup& b, int slab, Worker& w, FieldGrid& out) {
  const int nx = b.grid.dims[0], ny = b.grid.dims[1], nz = b.grid.dims[2];
  const int k0 = slab * kBlock, k1 = std::min(nz, k0 + kBlock);
  for (int j0 = 0; j0 < ny; j0 += kBlock) {
    for (int i0 = 0; i0 < nx; i0 += kBlock) {
      build_block(b, {i0, std::min(nx, i0 + kBlock), j0, std::min(ny, j0 + kBlock), k0, k1}, w, out);
    }
  }
}

/// The report: the largest per-node bound, the damping bound and the per-node means.
BuildReport make_report(const BuildSetup& b, const Extremes& ex, const std::vector<Worker>& workers, int threads) {
  BuildReport r;
  r.threads = threads;
  double bound = 0, candidates = 0, contributions = 0;
  for (const Worker& w : workers) {
    bound = std::max(bound, w.bound);
    candidates += w.candidates, contributions += w.contributions;
  }
  const auto nodes = static_cast<double>(b.grid.nodes());
  r.force_error_bound = b.dense ? 0.0 : bound;
  r.damping_error_bound = b.dense ? 0.0 : 2.0 * static_cast<double>(b.pts.size()) * b.params.cutoff_weight * ex.d_range;
  r.mean_candidates = candidates / nodes;
  r.mean_contributions = contributions / nodes;
  return r;
}

}  // namespace

FieldGrid build_field(const std::vector<KernelPoint>& pts, const GridSpec& grid, const FieldParams& params, int threads,
                      const Progress& progress, BuildReport* report) {
  FieldGrid out;
  out.grid = grid;
  out.params = params;
  out.demo_points = static_cast<std::uint32_t>(pts.size());
  out.data.assign(static_cast<std::size_t>(grid.nodes()) * 4, 0.0f);

  const bool dense = !(params.cutoff_weight > 0.0);
  const Extremes ex = extremes(pts);
  const std::vector<KernelPoint> none;
  const KdTree tree(dense ? none : pts);  // the tree keeps a reference: never a temporary
  const BuildSetup setup{pts,
                         grid,
                         params,
                         dense,
                         dense ? 0.0 : -std::log(params.cutoff_weight),
                         2.0 * ex.s_max * ex.sigma_max + 4.0 * ex.phi_range * ex.sigma_max / (ex.sigma_min * ex.sigma_min),
                         tree};

  // Slabs are handed out one at a time (their cost varies with the points near them); each
  // worker keeps its arrays and hint from slab to slab.
  const int workers = parallel::worker_count(threads);
  std::vector<Worker> state(static_cast<std::size_t>(workers));
  parallel::ForOptions o;
  o.threads = workers, o.chunk = 1, o.progress = progress;
  const auto slabs = static_cast<std::size_t>((grid.dims[2] + kBlock - 1) / kBlock);
  parallel::parallel_for(slabs, o, [&](std::size_t begin, std::size_t end, int k) {
    Worker& w = state[static_cast<std::size_t>(k)];
    if (!dense) w.allocate(pts.size());
    for (std::size_t slab = begin; slab < end; ++slab) build_slab(setup, static_cast<int>(slab), w, out);
  });
  if (report) *report = make_report(setup, ex, state, workers);
  return out;
}

}  // namespace pcnl::field
