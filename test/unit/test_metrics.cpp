// Skill metrics against trials whose values are known in closed form: a minimum-jerk reach
// (dimensionless jerk 720), constant offsets, a constant force, counted trips and limits.
#include <cmath>

#include <gtest/gtest.h>

#include "src/assess/metrics.hpp"

namespace pcnl::assess {
namespace {

/// A minimum-jerk reach of L along x in T seconds at 1 kHz, then `hold` s still; the tip runs
/// `offset` beside the reference line (along y), the shaft `rcm` off the entry.
std::vector<telemetry::TickRecord> reach(double L, double T, double hold, double offset, double rcm) {
  std::vector<telemetry::TickRecord> v;
  const int n = static_cast<int>(std::lround((T + hold) * 1000));
  for (int i = 0; i <= n; ++i) {
    const double t = i * 1e-3, s = std::min(t / T, 1.0);
    const double x = L * (10 * s * s * s - 15 * s * s * s * s + 6 * s * s * s * s * s);
    telemetry::TickRecord r;
    r.t_ns = static_cast<std::int64_t>(i) * 1'000'000;
    r.tip = {0.2 + x, offset, 0.1};
    r.device = {x, 0, 0};
    r.force = {1.5, 0, 0};
    r.rcm_deviation = rcm;
    r.flags = telemetry::kInside;
    v.push_back(r);
  }
  return v;
}

TEST(SkillMetrics, AMinimumJerkReachScoresItsClosedForms) {
  const double L = 0.05, T = 2.0;
  const auto rec = reach(L, T, 0.5, 0.001, 0.0004);
  const std::vector<Vec3> ref = {Vec3(0.2, 0, 0.1), Vec3(0.2 + L, 0, 0.1)};
  const Vec3 goal(0.2 + L, 0.001, 0.1);
  const TrialMetrics m = evaluate_trial(rec, ref, goal);
  EXPECT_EQ(m.samples, static_cast<int>(rec.size()));
  EXPECT_NEAR(m.path_deviation.mean, 0.001, 1e-12);
  EXPECT_NEAR(m.path_deviation.max, 0.001, 1e-12);
  EXPECT_NEAR(m.rcm_deviation.rms, 0.0004, 1e-12);
  EXPECT_NEAR(m.path_length, L, 1e-9);
  EXPECT_NEAR(m.economy, 1.0, 1e-7);
  EXPECT_NEAR(m.target_error, 0.0, 1e-12);
  EXPECT_TRUE(m.goal_reached);
  // The clock runs from the first millimetre of motion to 2 mm from the goal.
  std::size_t first = 0, last = 0;
  while (rec[first].tip[0] - 0.2 <= 0.001) ++first;
  while (0.2 + L - rec[last].tip[0] > 0.002) ++last;
  EXPECT_NEAR(m.completion_time, static_cast<double>(last - first) * 1e-3, 1e-9);
  EXPECT_NEAR(m.mean_force, 1.5, 1e-12);
  EXPECT_NEAR(m.field_work, 1.5 * L, 1e-9) << "∫F·dx with F along the motion";
  // Minimum jerk: (T⁵/L²)∫|x'''|² dt = 720 over the whole movement (onset at any motion).
  AssessOptions whole;
  whole.onset_fraction = 0.0;
  EXPECT_NEAR(std::exp(evaluate_trial(rec, ref, goal, whole).log_dimensionless_jerk), 720.0, 0.01 * 720.0);
  // The usual 1 % onset and offset trim the jerk-heavy ends: lower, but the same order.
  EXPECT_GT(std::exp(m.log_dimensionless_jerk), 300.0);
  EXPECT_LT(std::exp(m.log_dimensionless_jerk), 720.0);
  EXPECT_EQ(m.interlock_trips, 0);
}

TEST(SkillMetrics, ATremorIsLessSmoothTripsAndLimitsAreCounted) {
  auto rec = reach(0.05, 2.0, 0.0, 0.0, 0.0);
  const std::vector<Vec3> ref = {Vec3(0.2, 0, 0.1), Vec3(0.25, 0, 0.1)};
  const double smooth = evaluate_trial(rec, ref, Vec3(0.25, 0, 0.1)).log_dimensionless_jerk;
  for (std::size_t i = 0; i < rec.size(); ++i)
    rec[i].tip[1] += 0.0003 * std::sin(2 * M_PI * 8 * static_cast<double>(i) * 1e-3);  // 8 Hz tremor
  rec[500].interlocks = 0x4, rec[501].interlocks = 0x4, rec[900].interlocks = 0x6;
  for (std::size_t i = 1000; i < 1200; ++i) rec[i].q_measured[2] = 1.19;
  AssessOptions o;
  o.upper[2] = 1.2;
  const TrialMetrics m = evaluate_trial(rec, ref, Vec3(0.25, 0, 0.1), o);
  EXPECT_GT(m.log_dimensionless_jerk, smooth + 2.0) << "tremor raises the jerk by orders of magnitude";
  EXPECT_EQ(m.interlock_trips, 2);
  EXPECT_NEAR(m.time_near_limits, 0.2, 0.002);
  EXPECT_GT(m.economy, 1.0);
  EXPECT_EQ(evaluate_trial({}, ref, Vec3::Zero()).samples, 0);
}

}  // namespace
}  // namespace pcnl::assess
