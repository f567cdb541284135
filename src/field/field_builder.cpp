#include "src/field/field_builder.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>
#include <thread>

#include "src/config/config_error.hpp"

namespace pcnl::field {

// ------------------------------------------------------------------------------ stiffness

double Stiffness::at(const kin::Vec3& p) const {
  if (kind == Kind::constant) return outside;
  // Signed distance to the tissue surface, negative inside.
  const double d = kind == Kind::tissue_sphere ? (p - center).norm() - radius
                                                : (p - center).dot(normal.normalized());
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
      throw config::ConfigError(raw.source, "", 0, 0,
                                "the path is shorter than two resampling spacings (" +
                                    std::to_string(p.resample_spacing * 1e3) + " mm)");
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
  kin::Vec3 A = kin::Vec3::Zero();   // Σ w S (ξ − ξⁿ)
  kin::Vec3 B = kin::Vec3::Zero();   // Σ w φ (ξ − ξⁿ)/σ²
  kin::Vec3 C = kin::Vec3::Zero();   // Σ w (ξ − ξⁿ)/σ²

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

double log_weight(const KernelPoint& k, const kin::Vec3& x) {
  return -(x - k.p).squaredNorm() / (2.0 * k.sigma * k.sigma);
}

/// A static k-d tree over the kernel points: leaves of up to 8 points, bounding boxes per
/// node, radius queries with an explicit fixed stack.
class KdTree {
 public:
  explicit KdTree(const std::vector<KernelPoint>& pts) : pts_(pts), index_(pts.size()) {
    std::iota(index_.begin(), index_.end(), 0u);
    if (!pts.empty()) build(0, static_cast<std::uint32_t>(pts.size()));
  }

  /// Visits every point p with |p − x| ≤ a + b·σ_p (a radius that grows with each point's
  /// own σ, so that a few wide kernels do not widen the search for all).
  template <class F>
  void within(const kin::Vec3& x, double a, double b, F&& visit) const {
    if (nodes_.empty()) return;
    std::uint32_t stack[96];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[stack[--top]];
      const kin::Vec3 d = (n.lo - x).cwiseMax(x - n.hi).cwiseMax(0.0);
      const double rn = a + b * n.sigma_max;
      if (d.squaredNorm() > rn * rn) continue;
      if (n.leaf) {
        for (std::uint32_t i = n.begin; i < n.end; ++i) {
          const std::uint32_t k = index_[i];
          const double r = a + b * pts_[k].sigma;
          if ((pts_[k].p - x).squaredNorm() <= r * r) visit(k);
        }
      } else if (top + 2 <= 96) {
        stack[top++] = n.left;
        stack[top++] = n.right;
      }
    }
  }

 private:
  struct Node {
    kin::Vec3 lo = kin::Vec3::Zero(), hi = kin::Vec3::Zero();
    double sigma_max = 0.0;
    std::uint32_t begin, end, left = 0, right = 0;
    bool leaf = false;
  };

  std::uint32_t build(std::uint32_t begin, std::uint32_t end) {
    const auto id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back({});
    kin::Vec3 lo = kin::Vec3::Constant(INFINITY), hi = kin::Vec3::Constant(-INFINITY);
    double sigma_max = 0.0;
    for (std::uint32_t i = begin; i < end; ++i) {
      lo = lo.cwiseMin(pts_[index_[i]].p);
      hi = hi.cwiseMax(pts_[index_[i]].p);
      sigma_max = std::max(sigma_max, pts_[index_[i]].sigma);
    }
    Node n{lo, hi, sigma_max, begin, end};
    if (end - begin <= 8) {
      n.leaf = true;
      nodes_[id] = n;
      return id;
    }
    int axis;
    (hi - lo).maxCoeff(&axis);
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(index_.begin() + begin, index_.begin() + mid, index_.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) { return pts_[a].p[axis] < pts_[b].p[axis]; });
    n.left = build(begin, mid);
    n.right = build(mid, end);
    nodes_[id] = n;
    return id;
  }

