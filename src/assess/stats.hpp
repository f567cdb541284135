// Small-sample statistics for comparing two groups of trials (specs/skill-metrics.md: a study
// compares conditions with effect sizes): mean and sample SD, Welch's unequal-variance t test
// with Hedges' g, and the Mann–Whitney U test (exact null distribution without ties, normal
// approximation with tie and continuity correction otherwise) with the rank-biserial
// correlation. Pure functions; the only special function is the regularised incomplete beta
// (Lentz's continued fraction), which gives the Student-t tail.
#pragma once

#include <vector>

namespace pcnl::assess {

struct Summary {
  int n = 0;
  double mean = 0.0;
  double sd = 0.0;  ///< sample standard deviation (n − 1); 0 for n < 2
};

Summary summarize(const std::vector<double>& v);

struct WelchResult {
  bool valid = false;     ///< false: a group has fewer than 2 values, or both variances are 0
  double t = 0.0;         ///< (mean_a − mean_b) / sqrt(var_a/n_a + var_b/n_b)
  double df = 0.0;        ///< Welch–Satterthwaite degrees of freedom
  double p = 1.0;         ///< two-sided
  double hedges_g = 0.0;  ///< (mean_a − mean_b) / pooled SD, small-sample corrected
};

WelchResult welch_t(const std::vector<double>& a, const std::vector<double>& b);

struct MannWhitneyResult {
  bool valid = false;          ///< false: a group is empty
  double u = 0.0;              ///< U of group a: pairs (x in a, y in b) with x > y, ties count ½
  double p = 1.0;              ///< two-sided
  bool exact = false;          ///< p from the exact null distribution (no ties, n_a·n_b ≤ 10⁴)
  double rank_biserial = 0.0;  ///< 2U/(n_a·n_b) − 1: +1 when every a exceeds every b
};

MannWhitneyResult mann_whitney(const std::vector<double>& a, const std::vector<double>& b);

/// I_x(a, b), a, b > 0, x in [0, 1]; NaN for arguments outside.
double incomplete_beta(double a, double b, double x);
/// P(|T| ≥ |t|) for Student's t with df > 0 degrees of freedom.
double student_t_two_sided(double t, double df);

}  // namespace pcnl::assess
