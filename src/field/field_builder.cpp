#include "src/field/field_builder.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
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
      const double local = (i == 0 || i + 1 == n) ? std::max(prev, next) : 0.5 * (prev + next);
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
    const double w = std::exp(e - m);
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

  template <class F>
  void within(const kin::Vec3& x, double r, F&& visit) const {
    if (nodes_.empty()) return;
    const double r2 = r * r;
    std::uint32_t stack[96];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[stack[--top]];
      const kin::Vec3 d = (n.lo - x).cwiseMax(x - n.hi).cwiseMax(0.0);
      if (d.squaredNorm() > r2) continue;
      if (n.leaf) {
        for (std::uint32_t i = n.begin; i < n.end; ++i) {
          const std::uint32_t k = index_[i];
          if ((pts_[k].p - x).squaredNorm() <= r2) visit(k);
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
    std::uint32_t begin, end, left = 0, right = 0;
    bool leaf = false;
  };

  std::uint32_t build(std::uint32_t begin, std::uint32_t end) {
    const auto id = static_cast<std::uint32_t>(nodes_.size());
    nodes_.push_back({});
    kin::Vec3 lo = kin::Vec3::Constant(INFINITY), hi = kin::Vec3::Constant(-INFINITY);
    for (std::uint32_t i = begin; i < end; ++i) {
      lo = lo.cwiseMin(pts_[index_[i]].p);
      hi = hi.cwiseMax(pts_[index_[i]].p);
    }
    Node n{lo, hi, begin, end};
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

  auto work = [&](int t) {
    struct Cand {
      std::uint32_t k;
      double e;
    };
    std::vector<Cand> cand;
    cand.reserve(4096);
    std::uint32_t hint = 0;
    for (int k = next_slice++; k < nz; k = next_slice++) {
      for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < nx; ++i) {
          const kin::Vec3 x = grid.node(i, j, k);
          float* cell = &out.data[4 * static_cast<std::size_t>(i + std::int64_t{nx} * (j + std::int64_t{ny} * k))];
          if (dense) {
            store(evaluate(pts, x), cell);
            contributions[t] += static_cast<double>(pts.size());
            continue;
          }
          // The previous node's strongest point bounds the largest log-weight from below,
          // which bounds the radius that holds every point within the cut.
          const double m_lb = log_weight(pts[hint], x);
          const double r = ex.sigma_max * std::sqrt(2.0 * (L - m_lb));
          cand.clear();
          double m = -INFINITY;
          tree.within(x, r, [&](std::uint32_t idx) {
            const double e = log_weight(pts[idx], x);
            if (e >= m_lb - L) cand.push_back({idx, e});
            if (e > m) m = e, hint = idx;
          });
          Accumulator acc;
          std::size_t used = 0;
          for (const Cand& c : cand) {
            if (c.e >= m - L) acc.add(pts[c.k], x, c.e), ++used;
          }
          store(acc.value(), cell);
          contributions[t] += static_cast<double>(used);
          const double n_out = static_cast<double>(pts.size() - used);
          bound[t] = std::max(bound[t], n_out * params.cutoff_weight * std::sqrt(2.0 * (L - m)) * K);
        }
      }
      ++done_slices;
    }
  };

  // `threads` workers take z-slices; the calling thread only reports progress.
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
    report->mean_contributions = std::accumulate(contributions.begin(), contributions.end(), 0.0) /
                                 static_cast<double>(grid.nodes());
  }
  return out;
}

}  // namespace pcnl::field
