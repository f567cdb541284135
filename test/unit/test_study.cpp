// The simulated training study of pcnl-assess (tools/pcnl-assess/teleop_sim.hpp, study.hpp):
// a steady expert follows the planned path, trials and studies repeat exactly for a seed on
// any thread count, the guidance force keeps a novice nearer the planned path, and the learning
// rules do what study.hpp says.
//
// The study's two sources are linked into this suite (the Makefile's TEST_OBJS_unit); they
// depend on the library and hal/ headers, nothing of the CLI.
#include "tools/pcnl-assess/study.hpp"
#include "tools/pcnl-assess/teleop_sim.hpp"

#include <gtest/gtest.h>

#include "src/assess/stats.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::assess::study {
namespace {

using pcnl::testing::repo_path;

/// The phantom's world, built once (plan, three demonstrations, field: a few seconds).
const World& world() {
  static const World w([] {
    WorldOptions o;
    o.scenario_file = repo_path(o.scenario_file);
    o.robot_file = repo_path(o.robot_file);
    o.field_file = repo_path(o.field_file);
    return o;
  }());
  return w;
}

void expect_same(const TrialMetrics& a, const TrialMetrics& b) {
  EXPECT_EQ(a.samples, b.samples);
  EXPECT_EQ(a.path_deviation.mean, b.path_deviation.mean);
  EXPECT_EQ(a.rcm_deviation.rms, b.rcm_deviation.rms);
  EXPECT_EQ(a.target_error, b.target_error);
  EXPECT_EQ(a.completion_time, b.completion_time);
  EXPECT_EQ(a.log_dimensionless_jerk, b.log_dimensionless_jerk);
  EXPECT_EQ(a.mean_force, b.mean_force);
}

StudyOptions small_study(std::uint64_t seed = 1, int threads = 0) {
  StudyOptions o;
  o.novices = 4;
  o.trials = 2;
  o.seed = seed;
  o.threads = threads;
  return o;
}

TEST(StudyTrial, AnExpertWithoutTremorNoiseOrDriftFollowsThePlannedPath) {
  // GIVEN the expert with a perfectly steady hand
  Operator e = expert_operator();
  e.hand.tremor = e.hand.noise = e.hand.drift = 0.0;
  // WHEN it teleoperates the tip along the plan, unguided
  const TrialOutcome t = run_trial(world(), e, false, 1);
  // THEN it stays on the planned path, reaches the stone, and the shaft stays at the entry point
  EXPECT_LT(t.metrics.path_deviation.mean, 0.05e-3);
  EXPECT_LT(t.metrics.path_deviation.max, 0.2e-3);
  EXPECT_TRUE(t.metrics.goal_reached);
  EXPECT_LT(t.metrics.target_error, world().assess_options().goal_radius);
  EXPECT_LT(t.metrics.rcm_deviation.rms, 5e-6);
  EXPECT_EQ(t.ik_unusable, 0);
  EXPECT_EQ(t.metrics.mean_force, 0.0);
}

TEST(StudyTrial, IsDeterministicForASeed) {
  const Operator n = draw_novice(world(), 1, 0);
  const TrialOutcome a = run_trial(world(), n, true, 42), b = run_trial(world(), n, true, 42);
  expect_same(a.metrics, b.metrics);
  EXPECT_EQ(a.executed.a[0], b.executed.a[0]);
  const TrialOutcome c = run_trial(world(), n, true, 43);
  EXPECT_NE(a.metrics.path_deviation.mean, c.metrics.path_deviation.mean);
}

TEST(StudyTrial, TheGuidanceForceKeepsTheSameNoviceNearerThePlannedPath) {
  double guided = 0, unguided = 0;
  for (int id = 0; id < 6; ++id) {
    // GIVEN one novice and one seed, WHEN it does the trial with and without the field
    const Operator n = draw_novice(world(), 3, id);
    const TrialOutcome g = run_trial(world(), n, true, 100 + id), u = run_trial(world(), n, false, 100 + id);
    guided += g.metrics.path_deviation.mean;
    unguided += u.metrics.path_deviation.mean;
    EXPECT_GT(g.metrics.mean_force, 0.1) << id;
    EXPECT_EQ(u.metrics.mean_force, 0.0) << id;
    // THEN the force it felt across the path pointed back at the path (F ≈ −stiffness·offset)
    EXPECT_LT(g.felt.a[0].dot(g.executed.a[0]), 0.0) << id;
  }
  // AND on average the guided runs deviate less
  EXPECT_LT(guided, unguided);
}

TEST(StudyProtocol, GuidedTraineesDeviateLessThanUnguidedInEachTrainingTrial) {
  const StudyResult r = run_study(world(), small_study());
  ASSERT_EQ(r.participants.size(), 4u);
  int guided = 0;
  for (const Participant& p : r.participants) {
    ASSERT_EQ(p.trials.size(), 3u);
    guided += p.group == Group::guided;
    EXPECT_EQ(p.trials.back().metrics.mean_force, 0.0) << "the retention trial is unguided";
    for (int k = 0; k < 2; ++k) EXPECT_EQ(p.trials[static_cast<std::size_t>(k)].guided, p.group == Group::guided);
  }
  EXPECT_EQ(guided, 2);
  const Column& dev = columns()[1];
  ASSERT_STREQ(dev.key, "path_dev_mean_m");
  for (int k = 0; k < 2; ++k) {
    EXPECT_LT(summarize(values(r, Group::guided, k, dev)).mean, summarize(values(r, Group::unguided, k, dev)).mean) << k;
  }
}

TEST(StudyProtocol, RepeatsExactlyForASeedOnAnyThreadCount) {
  const StudyResult one = run_study(world(), small_study(5, 1)), two = run_study(world(), small_study(5, 2));
  for (std::size_t i = 0; i < one.participants.size(); ++i) {
    EXPECT_EQ(one.participants[i].group, two.participants[i].group);
    for (std::size_t k = 0; k < one.participants[i].trials.size(); ++k) {
      expect_same(one.participants[i].trials[k].metrics, two.participants[i].trials[k].metrics);
    }
  }
  const StudyResult other = run_study(world(), small_study(6, 2));
  EXPECT_NE(one.participants[0].trials[0].metrics.path_deviation.mean,
            other.participants[0].trials[0].metrics.path_deviation.mean);
}

TEST(StudyProtocol, PracticeMovesTheMotorSkillTowardTheExpertAndLeavesTheMentalPathAlone) {
  Operator n = draw_novice(world(), 1, 2);
  const PathOffset before = n.knowledge;
  const TrialOutcome t = run_trial(world(), n, true, 7);
  LearningRates only_motor;
  only_motor.kr = only_motor.haptic = only_motor.use = 0.0;
  only_motor.motor = 1.0;
  learn(n, t, only_motor, 1);
  const Operator x = expert_operator();
  EXPECT_DOUBLE_EQ(n.hand.bandwidth, x.hand.bandwidth);
  EXPECT_DOUBLE_EQ(n.hand.drift, x.hand.drift);
  EXPECT_DOUBLE_EQ(n.movement_time, x.movement_time);
  for (std::size_t j = 0; j < kModes; ++j) EXPECT_EQ(n.knowledge.a[j], before.a[j]);
}

TEST(StudyProtocol, UseDependentLearningMovesTheMentalPathToTheExecutedOne) {
  Operator n = draw_novice(world(), 1, 3);
  const TrialOutcome t = run_trial(world(), n, false, 8);
  LearningRates only_use;
  only_use.kr = only_use.haptic = only_use.motor = 0.0;
  only_use.use = 1.0;
  learn(n, t, only_use, 1);
  for (std::size_t j = 0; j < kModes; ++j) EXPECT_LT((n.knowledge.a[j] - t.executed.a[j]).norm(), 1e-15);
}

TEST(StudyProtocol, RefusesOptionsOutsideTheirRanges) {
  StudyOptions o = small_study();
  o.novices = 3;
  EXPECT_THROW(run_study(world(), o), std::invalid_argument);
  o = small_study();
  o.trials = 0;
  EXPECT_THROW(run_study(world(), o), std::invalid_argument);
  o = small_study();
  o.rates.kr = 1.5;
  EXPECT_THROW(run_study(world(), o), std::invalid_argument);
}

}  // namespace
}  // namespace pcnl::assess::study
