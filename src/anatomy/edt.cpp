#include "src/anatomy/edt.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <type_traits>

#include "src/parallel/parallel_for.hpp"

namespace pcnl::anatomy {

namespace {

constexpr int kTile = 16;  // x columns gathered per tile in the y and z passes
constexpr double kInfD = std::numeric_limits<double>::infinity();
constexpr std::int32_t kInfI = std::numeric_limits<std::int32_t>::max();

template <class T>
constexpr T infinity_of() {
  if constexpr (std::is_same_v<T, double>) {
    return kInfD;
  } else {
    return kInfI;
  }
}

/// One worker's rows: the envelope's roots v and boundaries z, and a tile of columns in and out.
template <class T>
struct Scratch {
  std::vector<int> v;
  std::vector<double> z;                    // double: boundaries
  std::vector<std::int64_t> z_num, z_den;  // integer: boundaries num/den (den 0: ±∞ by the sign of num)
  std::vector<T> in, out;
  explicit Scratch(int n)
      : v(static_cast<std::size_t>(n)),
        z(static_cast<std::size_t>(n) + 1),
        z_num(static_cast<std::size_t>(n) + 1),
        z_den(static_cast<std::size_t>(n) + 1),
        in(static_cast<std::size_t>(n) * kTile),
        out(static_cast<std::size_t>(n) * kTile) {}
};

/// D(p) = min_q h²(p − q)² + f(q) over the finite f(q), in double. The boundary between the
/// parabolas of r < q is s = (f(q) − f(r)) / (2h²(q − r)) + (q + r)/2 (the differences first:
/// no cancellation of h²q² terms).
void envelope(const double* f, double* d, int n, double h2, Scratch<double>& s) {
  int* v = s.v.data();
  double* z = s.z.data();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == kInfD) continue;  // never ∞ − ∞
    if (k < 0) {
      k = 0, v[0] = q, z[0] = -kInfD, z[1] = kInfD;
      continue;
    }
    double b = 0.0;
    for (;;) {  // z[0] = −∞ stops it: at most k + 1 pops
      const int r = v[k];
      b = (f[q] - f[r]) / (2.0 * h2 * (q - r)) + 0.5 * (q + r);
      if (b > z[k]) break;
      --k;
    }
    ++k, v[k] = q, z[k] = b, z[k + 1] = kInfD;
  }
  if (k < 0) {
    std::fill(d, d + n, kInfD);
    return;
  }
  k = 0;
  for (int p = 0; p < n; ++p) {
    while (z[k + 1] < p) ++k;
    const double dq = p - v[k];
    d[p] = h2 * dq * dq + f[v[k]];
  }
}

/// The same in integers (h = 1, values voxel²): s = num/den with den = 2(q − r) > 0, compared
/// by cross-multiplication (|num| ≤ 2·3·1024², den ≤ 2048: products fit in 64 bits).
void envelope(const std::int32_t* f, std::int32_t* d, int n, double, Scratch<std::int32_t>& s) {
  int* v = s.v.data();
  std::int64_t* zn = s.z_num.data();
  std::int64_t* zd = s.z_den.data();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == kInfI) continue;
    if (k < 0) {
      k = 0, v[0] = q, zn[0] = -1, zd[0] = 0, zn[1] = 1, zd[1] = 0;
      continue;
    }
    std::int64_t num = 0, den = 1;
    for (;;) {
      const int r = v[k];
      num = std::int64_t{f[q]} - f[r] + std::int64_t{q} * q - std::int64_t{r} * r;
      den = 2 * std::int64_t{q - r};
      const bool above = zd[k] == 0 ? zn[k] < 0 : num * zd[k] > zn[k] * den;  // s > z[k]
      if (above) break;
      --k;
    }
    ++k, v[k] = q, zn[k] = num, zd[k] = den, zn[k + 1] = 1, zd[k + 1] = 0;
  }
  if (k < 0) {
    std::fill(d, d + n, kInfI);
    return;
  }
  k = 0;
  for (int p = 0; p < n; ++p) {
    while (zd[k + 1] != 0 && zn[k + 1] < std::int64_t{p} * zd[k + 1]) ++k;  // z[k+1] < p
    const std::int64_t dq = p - v[k];
    d[p] = static_cast<std::int32_t>(dq * dq + f[v[k]]);
  }
}

