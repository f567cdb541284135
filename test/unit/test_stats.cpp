// The two-group statistics against closed forms: the incomplete beta's special cases, the
// Student-t tail for 1 and 2 degrees of freedom (Cauchy and its closed form), Welch's t worked by
// hand, and the Mann–Whitney U null distribution counted by hand for small groups.
#include <cmath>

#include <gtest/gtest.h>

#include "src/assess/stats.hpp"

namespace pcnl::assess {
namespace {

TEST(Stats, SummaryIsTheMeanAndTheSampleSd) {
  const Summary s = summarize({2, 4, 4, 4, 5, 5, 7, 9});
  EXPECT_EQ(s.n, 8);
  EXPECT_DOUBLE_EQ(s.mean, 5.0);
  EXPECT_NEAR(s.sd, std::sqrt(32.0 / 7.0), 1e-12);
  EXPECT_EQ(summarize({}).n, 0);
  EXPECT_EQ(summarize({3}).sd, 0.0);
}

TEST(Stats, IncompleteBetaMatchesItsClosedForms) {
  for (double x : {0.01, 0.2, 0.5, 0.77, 0.99}) {
    EXPECT_NEAR(incomplete_beta(2.5, 1.0, x), std::pow(x, 2.5), 1e-12) << x;                      // I_x(a, 1) = x^a
    EXPECT_NEAR(incomplete_beta(1.0, 3.5, x), 1.0 - std::pow(1 - x, 3.5), 1e-12) << x;            // I_x(1, b)
    EXPECT_NEAR(incomplete_beta(0.5, 0.5, x), 2.0 / M_PI * std::asin(std::sqrt(x)), 1e-10) << x;  // arcsine law
    EXPECT_NEAR(incomplete_beta(3.2, 4.7, x), 1.0 - incomplete_beta(4.7, 3.2, 1 - x), 1e-12) << x;
  }
  EXPECT_TRUE(std::isnan(incomplete_beta(-1, 1, 0.5)));
  EXPECT_TRUE(std::isnan(incomplete_beta(1, 1, 1.5)));
}

TEST(Stats, StudentTailMatchesOneAndTwoDegreesOfFreedom) {
  for (double t : {0.0, 0.3, 1.0, 2.5, 12.0}) {
    EXPECT_NEAR(student_t_two_sided(t, 1), 1.0 - 2.0 / M_PI * std::atan(t), 1e-10) << t;
    EXPECT_NEAR(student_t_two_sided(-t, 2), 1.0 - t / std::sqrt(2.0 + t * t), 1e-10) << t;
  }
  // Large df: the normal tail, P(|Z| ≥ 1.96) = 0.05.
  EXPECT_NEAR(student_t_two_sided(1.959964, 1e7), 0.05, 1e-5);
}

TEST(Stats, WelchTMatchesTheHandComputation) {
  // a: mean 3, var 2.5; b: mean 6, var 10; se² = 2.5/5 + 10/5 = 2.5.
  const WelchResult w = welch_t({1, 2, 3, 4, 5}, {2, 4, 6, 8, 10});
  ASSERT_TRUE(w.valid);
  EXPECT_NEAR(w.t, -3.0 / std::sqrt(2.5), 1e-12);
  EXPECT_NEAR(w.df, 2.5 * 2.5 / (0.25 / 4 + 4.0 / 4), 1e-12);
  EXPECT_NEAR(w.p, student_t_two_sided(w.t, w.df), 1e-15);
  EXPECT_GT(w.p, 0.05);
  EXPECT_LT(w.p, 0.2);
  // Pooled SD sqrt((4·2.5 + 4·10)/8) = 2.5, d = −1.2, J = 1 − 3/31.
  EXPECT_NEAR(w.hedges_g, -1.2 * (1 - 3.0 / 31), 1e-12);
  EXPECT_FALSE(welch_t({1}, {2, 3}).valid);
  EXPECT_FALSE(welch_t({1, 1}, {2, 2}).valid);
}

TEST(Stats, MannWhitneyCountsTheNullDistribution) {
  // 3 vs 3 fully separated: U = 9, P(U = 9) = 1/C(6,3) = 1/20, two-sided 0.1.
  const MannWhitneyResult s = mann_whitney({4, 5, 6}, {1, 2, 3});
  ASSERT_TRUE(s.valid);
  EXPECT_TRUE(s.exact);
  EXPECT_DOUBLE_EQ(s.u, 9.0);
  EXPECT_NEAR(s.p, 0.1, 1e-12);
  EXPECT_DOUBLE_EQ(s.rank_biserial, 1.0);
  // 4 vs 4, U = 0: 2/C(8,4) = 2/70.
  EXPECT_NEAR(mann_whitney({1, 2, 3, 4}, {5, 6, 7, 8}).p, 2.0 / 70, 1e-12);
  // 2 vs 1, U = 1: each of U = 0, 1, 2 has probability 1/3, so p = 1.
  EXPECT_NEAR(mann_whitney({1, 3}, {2}).p, 1.0, 1e-12);
  // A tie: the normal approximation, and U counts the tie as ½.
  const MannWhitneyResult t = mann_whitney({1, 2, 5}, {2, 3, 4});
  EXPECT_FALSE(t.exact);
  EXPECT_DOUBLE_EQ(t.u, 3.5);  // 5 beats 2, 3, 4; 2 ties 2
  EXPECT_GT(t.p, 0.3);
  EXPECT_FALSE(mann_whitney({}, {1}).valid);
}

TEST(Stats, MannWhitneyExactAndNormalAgreeForLargerGroups) {
  std::vector<double> a, b;
  for (int i = 0; i < 12; ++i) a.push_back(i * 1.0 + 0.25 * (i % 3)), b.push_back(i * 1.0 + 3.3);
  const MannWhitneyResult exact = mann_whitney(a, b);
  ASSERT_TRUE(exact.exact);
  // The same data with a shared tie forces the normal path; its p is close to the exact one.
  b.back() = a.back();
  const MannWhitneyResult approx = mann_whitney(a, b);
  ASSERT_FALSE(approx.exact);
  EXPECT_NEAR(approx.p, exact.p, 0.03);
}

}  // namespace
}  // namespace pcnl::assess
