// NSGA-II (Deb, Pratap, Agarwal, Meyarivan 2002), general enough for the path planner and the
// bending optimiser: real variables in bounds, minimised objectives, inequality constraints
// handled by constraint-domination; SBX crossover, polynomial mutation, binary tournaments on
// the crowded comparison, fast non-dominated sorting, crowding distance. Deterministic for a
// seed: every random draw happens on the calling thread; only the evaluations and the
// pairwise comparisons of the sort run in parallel (src/parallel), and neither result depends
// on the thread count. No clock: a caller that wants the run time measures the call.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace pcnl::opt {

struct Problem {
  int variables = 0, objectives = 0, constraints = 0;
  std::vector<double> lower, upper;
  /// Writes the objectives (minimised) and the constraint values g (≤ 0 is satisfied). Must be
  /// thread-safe: it is called from several threads at once.
  std::function<void(const double* x, double* f, double* g)> evaluate;
};

struct Nsga2Params {
  int population = 100;  ///< even
  int generations = 250;
  double crossover_probability = 0.9;
  double crossover_eta = 15.0;         ///< SBX distribution index
  double mutation_probability = -1.0;  ///< per variable; < 0 means 1 / variables
  double mutation_eta = 20.0;
  std::uint64_t seed = 1;
  int threads = 0;                                       ///< 0: every core
  std::function<void(int generation, int of)> progress;  ///< after each generation
  /// Known good points to start from (each clamped to the bounds), replacing the first random
  /// members of the initial population; at most `population`.
  std::vector<std::vector<double>> seeds;
};

struct Individual {
  std::vector<double> x, f;
  double violation = 0.0;  ///< Σ max(0, g): 0 is feasible
  int rank = 0;
  double crowding = 0.0;
};

struct Nsga2Result {
  std::vector<Individual> population;  ///< the last population
  std::vector<Individual> front;       ///< its feasible first front
  long evaluations = 0;
};

/// Throws std::invalid_argument for an inconsistent problem or parameters.
Nsga2Result nsga2(const Problem& p, const Nsga2Params& params);

/// Fast non-dominated sorting with constraint-domination; sets rank (0 = first front) and
/// returns the fronts as index lists. The pairwise comparisons run on `threads` threads (the
/// result does not depend on it). Exposed for tests.
std::vector<std::vector<int>> non_dominated_sort(std::vector<Individual>& pop, int threads = 1);
void crowding_distance(std::vector<Individual>& pop, const std::vector<int>& front);

}  // namespace pcnl::opt