  const std::vector<KernelPoint>& pts_;
  std::vector<std::uint32_t> index_;
  std::vector<Node> nodes_;
};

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

FieldGrid build_field(const std::vector<KernelPoint>& pts, const GridSpec& grid,
                      const FieldParams& params, int threads, const Progress& progress,
                      BuildReport* report) {
  const auto t0 = std::chrono::steady_clock::now();
  FieldGrid out;
  out.grid = grid;
  out.params = params;
  out.demo_points = static_cast<std::uint32_t>(pts.size());
  out.data.assign(static_cast<std::size_t>(grid.nodes()) * 4, 0.0f);

  const bool dense = !(params.cutoff_weight > 0.0);
  const double L = dense ? 0.0 : -std::log(params.cutoff_weight);
  const Extremes ex = extremes(pts);
  const std::vector<KernelPoint> none;
  const KdTree tree(dense ? none : pts);  // the tree keeps a reference: never a temporary
  const double K = 2.0 * ex.s_max * ex.sigma_max + 4.0 * ex.phi_range * ex.sigma_max / (ex.sigma_min * ex.sigma_min);

  if (threads <= 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int nz = grid.dims[2], ny = grid.dims[1], nx = grid.dims[0];
  std::atomic<int> next_slice{0}, done_slices{0};
  std::vector<double> bound(static_cast<std::size_t>(threads), 0.0);
  std::vector<double> contributions(static_cast<std::size_t>(threads), 0.0);
  std::vector<double> candidates(static_cast<std::size_t>(threads), 0.0);

  // Work comes in slabs of kBlock z-slices; inside a slab, blocks of kBlock³ nodes share one
  // k-d tree query (their candidate set), and each node then scans the candidates.
  constexpr int kBlock = 2;
  const int slabs = (nz + kBlock - 1) / kBlock;
  auto work = [&](int t) {
    std::vector<std::uint32_t> cidx, sel;
    std::vector<double> se;  // selected log-weights relative to the maximum, then weights
    std::vector<double> cx, cy, cz, cw, ce, cs, cphi, cd;  // candidates, structure of arrays
    for (auto* v : {&cx, &cy, &cz, &cw, &ce, &cs, &cphi, &cd, &se}) v->resize(pts.size());
    cidx.resize(pts.size()), sel.resize(pts.size());
    std::uint32_t hint = 0;
    double my_contributions = 0, my_bound = 0, my_candidates = 0;  // per thread: no shared cache lines per node
    for (int slab = next_slice++; slab < slabs; slab = next_slice++) {
      const int k0 = slab * kBlock, k1 = std::min(nz, k0 + kBlock);
      for (int j0 = 0; j0 < ny; j0 += kBlock) {
        const int j1 = std::min(ny, j0 + kBlock);
        for (int i0 = 0; i0 < nx; i0 += kBlock) {
          const int i1 = std::min(nx, i0 + kBlock);
          const kin::Vec3 lo = grid.node(i0, j0, k0), hi = grid.node(i1 - 1, j1 - 1, k1 - 1);
          if (dense) {
            for (int k = k0; k < k1; ++k)
              for (int j = j0; j < j1; ++j)
                for (int i = i0; i < i1; ++i) {
                  float* cell = &out.data[4 * static_cast<std::size_t>(i + std::int64_t{nx} * (j + std::int64_t{ny} * k))];
                  store(evaluate(pts, grid.node(i, j, k)), cell);
                  my_contributions += static_cast<double>(pts.size());
                }
            continue;
          }
          // A lower bound on every node's largest log-weight (from the hint point at the far
          // corner of the block) bounds the radius that holds every point within the cut.
          const kin::Vec3 c = 0.5 * (lo + hi);
          const double half_diag = 0.5 * (hi - lo).norm();
          const KernelPoint& h = pts[hint];
          const double dh = (c - h.p).norm() + half_diag;
          const double m_lb = -dh * dh / (2.0 * h.sigma * h.sigma);
          std::size_t nc = 0;  // the arrays hold every point: no growth, no checks
          tree.within(c, half_diag, std::sqrt(2.0 * (L - m_lb)), [&](std::uint32_t idx) {
            const KernelPoint& q = pts[idx];
            cidx[nc] = idx, cx[nc] = q.p.x(), cy[nc] = q.p.y(), cz[nc] = q.p.z();
            cw[nc] = 1.0 / (2.0 * q.sigma * q.sigma);
            cs[nc] = q.stiffness, cphi[nc] = q.phi0, cd[nc] = q.damping;
            ++nc;
          });
          my_candidates += static_cast<double>(nc) * (k1 - k0) * (j1 - j0) * (i1 - i0);

          for (int k = k0; k < k1; ++k)
            for (int j = j0; j < j1; ++j)
              for (int i = i0; i < i1; ++i) {
                const kin::Vec3 x = grid.node(i, j, k);
                const double xx = x.x(), xy = x.y(), xz = x.z();
                // Eigen maps: SIMD over the candidates, no allocation.
                using Arr = Eigen::Map<Eigen::ArrayXd>;
                const auto n = static_cast<Eigen::Index>(nc);
                Arr e(ce.data(), n);
                e = -((xx - Arr(cx.data(), n)).square() + (xy - Arr(cy.data(), n)).square() +
                      (xz - Arr(cz.data(), n)).square()) * Arr(cw.data(), n);
                const double m = nc > 0 ? e.maxCoeff() : -std::numeric_limits<double>::infinity();
                // The points within the cut (and the strongest, the next block's hint), then
                // their weights.
                std::size_t used = 0;
                const double cut = m - L;
                const double* ep = ce.data();
                std::uint32_t* selp = sel.data();
                double* sep = se.data();
                for (std::size_t q = 0; q < nc; ++q) {
                  if (ep[q] >= cut) {
                    if (ep[q] == m) hint = cidx[q];
                    selp[used] = static_cast<std::uint32_t>(q), sep[used++] = ep[q] - m;
                  }
                }
                for (std::size_t q = 0; q < used; ++q) sep[q] = exp_np(sep[q]);
                // The sums of eqs 2.22–2.24 and of the gradient, on the block's arrays.
                double W = 0, Wphi = 0, Wpsi = 0, ax = 0, ay = 0, az = 0, bx = 0, by = 0, bz = 0,
                       cx_ = 0, cy_ = 0, cz_ = 0;
                const double *px = cx.data(), *py = cy.data(), *pz = cz.data(), *pw = cw.data(),
                             *ps = cs.data(), *pphi = cphi.data(), *pd = cd.data();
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
                float* cell = &out.data[4 * static_cast<std::size_t>(i + std::int64_t{nx} * (j + std::int64_t{ny} * k))];
                store(acc.value(), cell);
                my_contributions += static_cast<double>(used);
                const double n_out = static_cast<double>(pts.size() - used);
                my_bound = std::max(my_bound, n_out * params.cutoff_weight * std::sqrt(2.0 * (L - m)) * K);
              }
        }
      }
      done_slices += k1 - k0;
    }
    contributions[t] = my_contributions;
    candidates[t] = my_candidates;
    bound[t] = my_bound;
  };

  // `threads` workers take slabs; the calling thread only reports progress.
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work, t);
  for (int tick = 0; progress && done_slices.load() < nz; ++tick) {
    if (tick % 10 == 0) progress(static_cast<double>(done_slices.load()) / nz);
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  for (std::thread& th : pool) th.join();
  if (progress) progress(1.0);

  if (report) {
    report->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report->threads = threads;
    report->force_error_bound = dense ? 0.0 : *std::max_element(bound.begin(), bound.end());
    report->damping_error_bound = dense ? 0.0 : 2.0 * static_cast<double>(pts.size()) * params.cutoff_weight * ex.d_range;
    report->mean_candidates = std::accumulate(candidates.begin(), candidates.end(), 0.0) /
                              static_cast<double>(grid.nodes());
    report->mean_contributions = std::accumulate(contributions.begin(), contributions.end(), 0.0) /
                                 static_cast<double>(grid.nodes());
  }
  return out;
}

}  // namespace pcnl::field
