#include "src/opt/nsga2.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <thread>

namespace pcnl::opt {

namespace {

bool crowded_better(const Individual& a, const Individual& b) {
  return a.rank < b.rank || (a.rank == b.rank && a.crowding > b.crowding);
}

void evaluate_all(const Problem& p, std::vector<Individual>& pop, std::size_t from, int threads) {
  const std::size_t n = pop.size() - from;
  auto work = [&](std::size_t begin, std::size_t end) {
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
  };
  const std::size_t t = std::min<std::size_t>(static_cast<std::size_t>(threads), std::max<std::size_t>(1, n));
  if (t <= 1) return work(0, n);
  std::vector<std::thread> pool;
  for (std::size_t k = 0; k < t; ++k) pool.emplace_back(work, n * k / t, n * (k + 1) / t);
  for (auto& th : pool) th.join();
}

}  // namespace

std::vector<std::vector<int>> non_dominated_sort(std::vector<Individual>& pop, int threads) {
  // Each pair is compared once, in one pass over its objectives, on a flat copy of them; the
  // domination relation goes into an n × n byte matrix rather than n growing lists. Rows are
  // shared out among the threads (interleaved, since row i holds n − i − 1 pairs); each thread
  // writes only its rows' pairs (a byte each) and counts into its own array.
  const int n = static_cast<int>(pop.size());
  const std::size_t m = n > 0 ? pop[0].f.size() : 0;
  std::vector<double> F(static_cast<std::size_t>(n) * m);
  for (int i = 0; i < n; ++i) std::copy(pop[i].f.begin(), pop[i].f.end(), F.begin() + static_cast<long>(i * m));
  std::vector<unsigned char> dom(static_cast<std::size_t>(n) * static_cast<std::size_t>(n), 0);
  const int t = std::clamp(n >= 256 ? threads : 1, 1, 64);
  std::vector<std::vector<int>> counts(static_cast<std::size_t>(t), std::vector<int>(static_cast<std::size_t>(n), 0));
  auto rows = [&](int first) {
    std::vector<int>& count = counts[static_cast<std::size_t>(first)];
    for (int i = first; i < n; i += t) {
      const double* fi = &F[static_cast<std::size_t>(i) * m];
      const double vi = pop[i].violation;
      for (int j = i + 1; j < n; ++j) {
        const double vj = pop[j].violation;
        int rel = 0;  // +1: i dominates j, -1: j dominates i
        if (vi < vj) {
          rel = 1;
        } else if (vi > vj) {
          rel = -1;
        } else {
          const double* fj = &F[static_cast<std::size_t>(j) * m];
          bool better = false, worse = false;
          for (std::size_t k = 0; k < m && !(better && worse); ++k) {
            better |= fi[k] < fj[k];
            worse |= fi[k] > fj[k];
          }
          rel = better && !worse ? 1 : worse && !better ? -1 : 0;
        }
        if (rel > 0) dom[static_cast<std::size_t>(i) * n + j] = 1, ++count[j];
        else if (rel < 0) dom[static_cast<std::size_t>(j) * n + i] = 1, ++count[i];
      }
    }
  };
  if (t == 1) {
    rows(0);
  } else {
    std::vector<std::thread> pool;
    for (int k = 0; k < t; ++k) pool.emplace_back(rows, k);
    for (std::thread& th : pool) th.join();
  }
  std::vector<int> count(static_cast<std::size_t>(n), 0);
  for (const std::vector<int>& c : counts) {
    for (int i = 0; i < n; ++i) count[static_cast<std::size_t>(i)] += c[static_cast<std::size_t>(i)];
  }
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

Nsga2Result nsga2(const Problem& p, const Nsga2Params& prm) {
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
  const auto t0 = std::chrono::steady_clock::now();
  const int threads = prm.threads > 0 ? prm.threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int n = prm.population, nv = p.variables;
  const double pm = prm.mutation_probability >= 0 ? prm.mutation_probability : 1.0 / nv;
  std::mt19937_64 rng(prm.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  Nsga2Result res;

  std::vector<Individual> pop(static_cast<std::size_t>(n));
  for (Individual& ind : pop) {
    ind.x.resize(static_cast<std::size_t>(nv));
    for (int i = 0; i < nv; ++i) ind.x[i] = p.lower[i] + u01(rng) * (p.upper[i] - p.lower[i]);
  }
  for (std::size_t k = 0; k < prm.seeds.size(); ++k) {
    for (int i = 0; i < nv; ++i) pop[k].x[i] = std::clamp(prm.seeds[k][i], p.lower[i], p.upper[i]);
  }
  evaluate_all(p, pop, 0, threads);
  res.evaluations += n;
  for (const auto& f : non_dominated_sort(pop)) crowding_distance(pop, f);

  auto tournament = [&]() -> const Individual& {
    const Individual& a = pop[rng() % static_cast<std::uint64_t>(n)];
    const Individual& b = pop[rng() % static_cast<std::uint64_t>(n)];
    return crowded_better(a, b) ? a : b;
  };
  auto mutate = [&](std::vector<double>& x) {
    for (int i = 0; i < nv; ++i) {
      if (u01(rng) > pm) continue;
      const double lo = p.lower[i], hi = p.upper[i], span = hi - lo;
      const double d1 = (x[i] - lo) / span, d2 = (hi - x[i]) / span, r = u01(rng);
      const double e = prm.mutation_eta + 1.0;
      double dq;
      if (r < 0.5) dq = std::pow(2 * r + (1 - 2 * r) * std::pow(1 - d1, e), 1.0 / e) - 1;
      else dq = 1 - std::pow(2 * (1 - r) + 2 * (r - 0.5) * std::pow(1 - d2, e), 1.0 / e);
      x[i] = std::clamp(x[i] + dq * span, lo, hi);
    }
  };
  auto sbx = [&](std::vector<double>& c1, std::vector<double>& c2) {
    if (u01(rng) > prm.crossover_probability) return;
    for (int i = 0; i < nv; ++i) {
      if (u01(rng) > 0.5) continue;
      const double x1 = std::min(c1[i], c2[i]), x2 = std::max(c1[i], c2[i]);
      if (x2 - x1 < 1e-14) continue;
      const double lo = p.lower[i], hi = p.upper[i], r = u01(rng), e = prm.crossover_eta + 1.0;
      auto beta_q = [&](double beta) {
        const double alpha = 2.0 - std::pow(beta, -e);
        return r <= 1.0 / alpha ? std::pow(r * alpha, 1.0 / e) : std::pow(1.0 / (2.0 - r * alpha), 1.0 / e);
      };
      const double b1 = 1.0 + 2.0 * (x1 - lo) / (x2 - x1), b2 = 1.0 + 2.0 * (hi - x2) / (x2 - x1);
      double y1 = 0.5 * ((x1 + x2) - beta_q(b1) * (x2 - x1));
      double y2 = 0.5 * ((x1 + x2) + beta_q(b2) * (x2 - x1));
      y1 = std::clamp(y1, lo, hi), y2 = std::clamp(y2, lo, hi);
      if (u01(rng) < 0.5) std::swap(y1, y2);
      c1[i] = y1, c2[i] = y2;
    }
  };

  for (int gen = 0; gen < prm.generations; ++gen) {
    pop.reserve(static_cast<std::size_t>(2 * n));
    for (int k = 0; k < n; k += 2) {
      Individual a, b;
      a.x = tournament().x;
      b.x = tournament().x;
      sbx(a.x, b.x);
      mutate(a.x);
      mutate(b.x);
      pop.push_back(std::move(a));
      pop.push_back(std::move(b));
    }
    evaluate_all(p, pop, static_cast<std::size_t>(n), threads);
    res.evaluations += n;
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
    pop = std::move(next);
    if (prm.progress) prm.progress(gen + 1, prm.generations);
  }
  for (const auto& f : non_dominated_sort(pop)) crowding_distance(pop, f);
  for (const Individual& ind : pop) {
    if (ind.rank == 0 && ind.violation == 0.0) res.front.push_back(ind);
  }
  res.population = std::move(pop);
  res.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return res;
}

}  // namespace pcnl::opt
