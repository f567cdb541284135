#include "src/assess/stats.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace pcnl::assess {

Summary summarize(const std::vector<double>& v) {
  Summary s;
  s.n = static_cast<int>(v.size());
  if (v.empty()) return s;
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / s.n;
  if (s.n < 2) return s;
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.sd = std::sqrt(ss / (s.n - 1));
  return s;
}

namespace {

// The continued fraction of I_x(a, b) (modified Lentz), valid for x < (a + 1)/(a + b + 2).
double beta_fraction(double a, double b, double x) {
  constexpr double kTiny = 1e-300, kEps = 1e-15;
  constexpr int kMaxTerms = 500;
  double c = 1.0, d = 1.0 - (a + b) * x / (a + 1.0);
  if (std::abs(d) < kTiny) d = kTiny;
  d = 1.0 / d;
  double f = d;
  for (int m = 1; m <= kMaxTerms; ++m) {
    const double m2 = 2.0 * m;
    double num = m * (b - m) * x / ((a + m2 - 1.0) * (a + m2));
    for (int half = 0; half < 2; ++half) {
      d = 1.0 + num * d;
      if (std::abs(d) < kTiny) d = kTiny;
      c = 1.0 + num / c;
      if (std::abs(c) < kTiny) c = kTiny;
      d = 1.0 / d;
      f *= c * d;
      num = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1.0));
    }
    if (std::abs(c * d - 1.0) < kEps) break;
  }
  return f;
}

}  // namespace

double incomplete_beta(double a, double b, double x) {
  if (!(a > 0 && b > 0 && x >= 0 && x <= 1)) return std::nan("");
  if (x == 0 || x == 1) return x;
  const double log_front = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  const double front = std::exp(log_front);
  if (x < (a + 1.0) / (a + b + 2.0)) return front * beta_fraction(a, b, x) / a;
  return 1.0 - front * beta_fraction(b, a, 1.0 - x) / b;
}

double student_t_two_sided(double t, double df) {
  if (!(df > 0) || std::isnan(t)) return std::nan("");
  if (std::isinf(t)) return 0.0;
  return incomplete_beta(0.5 * df, 0.5, df / (df + t * t));
}

WelchResult welch_t(const std::vector<double>& a, const std::vector<double>& b) {
  WelchResult r;
  const Summary sa = summarize(a), sb = summarize(b);
  if (sa.n < 2 || sb.n < 2) return r;
  const double va = sa.sd * sa.sd / sa.n, vb = sb.sd * sb.sd / sb.n;
  if (!(va + vb > 0)) return r;
  r.valid = true;
  r.t = (sa.mean - sb.mean) / std::sqrt(va + vb);
  r.df = (va + vb) * (va + vb) / (va * va / (sa.n - 1) + vb * vb / (sb.n - 1));
  r.p = student_t_two_sided(r.t, r.df);
  const double pooled = std::sqrt(((sa.n - 1) * sa.sd * sa.sd + (sb.n - 1) * sb.sd * sb.sd) / (sa.n + sb.n - 2));
  const double correction = 1.0 - 3.0 / (4.0 * (sa.n + sb.n) - 9.0);
  r.hedges_g = pooled > 0 ? (sa.mean - sb.mean) / pooled * correction : 0.0;
  return r;
}

namespace {

// P(U ≤ u) under the null for sizes m, n without ties: the counts of rank arrangements by U,
// f(i, j, k) = f(i − 1, j, k − j) + f(i, j − 1, k) (the largest value belongs to a and beats all
// j values of b, or to b), two layers of i, each j's counts at a fixed stride.
double exact_u_cdf(int m, int n, int u) {
  const std::size_t stride = static_cast<std::size_t>(m) * static_cast<std::size_t>(n) + 1;
  const std::size_t layer = (static_cast<std::size_t>(n) + 1) * stride;
  std::vector<double> prev(layer, 0.0), cur(layer, 0.0);
  for (std::size_t j = 0; j <= static_cast<std::size_t>(n); ++j) prev[j * stride] = 1.0;  // i = 0: U = 0
  for (int i = 1; i <= m; ++i) {
    std::fill(cur.begin(), cur.end(), 0.0);
    cur[0] = 1.0;  // j = 0
    for (std::size_t j = 1; j <= static_cast<std::size_t>(n); ++j) {
      for (std::size_t k = 0; k < stride; ++k) {
        const double from_a = k >= j ? prev[j * stride + k - j] : 0.0;
        cur[j * stride + k] = from_a + cur[(j - 1) * stride + k];
      }
    }
    prev.swap(cur);
  }
  double total = 0, below = 0;
  const std::size_t row = static_cast<std::size_t>(n) * stride;
  for (std::size_t k = 0; k < stride; ++k) {
    total += prev[row + k];
    if (static_cast<int>(k) <= u) below += prev[row + k];
  }
  return below / total;
}

}  // namespace

MannWhitneyResult mann_whitney(const std::vector<double>& a, const std::vector<double>& b) {
  MannWhitneyResult r;
  const int na = static_cast<int>(a.size()), nb = static_cast<int>(b.size());
  if (na == 0 || nb == 0) return r;
  r.valid = true;
  bool ties = false;
  for (double x : a) {
    for (double y : b) {
      r.u += x > y ? 1.0 : x == y ? 0.5 : 0.0;
      ties = ties || x == y;
    }
  }
  const double nn = static_cast<double>(na) * nb;
  r.rank_biserial = 2.0 * r.u / nn - 1.0;
  // Any tie (within or between the groups) leaves the exact table, which assumes distinct ranks.
  std::vector<double> all(a);
  all.insert(all.end(), b.begin(), b.end());
  std::sort(all.begin(), all.end());
  double tie_term = 0;
  for (std::size_t i = 0; i < all.size();) {
    std::size_t j = i;
    while (j < all.size() && all[j] == all[i]) ++j;
    const double t = static_cast<double>(j - i);
    tie_term += t * t * t - t;
    ties = ties || t > 1;
    i = j;
  }
  if (!ties && nn <= 1e4) {
    r.exact = true;
    const int u = static_cast<int>(std::lround(r.u));
    const double lower = exact_u_cdf(na, nb, u), upper = 1.0 - exact_u_cdf(na, nb, u - 1);
    r.p = std::min(1.0, 2.0 * std::min(lower, upper));
    return r;
  }
  const double n = na + nb;
  const double var = nn / 12.0 * ((n + 1) - tie_term / (n * (n - 1)));
  if (!(var > 0)) return r;  // every value equal: p = 1
  const double z = (std::abs(r.u - nn / 2.0) - 0.5) / std::sqrt(var);
  r.p = std::min(1.0, std::erfc(std::max(z, 0.0) / std::sqrt(2.0)));
  return r;
}

}  // namespace pcnl::assess
