// NSGA-II on the standard problems, the hypervolume against closed forms, the sort and the
// crowding distance on hand-made populations, constraint-domination, and determinism.
#include <cmath>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>

#include "src/opt/hypervolume.hpp"
#include "src/opt/nsga2.hpp"
#include "src/opt/test_problems.hpp"

namespace pcnl::opt {
namespace {

std::vector<std::vector<double>> objectives(const Nsga2Result& r) {
  std::vector<std::vector<double>> f;
  for (const Individual& i : r.front) f.push_back(i.f);
  return f;
}

TEST(Hypervolume, MatchesClosedForms) {
  EXPECT_DOUBLE_EQ(hypervolume({{0.5, 0.5}}, {1, 1}), 0.25);
  EXPECT_DOUBLE_EQ(hypervolume({{0.0, 0.5}, {0.5, 0.0}}, {1, 1}), 0.75);
  EXPECT_DOUBLE_EQ(hypervolume({{0.0, 0.5}, {0.5, 0.0}, {0.6, 0.6}}, {1, 1}), 0.75) << "dominated points add nothing";
  EXPECT_DOUBLE_EQ(hypervolume({{1.5, 0.0}}, {1, 1}), 0.0) << "outside the reference";
  EXPECT_DOUBLE_EQ(hypervolume({{0.5, 0.5, 0.5}}, {1, 1, 1}), 0.125);
  EXPECT_NEAR(hypervolume({{0, 0, 0.5}, {0, 0.5, 0}, {0.5, 0, 0}}, {1, 1, 1}), 1 - 0.125, 1e-12);
  // 1000 points on the ZDT1 front: close to its 2/3
  std::vector<std::vector<double>> f;
  for (int k = 0; k <= 1000; ++k) f.push_back({k / 1000.0, 1 - std::sqrt(k / 1000.0)});
  EXPECT_NEAR(hypervolume(f, {1, 1}), 2.0 / 3.0, 1e-3);
}

TEST(Nsga2, SortsFrontsAndCrowdsThemWithConstraintDomination) {
  std::vector<Individual> pop(5);
  pop[0].f = {0, 1};
  pop[1].f = {1, 0};
  pop[2].f = {0.5, 0.5};
  pop[3].f = {1, 1};
  pop[4].f = {-1, -1}, pop[4].violation = 0.5;  // best objectives but infeasible
  const auto fronts = non_dominated_sort(pop);
  EXPECT_EQ(fronts[0], (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(pop[3].rank, 1);
  EXPECT_EQ(pop[4].rank, 2) << "infeasible points come after every feasible one";
  crowding_distance(pop, fronts[0]);
  EXPECT_TRUE(std::isinf(pop[0].crowding) && std::isinf(pop[1].crowding));
  EXPECT_DOUBLE_EQ(pop[2].crowding, 2.0);
}

TEST(Nsga2, TheSortIsTheSameOnAnyNumberOfThreads) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Individual> pop(400);
  for (std::size_t i = 0; i < pop.size(); ++i) {
    pop[i].f = {u(rng), u(rng), std::floor(4 * u(rng)) / 4, u(rng)};  // ties in one objective
    pop[i].violation = i % 7 == 0 ? std::floor(3 * u(rng)) : 0.0;
  }
  std::vector<Individual> a = pop, b = pop;
  const auto fa = non_dominated_sort(a, 1), fb = non_dominated_sort(b, 3);
  ASSERT_GT(fa.size(), 3u);
  EXPECT_EQ(fa, fb);
  for (std::size_t i = 0; i < pop.size(); ++i) EXPECT_EQ(a[i].rank, b[i].rank);
}

TEST(Nsga2, Zdt1ReachesTheBestHypervolumeOf100PointsWithin1Percent) {
  Nsga2Params prm;
  prm.population = 100;
  prm.generations = 250;
  prm.seed = 7;
  const Nsga2Result r = nsga2(test_problem("zdt1"), prm);
  const double hv = hypervolume(objectives(r), {1, 1});
  EXPECT_GE(hv, 0.6614 * 0.99) << "hypervolume " << hv;
  EXPECT_EQ(r.front.size(), 100u);
  EXPECT_EQ(r.evaluations, 100L * 251);
  RecordProperty("hypervolume", std::to_string(hv));
}

TEST(Nsga2, SolvesTheOtherStandardProblems) {
  struct Case {
    const char* name;
    int generations;
    double min_hv;
  };
  // Minimums under the true fronts' hypervolumes: ZDT2 1/3, ZDT3 about 1.04 (its front reaches
  // f2 < 0), ZDT4 2/3 (once its many local fronts are escaped), ZDT6 (1 − 0.2808³)/3 = 0.326,
  // DTLZ2 1 − π/6 = 0.476 for the continuous front (100 points reach less).
  const Case cases[] = {{"zdt2", 250, 0.32}, {"zdt3", 250, 1.00}, {"zdt4", 250, 0.60}, {"zdt6", 250, 0.30}, {"dtlz2", 250, 0.36}};
  for (const Case& c : cases) {
    Nsga2Params prm;
    prm.generations = c.generations;
    prm.seed = 3;
    const Nsga2Result r = nsga2(test_problem(c.name), prm);
    const double hv = hypervolume(objectives(r), reference_point(c.name));
    EXPECT_GE(hv, c.min_hv) << c.name << ": hypervolume " << hv;
    RecordProperty(c.name, std::to_string(hv));
  }
}

TEST(Nsga2, IsDeterministicForASeedWhateverTheThreads) {
  Nsga2Params a;
  a.generations = 30;
  a.threads = 1;
  Nsga2Params b = a;
  b.threads = 2;
  const Nsga2Result ra = nsga2(test_problem("zdt2"), a), rb = nsga2(test_problem("zdt2"), b);
  ASSERT_EQ(ra.population.size(), rb.population.size());
  for (std::size_t i = 0; i < ra.population.size(); ++i) EXPECT_EQ(ra.population[i].x, rb.population[i].x);
}

TEST(Nsga2, GivenAnEvaluationThatThrowsOnAWorkerWhenRunThenTheCallerGetsTheException) {
  // The evaluations run on worker threads (src/parallel): a failure there must reach the
  // caller rather than end the process.
  Problem p = test_problem("zdt1");
  const auto inner = p.evaluate;
  p.evaluate = [inner](const double* x, double* f, double* g) {
    if (x[0] > 0.9) throw std::runtime_error("evaluation failed");
    inner(x, f, g);
  };
  Nsga2Params prm;
  prm.population = 200, prm.generations = 5, prm.threads = 2;
  EXPECT_THROW(nsga2(p, prm), std::runtime_error);
}

TEST(Nsga2, RespectsConstraintsAndRefusesBadInput) {
  // min (x, y) subject to x + y >= 1: the front is the segment x + y = 1.
  Problem p;
  p.variables = 2, p.objectives = 2, p.constraints = 1;
  p.lower = {0, 0}, p.upper = {1, 1};
  p.evaluate = [](const double* x, double* f, double* g) {
    f[0] = x[0], f[1] = x[1];
    g[0] = 1 - x[0] - x[1];
  };
  Nsga2Params prm;
  prm.generations = 100;
  const Nsga2Result r = nsga2(p, prm);
  ASSERT_FALSE(r.front.empty());
  for (const Individual& i : r.front) EXPECT_NEAR(i.x[0] + i.x[1], 1.0, 0.02);
  Problem bad = p;
  bad.lower = {0};
  EXPECT_THROW(nsga2(bad, prm), std::invalid_argument);
  prm.population = 7;
  EXPECT_THROW(nsga2(p, prm), std::invalid_argument);
  EXPECT_THROW(test_problem("zdt5"), std::invalid_argument);
}

}  // namespace
}  // namespace pcnl::opt
