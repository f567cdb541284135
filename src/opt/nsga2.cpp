#include "src/opt/nsga2.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "src/parallel/parallel_for.hpp"

namespace pcnl::opt {

namespace {

bool crowded_better(const Individual& a, const Individual& b) {
  return a.rank < b.rank || (a.rank == b.rank && a.crowding > b.crowding);
}

/// Evaluates pop[from..]: each individual on its own, in contiguous blocks per worker (the
/// result does not depend on the partition).
void evaluate_all(const Problem& p, std::vector<Individual>& pop, std::size_t from, int threads) {
  parallel::ForOptions o;
  o.threads = threads;
  parallel::parallel_for(pop.size() - from, o, [&](std::size_t begin, std::size_t end, int) {
    std::vector<double> g(static_cast<std::size_t>(std::max(p.constraints, 1)));
    for (std::size_t i = begin; i < end; ++i) {
      Individual& ind = pop[from + i];
      ind.f.assign(static_cast<std::size_t>(p.objectives), 0.0);
      std::fill(g.begin(), g.end(), 0.0);
      p.evaluate(ind.x.data(), ind.f.data(), g.data());
      ind.violation = 0.0;
      for (int k = 0; k < p.constraints; ++k) ind.violation += std::max(0.0, g[k]);
      for (double& v : ind.f) {
        if (!std::isfinite(v)) v = std::numeric_limits<double>::max();  // never NaN into the sort
      }
    }
  });
}

/// +1: i dominates j, −1: j dominates i, 0: neither (constraint-domination: the smaller
/// violation wins; equal violations compare the objectives).
int domination(const double* fi, double vi, const double* fj, double vj, std::size_t m) {
  if (vi < vj) return 1;
  if (vi > vj) return -1;
  bool better = false, worse = false;
  for (std::size_t k = 0; k < m && !(better && worse); ++k) {
    better |= fi[k] < fj[k];
    worse |= fi[k] > fj[k];
  }
  return better && !worse ? 1 : worse && !better ? -1 : 0;
}

/// Peels the fronts off the domination matrix and the domination counts; sets rank.
std::vector<std::vector<int>> peel_fronts(std::vector<Individual>& pop, const std::vector<unsigned char>& dom,
                                          std::vector<int>& count) {
  const int n = static_cast<int>(pop.size());
  std::vector<std::vector<int>> fronts(1);
  for (int i = 0; i < n; ++i) {
    if (count[i] == 0) pop[i].rank = 0, fronts[0].push_back(i);
  }
  for (std::size_t r = 0; r < fronts.size() && !fronts[r].empty(); ++r) {
    std::vector<int> next;
    for (int i : fronts[r]) {
      const unsigned char* row = &dom[static_cast<std::size_t>(i) * n];
      for (int j = 0; j < n; ++j) {
        if (row[j] && --count[j] == 0) pop[j].rank = static_cast<int>(r + 1), next.push_back(j);
      }
    }
    if (!next.empty()) fronts.push_back(std::move(next));
  }
  return fronts;
}

}  // namespace

std::vector<std::vector<int>> non_dominated_sort(std::vector<Individual>& pop, int threads) {
  // Each pair is compared once, in one pass over its objectives, on a flat copy of them; the
  // domination relation goes into an n × n byte matrix rather than n growing lists. Rows are
  // handed out in small chunks (row i holds n − i − 1 pairs); the worker of row i writes only
  // that row's pairs (a byte each) and counts into its own array: integer counts, so the sum
  // does not depend on which worker took which row.
  const int n = static_cast<int>(pop.size());
  const std::size_t m = n > 0 ? pop[0].f.size() : 0;
  std::vector<double> F(static_cast<std::size_t>(n) * m);
  for (int i = 0; i < n; ++i) std::copy(pop[i].f.begin(), pop[i].f.end(), F.begin() + static_cast<long>(i * m));
  std::vector<unsigned char> dom(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), 0);
  parallel::ForOptions o;
  o.threads = std::clamp(n >= 256 ? threads : 1, 1, 64);
  o.chunk = 8;
  std::vector<std::vector<int>> counts(static_cast<std::size_t>(o.threads), std::vector<int>(static_cast<std::size_t>(n), 0));
  std::vector<double> V(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) V[static_cast<std::size_t>(i)] = pop[i].violation;
  parallel::parallel_for(static_cast<std::size_t>(n), o, [&](std::size_t begin, std::size_t end, int worker) {
    // Plain pointers: the byte stores into dom may alias anything, so members and vectors
    // would be reloaded for every pair.
    int* count = counts[static_cast<std::size_t>(worker)].data();
    unsigned char* d = dom.data();
    const double *f = F.data(), *v = V.data();
    const auto nn = static_cast<std::size_t>(n);
    for (std::size_t i = begin; i < end; ++i) {
      const double* fi = f + i * m;
      const double vi = v[i];
      for (std::size_t j = i + 1; j < nn; ++j) {
        const int rel = domination(fi, vi, f + j * m, v[j], m);
        if (rel > 0) d[i * nn + j] = 1, ++count[j];
        else if (rel < 0) d[j * nn + i] = 1, ++count[i];
      }
    }
  });
  std::vector<int> count(static_cast<std::size_t>(n), 0);
  for (const std::vector<int>& c : counts) {
    for (int i = 0; i < n; ++i) count[static_cast<std::size_t>(i)] += c[static_cast<std::size_t>(i)];
  }
  return peel_fronts(pop, dom, count);
}