template <class T>
using Scratches = std::vector<Scratch<T>>;

template <class T>
void run(std::size_t items, int workers, Scratches<T>& scratch,
         const std::function<void(std::size_t, Scratch<T>&)>& item) {
  parallel::ForOptions o;
  o.threads = workers;
  parallel::parallel_for(items, o, [&](std::size_t b, std::size_t e, int w) {
    for (std::size_t i = b; i < e; ++i) item(i, scratch[static_cast<std::size_t>(w)]);
  });
}

/// The x pass from the mask (f = 0 on the set, ∞ elsewhere): the nearest set voxel of the row by
/// a forward and a backward sweep, value h²(p − q)² exactly as the envelope computes it.
template <class T>
void pass_x(const Grid3& g, const std::vector<std::uint8_t>& mask, bool to_nonzero, double h2, std::vector<T>& buf,
            int workers, Scratches<T>& scratch) {
  const int nx = g.dims[0];
  const std::size_t rows = static_cast<std::size_t>(g.dims[1]) * static_cast<std::size_t>(g.dims[2]);
  run<T>(rows, workers, scratch, [&](std::size_t row, Scratch<T>& s) {
    const std::size_t base = row * static_cast<std::size_t>(nx);
    const std::uint8_t* m = mask.data() + base;
    int* nearest = s.v.data();
    int last = -1;
    for (int i = 0; i < nx; ++i) {
      if ((m[i] != 0) == to_nonzero) last = i;
      nearest[i] = last;
    }
    last = -1;
    T* out = buf.data() + base;
    for (int i = nx - 1; i >= 0; --i) {
      if ((m[i] != 0) == to_nonzero) last = i;
      const int before = nearest[i];
      const int q = before < 0 ? last : last < 0 ? before : (i - before <= last - i ? before : last);
      if (q < 0) {
        out[i] = infinity_of<T>();
      } else if constexpr (std::is_same_v<T, double>) {
        const double dq = i - q;
        out[i] = h2 * dq * dq;
      } else {
        out[i] = static_cast<T>((i - q) * (i - q));
      }
    }
  });
}

/// The y (axis 1) or z (axis 2) pass: tiles of up to kTile neighbouring x columns, gathered
/// row by row (contiguous reads), transformed, scattered back.
template <class T>
void pass_columns(const Grid3& g, int axis, double h2, std::vector<T>& buf, int workers, Scratches<T>& scratch) {
  const std::size_t nx = static_cast<std::size_t>(g.dims[0]), ny = static_cast<std::size_t>(g.dims[1]);
  const int n = g.dims[axis];
  const std::size_t stride = axis == 1 ? nx : nx * ny;
  const std::size_t other_stride = axis == 1 ? nx * ny : nx;
  const std::size_t others = static_cast<std::size_t>(axis == 1 ? g.dims[2] : g.dims[1]);
  const std::size_t tiles = (nx + kTile - 1) / kTile;
  run<T>(tiles * others, workers, scratch, [&](std::size_t item, Scratch<T>& s) {
    const std::size_t x0 = (item % tiles) * kTile;
    const std::size_t w = std::min<std::size_t>(kTile, nx - x0);
    T* base = buf.data() + x0 + (item / tiles) * other_stride;
    const std::size_t len = static_cast<std::size_t>(n);
    for (std::size_t p = 0; p < len; ++p) {
      const T* row = base + p * stride;
      for (std::size_t c = 0; c < w; ++c) s.in[c * len + p] = row[c];
    }
    for (std::size_t c = 0; c < w; ++c) envelope(s.in.data() + c * len, s.out.data() + c * len, n, h2, s);
    for (std::size_t p = 0; p < len; ++p) {
      T* row = base + p * stride;
      for (std::size_t c = 0; c < w; ++c) row[c] = s.out[c * len + p];
    }
  });
}

