// pcnl-assess: the skill metrics of specs/skill-metrics.md for one run's telemetry log, against
// the planned path the run followed; and the simulated training study of thesis §2.4
// (study_cmd.hpp).
#include <cstdio>
#include <string>

#include "src/assess/metrics.hpp"
#include "src/config/robot_config.hpp"
#include "src/plan/planner.hpp"
#include "src/telemetry/record.hpp"
#include "tools/common/cli.hpp"
#include "tools/pcnl-assess/study_cmd.hpp"

namespace {

using namespace pcnl;

const char* kUsage = R"(pcnl-assess — skill metrics of a run, and a simulated training study

usage:
  pcnl-assess trial LOG --path PATH.toml --scenario SCENARIO.toml [--robot FILE] [--json]
  pcnl-assess study [--novices 16] [--trials 5] [--seed 1] [--out DIR] [--rates KR,HAPTIC,USE,MOTOR]
                    [--threads N] [--scenario FILE] [--robot FILE] [--field-config FILE]
                    [--no-plot] [--json]

trial: the reference is the planned path (the path file the run followed, checked against its
  scenario's hash); the goal is its target. Metrics: RCM deviation (mean, RMS, max), path
  deviation, target error, completion time, path length and economy, smoothness (log
  dimensionless jerk), guidance force and the field's work, interlock trips, time within 5° of
  a joint limit (limits from the robot config). The text is in mm, s, N and mJ; --json is SI,
  each key naming its unit (rcm_mean_m, path_dev_max_m, target_error_m, completion_s,
  path_length_m, mean_force_n, field_work_j, near_limits_s, ...).

study: the thesis's training protocol, simulated at 1 kHz. The scenario's path (first entry to
  first target, NSGA-II with its [planner] settings, the knee) is planned once; an expert
  operator demonstrates it 3 times through the RCM-constrained teleoperation; the guidance field
  is built from the demonstrations (--field-config). Then N novices (even; seeded draws of hand
  skill and a mental path), half guided and half unguided, each do T training trials — the
  guided ones with the field's force on their hand — and one retention trial without guidance.
  Between trials they learn: motor skill by practice, the path from what their tip did, from
  seeing it over the planned path afterwards, and (guided) from the force they felt; the rates
  are --rates (default 0.25,0.25,0.15,0.15; tools/pcnl-assess/study.hpp explains the model).
  Prints mean ± sd per group and trial of completion time, mean path deviation, RMS RCM
  deviation, target error, log dimensionless jerk and mean guidance force, then Welch's t
  (Hedges' g) and Mann-Whitney U (rank-biserial r) between the groups for the last training
  trial and the retention trial. Writes DIR/learning_curves.png, DIR/retention.png and
  DIR/example_paths.png (default DIR out/assess; needs python3 with matplotlib, else a note).
  Deterministic for a seed, on any thread count. Progress goes to stderr. The table is in s,
  mm, µm and N; --json is SI, each key naming its unit (path_length_m, world_s, per cell
  path_dev_mean_m_mean, rcm_rms_m_sd, target_error_m_mean, completion_s_mean, ...).

The robot config (--robot) defaults to meca500.toml, study's --scenario to
scenarios/phantom.toml and --field-config to field.toml, each by the search order below.

exit status: 0 ok, 1 the log ends torn or corrupt (scored up to there) or a plot failed,
2 bad usage or files.

examples:
  pcnl-assess trial out/run.log --path out/plan-phantom/path.toml --scenario config/scenarios/phantom.toml
  pcnl-assess study
  pcnl-assess study --novices 8 --trials 3 --seed 7 --out /tmp/study
  pcnl-assess study --rates 0.25,0,0.15,0.15 --no-plot --json
)";

int trial(const std::string& log, const cli::Args& a) {
  const auto pf = a.value("path"), sf = a.value("scenario");
  if (!pf || !sf) throw cli::UsageError("trial: --path PATH.toml and --scenario SCENARIO.toml are required");
  const plan::Scenario s = plan::load_scenario(*sf);
  const plan::PlannedPath p = plan::load_path_file(*pf, s);
  const telemetry::LogContents c = telemetry::read_log(log);
  const config::RobotConfig rc = config::load_robot_config(cli::config_file("pcnl-assess", a, "robot", "meca500.toml"));
  assess::AssessOptions o;
  const kin::JointLimits& lim = *rc.find_limits("default");
  o.lower = lim.lower, o.upper = lim.upper;
  const std::vector<kin::Vec3> ref = plan::sample_path(p.control, 200);
  const assess::TrialMetrics m = assess::evaluate_trial(c.records, ref, p.control.back(), o);
  if (a.flag("json")) {
    // SI throughout, the unit in each key (issue 17 point 7); the text below is for people.
    cli::JsonObject j;
    j.field("log", log).field("samples", m.samples).field("rcm_mean_m", m.rcm_deviation.mean);
    j.field("rcm_rms_m", m.rcm_deviation.rms).field("rcm_max_m", m.rcm_deviation.max);
    j.field("path_dev_mean_m", m.path_deviation.mean).field("path_dev_rms_m", m.path_deviation.rms);
    j.field("path_dev_max_m", m.path_deviation.max).field("target_error_m", m.target_error);
    j.field("goal_reached", m.goal_reached).field("completion_s", m.completion_time).field("path_length_m", m.path_length);
    j.field("economy", m.economy).field("log_dimensionless_jerk", m.log_dimensionless_jerk);
    j.field("mean_force_n", m.mean_force).field("peak_force_n", m.peak_force).field("field_work_j", m.field_work);
    j.field("interlock_trips", m.interlock_trips).field("near_limits_s", m.time_near_limits);
    std::printf("%s\n", j.str().c_str());
  } else {
    std::printf("%s: %d ticks, %s to %s in \"%s\"\n", log.c_str(), m.samples, p.entry.c_str(), p.target.c_str(),
                p.scenario.c_str());
    std::printf("  RCM deviation      mean %.3f  RMS %.3f  max %.3f mm\n", m.rcm_deviation.mean * 1e3, m.rcm_deviation.rms * 1e3,
                m.rcm_deviation.max * 1e3);
    std::printf("  path deviation     mean %.3f  RMS %.3f  max %.3f mm\n", m.path_deviation.mean * 1e3,
                m.path_deviation.rms * 1e3, m.path_deviation.max * 1e3);
    std::printf("  target error       %.3f mm (%s)\n", m.target_error * 1e3,
                m.goal_reached ? "goal reached" : "goal not reached");
    std::printf("  completion time    %.2f s\n", m.completion_time);
    std::printf("  path length        %.1f mm, economy %.3f\n", m.path_length * 1e3, m.economy);
    std::printf("  smoothness         log dimensionless jerk %.2f\n", m.log_dimensionless_jerk);
    std::printf("  guidance           mean %.3f N, peak %.3f N, field work %.3f mJ\n", m.mean_force, m.peak_force,
                m.field_work * 1e3);
    std::printf("  safety events      %d interlock trips, %.2f s near a joint limit\n", m.interlock_trips, m.time_near_limits);
  }
  if (c.end != telemetry::LogEnd::clean) {
    std::fprintf(stderr, "pcnl-assess: %s: %s; scored the %zu records before it\n", log.c_str(), c.problem.c_str(),
                 c.records.size());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_main("pcnl-assess", cli::with_config_help(kUsage).c_str(), argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    if (cmd == "study") {
      return assess::study::study_command(
          cli::Args(argc, argv, 2, {"novices", "trials", "seed", "out", "rates", "threads", "scenario", "robot", "field-config"},
                    {"json", "no-plot"}));
    }
    if (cmd != "trial") throw cli::UsageError("unknown subcommand '" + cmd + "'; expected trial or study");
    if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) throw cli::UsageError("trial: LOG is required");
    return trial(argv[2], cli::Args(argc, argv, 3, {"path", "scenario", "robot"}, {"json"}));
  });
}