void crowding_distance(std::vector<Individual>& pop, const std::vector<int>& front) {
  for (int i : front) pop[i].crowding = 0.0;
  if (front.empty()) return;
  const std::size_t m = pop[front[0]].f.size();
  std::vector<int> idx(front);
  for (std::size_t k = 0; k < m; ++k) {
    std::sort(idx.begin(), idx.end(), [&](int a, int b) { return pop[a].f[k] < pop[b].f[k]; });
    const double lo = pop[idx.front()].f[k], hi = pop[idx.back()].f[k];
    pop[idx.front()].crowding = pop[idx.back()].crowding = std::numeric_limits<double>::infinity();
    if (hi - lo <= 0) continue;
    for (std::size_t i = 1; i + 1 < idx.size(); ++i) {
      pop[idx[i]].crowding += (pop[idx[i + 1]].f[k] - pop[idx[i - 1]].f[k]) / (hi - lo);
    }
  }
}

namespace {

void check(const Problem& p, const Nsga2Params& prm) {
  if (p.variables < 1 || p.objectives < 1 || p.constraints < 0) throw std::invalid_argument("nsga2: empty problem");
  if (static_cast<int>(p.lower.size()) != p.variables || static_cast<int>(p.upper.size()) != p.variables) {
    throw std::invalid_argument("nsga2: bounds must have one entry per variable");
  }
  for (int i = 0; i < p.variables; ++i) {
    if (!(p.lower[i] < p.upper[i])) throw std::invalid_argument("nsga2: variable " + std::to_string(i) + ": lower >= upper");
  }
  if (!p.evaluate) throw std::invalid_argument("nsga2: no evaluation function");
  if (prm.population < 4 || prm.population % 2 != 0) throw std::invalid_argument("nsga2: population must be even and >= 4");
  if (prm.generations < 0) throw std::invalid_argument("nsga2: generations must be >= 0");
  if (static_cast<int>(prm.seeds.size()) > prm.population) throw std::invalid_argument("nsga2: more seeds than the population");
  for (const auto& s : prm.seeds) {
    if (static_cast<int>(s.size()) != p.variables) throw std::invalid_argument("nsga2: a seed must have one value per variable");
  }
}

/// The random operators, all on the calling thread's one generator (the order of the draws is
/// the run's determinism): binary tournaments, SBX crossover, polynomial mutation.
class Variation {
 public:
  Variation(const Problem& p, const Nsga2Params& prm)
      : p_(p),
        prm_(prm),
        nv_(p.variables),
        pm_(prm.mutation_probability >= 0 ? prm.mutation_probability : 1.0 / nv_),
        rng_(prm.seed) {}

  /// n uniform random members, the first ones replaced by the (clamped) seeds.
  std::vector<Individual> initial(int n) {
    std::vector<Individual> pop(static_cast<std::size_t>(n));
    for (Individual& ind : pop) {
      ind.x.resize(static_cast<std::size_t>(nv_));
      for (int i = 0; i < nv_; ++i) ind.x[i] = p_.lower[i] + u01_(rng_) * (p_.upper[i] - p_.lower[i]);
    }
    for (std::size_t k = 0; k < prm_.seeds.size(); ++k) {
      for (int i = 0; i < nv_; ++i) pop[k].x[i] = std::clamp(prm_.seeds[k][i], p_.lower[i], p_.upper[i]);
    }
    return pop;
  }

  /// Appends n children of the first n members (tournament, SBX, mutation), unevaluated.
  void offspring(std::vector<Individual>& pop, int n) {
    pop.reserve(static_cast<std::size_t>(2 * n));
    for (int k = 0; k < n; k += 2) {
      Individual a, b;
      a.x = tournament(pop, n).x;
      b.x = tournament(pop, n).x;
      sbx(a.x, b.x);
      mutate(a.x);
      mutate(b.x);
      pop.push_back(std::move(a));
      pop.push_back(std::move(b));
    }
  }