/// The squared transform into buf (double: mm²; integer: voxel²).
template <class T>
void transform(const Grid3& g, const std::vector<std::uint8_t>& mask, bool to_nonzero, std::vector<T>& buf,
               int threads) {
  const Vec3 h = g.spacing();
  const bool integer = std::is_same_v<T, std::int32_t>;
  const int workers = parallel::worker_count(threads);
  Scratches<T> scratch;
  const int longest = std::max({g.dims[0], g.dims[1], g.dims[2]});
  for (int w = 0; w < workers; ++w) scratch.emplace_back(longest);
  buf.assign(g.voxels(), T{0});
  pass_x<T>(g, mask, to_nonzero, integer ? 1.0 : h[0] * h[0], buf, workers, scratch);
  pass_columns<T>(g, 1, integer ? 1.0 : h[1] * h[1], buf, workers, scratch);
  pass_columns<T>(g, 2, integer ? 1.0 : h[2] * h[2], buf, workers, scratch);
}

void check_input(const Grid3& g, const std::vector<std::uint8_t>& mask, const EdtOptions& o) {
  for (int a = 0; a < 3; ++a) {
    if (g.dims[a] < 1 || g.dims[a] > kMaxEdtDim) {
      throw EdtError("distance transform: grid dimension " + std::to_string(a + 1) + ": expected 1 to " +
                     std::to_string(kMaxEdtDim) + " voxels, found " +
                     std::to_string(g.dims[a]));
    }
  }
  const Vec3 h = g.spacing();
  if (!(h.allFinite() && h.minCoeff() > 0)) throw EdtError("distance transform: the grid's spacing must be finite and > 0");
  if (mask.size() != g.voxels()) {
    throw EdtError("distance transform: mask of " + std::to_string(mask.size()) + " values, expected " +
                   std::to_string(g.voxels()) + " for the grid");
  }
  if (!(o.clamp_mm > 0)) throw EdtError("distance transform: clamp_mm must be > 0, found " + std::to_string(o.clamp_mm));
}

/// φ without the emptiness check (a ROI's crop may hold no voxel of the set: φ = +clamp).
SignedDistance signed_unchecked(const Grid3& g, const std::vector<std::uint8_t>& mask, const EdtOptions& o) {
  SignedDistance out;
  out.grid = g;
  out.algorithm = edt_algorithm_for(g);
  out.clamp_mm = o.clamp_mm;
  out.phi.assign(g.voxels(), 0.0);
  const double h = g.spacing()[0];
  const double clamp = o.clamp_mm;
  auto fill = [&](const auto& buf, bool set_nonzero, double sign, double scale2) {
    parallel::ForOptions po;
    po.threads = o.threads;
    parallel::parallel_for(buf.size(), po, [&](std::size_t b, std::size_t e, int) {
      for (std::size_t i = b; i < e; ++i) {
        if ((mask[i] != 0) == set_nonzero) continue;  // its own distance to the set is 0
        const double d2 = buf[i] == infinity_of<std::decay_t<decltype(buf[0])>>() ? kInfD : double(buf[i]) * scale2;
        out.phi[i] = sign * std::fmin(std::sqrt(d2), clamp);
      }
    });
  };
  if (out.algorithm == EdtAlgorithm::felzenszwalb_integer) {
    std::vector<std::int32_t> buf;
    transform(g, mask, true, buf, o.threads);
    fill(buf, true, 1.0, h * h);
    transform(g, mask, false, buf, o.threads);
    fill(buf, false, -1.0, h * h);
  } else {
    std::vector<double> buf;
    transform(g, mask, true, buf, o.threads);
    fill(buf, true, 1.0, 1.0);
    transform(g, mask, false, buf, o.threads);
    fill(buf, false, -1.0, 1.0);
  }
  return out;
}

