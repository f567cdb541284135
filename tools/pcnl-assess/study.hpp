// The training study of thesis §2.4, simulated (specs/skill-metrics.md): N novices, half
// trained with the guidance field and half without, `trials` training trials each, then one
// retention trial without guidance for everyone; every trial is a teleop_sim trial scored by
// evaluate_trial. Deterministic for a seed, whatever the thread count.
//
// The novices. Each draws, from its own seeded stream, a HandSkill (bandwidth 2–4.5 /s, tremor
// 0.3–0.8 mm at 8–12 Hz, noise 0.15–0.45 mm/√s, drift 0.5–2 mm/s, compliance 3–6 mm/N), a
// visual gain (1–2 /s), a movement time (6–9 s) and a mental path: a blend (weight 0.5–1) of the
// straight line from the start to the stone — what one would do knowing only where the stone is
// — plus a random smooth bow (sine modes, 4, 2, 1 mm per axis). The groups are a seeded, balanced
// random split. The expert is expert_operator() (teleop_sim.hpp).
//
// Learning between trials (none after the retention trial). Two kinds, after Diedrichsen et
// al. (J Neurosci 2010, "Use-dependent and error-based learning of motor behaviors"):
//   motor skill   each of bandwidth, tremor, noise, drift, visual gain and movement time moves a
//                 fraction `motor` of the way to the expert's value: practice, the same rule in
//                 both groups (compliance is the arm's mechanics and stays).
//   path          the mental path o (PathOffset, knowledge error) changes by three terms:
//                   o += use·(e − o)             use-dependent: toward the path the tip took
//                   o −= kr·(e + ν_kr)           error-based, knowledge of results: after each
//                                                trial everyone sees their tip path over the
//                                                planned path (seen with noise ν, 1 mm)
//                   o += haptic·(f + ν_h)        error-based, haptic (guided only): the force felt
//                                                across the path, as an offset f = F⊥/stiffness
//                                                (felt with noise ν, 1 mm)
//                 e = the executed path's offset (TrialOutcome::executed).
// The rules are the same for both groups (f is zero without a force, and nothing else looks at
// the group): the guided condition's effect comes only from the trial's physics — the force moved the hand (e is nearer P, which both helps the use-dependent term and,
// as in the "guidance hypothesis", shrinks the visible error the kr term learns from) and the
// force was felt (f). Whether guided training ends up better at retention therefore depends on
// the rates and on how far the force moves a compliant hand. What the model gives (16 novices):
// during training the guided group always deviates much less (the force holds the hand); at
// retention, with the defaults (kr 0.25, haptic 0.25, use 0.15), the difference is small next to
// the spread between novices and its sign depends on the seed (Hedges' g from −1.2 to +1.0 over
// seeds 1–8, mostly favouring guided); with haptic 0 the guided group retains worse (the guidance
// hypothesis). `--rates` lets anyone check such cases. The rates are our assumptions, not
// measurements: the thesis's numbers are not available.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "tools/pcnl-assess/teleop_sim.hpp"

namespace pcnl::assess::study {

struct LearningRates {
  double kr = 0.25;      ///< knowledge of results: fraction of the seen error corrected per trial
  double haptic = 0.25;  ///< fraction of the felt offset adopted per guided trial
  double use = 0.15;     ///< fraction of the way toward the executed path per trial
  double motor = 0.15;   ///< fraction of the way to the expert's motor skill per trial
};

struct StudyOptions {
  int novices = 16;  ///< even, ≥ 2: half guided, half unguided
  int trials = 5;    ///< training trials, then one retention trial
  std::uint64_t seed = 1;
  LearningRates rates;
  int threads = 0;  ///< participants simulated in parallel (0: every core)
};

enum class Group { guided, unguided };
const char* name(Group g);

struct Participant {
  int id = 0;
  Group group = Group::unguided;
  Operator initial;                  ///< as drawn, before training
  std::vector<TrialOutcome> trials;  ///< trials + 1: the training trials, then retention
};

struct StudyResult {
  StudyOptions options;
  std::vector<Participant> participants;
  double seconds = 0.0;  ///< wall time of the trials (not the world)
};

/// Novice `id`'s draw (before training); `w` gives the straight line's offset from the plan.
Operator draw_novice(const World& w, std::uint64_t seed, int id);

/// The learning after one training trial (rules above); `seed` drives the perception noise.
void learn(Operator& op, const TrialOutcome& trial, const LearningRates& rates, std::uint64_t seed);

/// Throws std::invalid_argument for options outside their ranges. `progress(done, total)` is
/// called after each trial, one call at a time.
StudyResult run_study(const World& w, const StudyOptions& o, const std::function<void(int, int)>& progress = {});

/// A column of the study's table. Values are SI (the JSON and the plot data); the table shows
/// them times `scale` in the unit its label names (mm, µm).
struct Column {
  const char* key;                     ///< JSON key naming the SI unit, e.g. "path_dev_mean_m"
  const char* label;                   ///< table header, e.g. "path dev mm"
  int precision;                       ///< decimals in the table
  double scale;                        ///< SI to the label's unit (1e3 for mm)
  double (*get)(const TrialMetrics&);  ///< SI
};
const std::vector<Column>& columns();

/// The column's values for one group in trial `index` (0-based; `trials` is retention).
std::vector<double> values(const StudyResult& r, Group g, int index, const Column& c);

}  // namespace pcnl::assess::study