 private:
  const Individual& tournament(const std::vector<Individual>& pop, int n) {
    const Individual& a = pop[rng_() % static_cast<std::uint64_t>(n)];
    const Individual& b = pop[rng_() % static_cast<std::uint64_t>(n)];
    return crowded_better(a, b) ? a : b;
  }

  void mutate(std::vector<double>& x) {
    for (int i = 0; i < nv_; ++i) {
      if (u01_(rng_) > pm_) continue;
      const double lo = p_.lower[i], hi = p_.upper[i], span = hi - lo;
      const double d1 = (x[i] - lo) / span, d2 = (hi - x[i]) / span, r = u01_(rng_);
      const double e = prm_.mutation_eta + 1.0;
      double dq;
      if (r < 0.5) dq = std::pow(2 * r + (1 - 2 * r) * std::pow(1 - d1, e), 1.0 / e) - 1;
      else dq = 1 - std::pow(2 * (1 - r) + 2 * (r - 0.5) * std::pow(1 - d2, e), 1.0 / e);
      x[i] = std::clamp(x[i] + dq * span, lo, hi);
    }
  }

  void sbx(std::vector<double>& c1, std::vector<double>& c2) {
    if (u01_(rng_) > prm_.crossover_probability) return;
    for (int i = 0; i < nv_; ++i) {
      if (u01_(rng_) > 0.5) continue;
      const double x1 = std::min(c1[i], c2[i]), x2 = std::max(c1[i], c2[i]);
      if (x2 - x1 < 1e-14) continue;
      const double lo = p_.lower[i], hi = p_.upper[i], r = u01_(rng_), e = prm_.crossover_eta + 1.0;
      auto beta_q = [&](double beta) {
        const double alpha = 2.0 - std::pow(beta, -e);
        return r <= 1.0 / alpha ? std::pow(r * alpha, 1.0 / e) : std::pow(1.0 / (2.0 - r * alpha), 1.0 / e);
      };
      const double b1 = 1.0 + 2.0 * (x1 - lo) / (x2 - x1), b2 = 1.0 + 2.0 * (hi - x2) / (x2 - x1);
      double y1 = 0.5 * ((x1 + x2) - beta_q(b1) * (x2 - x1));
      double y2 = 0.5 * ((x1 + x2) + beta_q(b2) * (x2 - x1));
      y1 = std::clamp(y1, lo, hi), y2 = std::clamp(y2, lo, hi);
      if (u01_(rng_) < 0.5) std::swap(y1, y2);
      c1[i] = y1, c2[i] = y2;
    }
  }

  const Problem& p_;
  const Nsga2Params& prm_;
  const int nv_;
  const double pm_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> u01_{0.0, 1.0};
};

/// Environmental selection: the best n of parents and children by front, the last front that
/// does not fit whole by crowding distance.
std::vector<Individual> select_next(std::vector<Individual>& pop, int n, int threads) {
  const auto fronts = non_dominated_sort(pop, threads);
  std::vector<Individual> next;
  next.reserve(static_cast<std::size_t>(n));
  for (const auto& f : fronts) {
    crowding_distance(pop, f);
    if (next.size() + f.size() <= static_cast<std::size_t>(n)) {
      for (int i : f) next.push_back(pop[i]);
      continue;
    }
    std::vector<int> last(f);
    std::sort(last.begin(), last.end(), [&](int a, int b) { return pop[a].crowding > pop[b].crowding; });
    for (std::size_t i = 0; next.size() < static_cast<std::size_t>(n); ++i) next.push_back(pop[last[i]]);
    break;
  }
  return next;
}

}  // namespace

Nsga2Result nsga2(const Problem& p, const Nsga2Params& prm) {
  check(p, prm);
  const int threads = parallel::worker_count(prm.threads);
  const int n = prm.population;
  Variation var(p, prm);
  Nsga2Result res;

  std::vector<Individual> pop = var.initial(n);
  evaluate_all(p, pop, 0, threads);
  res.evaluations += n;
  for (const auto& f : non_dominated_sort(pop)) crowding_distance(pop, f);
  for (int gen = 0; gen < prm.generations; ++gen) {
    var.offspring(pop, n);
    evaluate_all(p, pop, static_cast<std::size_t>(n), threads);
    res.evaluations += n;
    pop = select_next(pop, n, threads);
    if (prm.progress) prm.progress(gen + 1, prm.generations);
  }
  for (const auto& f : non_dominated_sort(pop)) crowding_distance(pop, f);
  for (const Individual& ind : pop) {
    if (ind.rank == 0 && ind.violation == 0.0) res.front.push_back(ind);
  }
  res.population = std::move(pop);
  return res;
}

}  // namespace pcnl::opt