void refuse_empty(const std::vector<std::uint8_t>& mask) {
  if (std::none_of(mask.begin(), mask.end(), [](std::uint8_t m) { return m != 0; })) {
    throw EdtError("distance transform: the mask has no voxel (an absent label has no distance field)");
  }
}

}  // namespace

EdtAlgorithm edt_algorithm_for(const Grid3& grid) {
  const Vec3 h = grid.spacing();
  return h[0] == h[1] && h[1] == h[2] ? EdtAlgorithm::felzenszwalb_integer : EdtAlgorithm::felzenszwalb_double;
}

std::vector<double> squared_distance(const Grid3& grid, const std::vector<std::uint8_t>& mask, bool to_nonzero,
                                     const EdtOptions& options) {
  check_input(grid, mask, options);
  std::vector<double> out;
  if (edt_algorithm_for(grid) == EdtAlgorithm::felzenszwalb_integer) {
    std::vector<std::int32_t> buf;
    transform(grid, mask, to_nonzero, buf, options.threads);
    const double h = grid.spacing()[0];
    out.resize(buf.size());
    for (std::size_t i = 0; i < buf.size(); ++i) out[i] = buf[i] == kInfI ? kInfD : double(buf[i]) * (h * h);
  } else {
    transform(grid, mask, to_nonzero, out, options.threads);
  }
  return out;
}

SignedDistance signed_distance(const Grid3& grid, const std::vector<std::uint8_t>& mask, const EdtOptions& options) {
  check_input(grid, mask, options);
  refuse_empty(mask);
  return signed_unchecked(grid, mask, options);
}

SignedDistance signed_distance_roi(const Grid3& grid, const std::vector<std::uint8_t>& mask, const Roi& roi,
                                   const EdtOptions& options) {
  check_input(grid, mask, options);
  if (!std::isfinite(options.clamp_mm)) throw EdtError("distance transform: a ROI needs a finite clamp_mm (D_max)");
  for (int a = 0; a < 3; ++a) {
    if (roi.size[a] < 1 || roi.lo[a] < 0 || roi.lo[a] + roi.size[a] > grid.dims[a]) {
      throw EdtError("distance transform: ROI axis " + std::to_string(a + 1) + ": voxels " + std::to_string(roi.lo[a]) +
                     " + " + std::to_string(roi.size[a]) + " leave the grid of " + std::to_string(grid.dims[a]));
    }
  }
  refuse_empty(mask);
  const Vec3 h = grid.spacing();
  Index3 lo{}, size{};
  for (int a = 0; a < 3; ++a) {
    const double grow = std::ceil(options.clamp_mm / h[a]);
    const int g = grow >= grid.dims[a] ? grid.dims[a] : static_cast<int>(grow);
    lo[a] = std::max(0, roi.lo[a] - g);
    size[a] = std::min(grid.dims[a], roi.lo[a] + roi.size[a] + g) - lo[a];
  }
  const Grid3 grown = grid.crop(lo, size);
  std::vector<std::uint8_t> sub(grown.voxels());
  for (int k = 0; k < size[2]; ++k)
    for (int j = 0; j < size[1]; ++j)
      for (int i = 0; i < size[0]; ++i) sub[grown.linear(i, j, k)] = mask[grid.linear(lo[0] + i, lo[1] + j, lo[2] + k)];
  const SignedDistance big = signed_unchecked(grown, sub, options);
  SignedDistance out;
  out.grid = grid.crop(roi.lo, roi.size);
  out.algorithm = big.algorithm;
  out.clamp_mm = big.clamp_mm;
  out.phi.resize(out.grid.voxels());
  for (int k = 0; k < roi.size[2]; ++k)
    for (int j = 0; j < roi.size[1]; ++j)
      for (int i = 0; i < roi.size[0]; ++i) {
        out.phi[out.grid.linear(i, j, k)] =
            big.phi[grown.linear(roi.lo[0] - lo[0] + i, roi.lo[1] - lo[1] + j, roi.lo[2] - lo[2] + k)];
      }
  return out;
}

}  // namespace pcnl::anatomy
