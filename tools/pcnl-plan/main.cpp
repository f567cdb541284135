// pcnl-plan: multi-objective access-path planning (specs/path-planning.md). Plans the Pareto set
// of paths from an entry to a target of a scenario, lets the surgeon's rule choose one, writes
// the Pareto and path files and plots; checks scenarios and path files; runs NSGA-II on the
// standard test problems.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "src/anatomy/sdf.hpp"
#include "src/config/config_error.hpp"
#include "src/config/robot_config.hpp"
#include "src/plan/planner.hpp"
#include "src/safety/region_config.hpp"
#include "tools/common/cli.hpp"
#include "tools/common/plot.hpp"
#include "tools/pcnl-plan/options.hpp"
#include "tools/pcnl-plan/plots.hpp"

namespace {

using namespace pcnl;
using plan::Vec3;
using plan_tool::benchmark_cmd;
using plan_tool::int_option;
using plan_tool::threads_of;

const char* kUsage = R"(pcnl-plan — multi-objective access paths from the skin to the stone (NSGA-II over a B-spline)

usage:
  pcnl-plan plan SCENARIO [--target NAME] [--entry NAME|free] [--pick MODE] [--out DIR]
                          [--pop N] [--generations G] [--seed S] [--threads N] [--no-plot] [--json]
  pcnl-plan check SCENARIO              validate the scenario and the arm's reach; print it
  pcnl-plan show PATH --scenario SCENARIO
                                        load a path file against its scenario: hash checked,
                                        every figure recomputed, every constraint re-checked
  pcnl-plan choose PARETO --scenario SCENARIO [--index N [--out DIR]]
                                        list every candidate of a pareto.toml, each re-checked
                                        like a path file; with --index N, write candidate N's
                                        path.toml into DIR (default: beside PARETO, replacing
                                        the one the plan wrote), no re-planning
  pcnl-plan benchmark --problem zdt1|zdt2|zdt3|zdt4|zdt6|dtlz2 [--pop N] [--generations G]
                      [--seed S] [--threads N] [--json]

plan options:
  --target NAME     the scenario's target (default: the first)
  --entry NAME      the scenario's entry, or "free" to let the planner choose it on the skin
                    patch (default: the first entry)
  --pick MODE       how the path is chosen from the Pareto set (default knee):
                      knee                nearest the ideal point, objectives normalised
                      weights w1,w2,w3,w4 least weighted sum (smoothness, proximity, entry
                                          strain, length), normalised
                      safest | shortest   largest closest approach | shortest path
                      index N             candidate N of the table
  --out DIR         where pareto.toml, path.toml, anatomy.png and front.png go
                    (default out/plan-<scenario>)
  --pop, --generations, --seed
                    NSGA-II settings (default: the scenario's [planner] table)
  --threads N       evaluation threads (default: every core)
  --robot FILE      robot config for the reach check (default meca500.toml by the search
                    order below)
  --no-plot         skip the PNG plots
  --json            print a JSON summary instead of the table (SI: m, J, s, 1/m; the unit in each key)
  -h, --help        this text

choose options:
  --index N         the candidate to write (the # column of the table; default: list only)
  --out DIR         where its path.toml goes (default: PARETO's directory)
  --robot FILE      robot config for the reach check (default meca500.toml by the search
                    order below)

Objectives (all minimised): smoothness ∫κ²ds, proximity ∫φ(clearance)ds, entry strain
½·k·δ² (skin stretch at the entry), length. Constraints: clearance ≥ margin of each
structure's class, curvature ≤ the tool's, entry stretch and angle, under the skin, calyx
approach angle. Units in tables: mm, 1/m, mJ.

exit status: 0 ok, 1 no feasible path or the chosen path is out of the arm's reach,
2 bad usage, scenario, path or Pareto file, or refused path.

examples:
  pcnl-plan plan config/scenarios/phantom.toml
  pcnl-plan plan config/scenarios/patient.toml --entry subcostal --target "lower pole calyx" --pick safest
  pcnl-plan plan config/scenarios/phantom.toml --pick weights 1,2,1,1 --out /tmp/p
  pcnl-plan check config/scenarios/patient.toml
  pcnl-plan show out/plan-phantom/path.toml --scenario config/scenarios/phantom.toml
  pcnl-plan choose out/plan-phantom/pareto.toml --scenario config/scenarios/phantom.toml
  pcnl-plan choose out/plan-phantom/pareto.toml --scenario config/scenarios/phantom.toml --index 3
  pcnl-plan benchmark --problem zdt1 --pop 100 --generations 250 --seed 1 --json
)";

constexpr double kMm = 1e-3, kDeg = 3.14159265358979323846 / 180.0;

void progress_bar(int gen, int of) {
  // On a terminal: one line redrawn at each percent; in a log: a line every 10 %.
  static const bool tty = isatty(2) != 0;
  static int last = -1;
  const int pct = of > 0 ? 100 * gen / of : 100;
  if (gen <= 1) last = -1;
  if (pct == last || (!tty && pct % 10 != 0 && gen < of)) return;
  last = pct;
  if (!tty) {
    std::fprintf(stderr, "  planning %3d %%  generation %d/%d\n", pct, gen, of);
    return;
  }
  const double f = of > 0 ? static_cast<double>(gen) / of : 1.0;
  const int width = 40, done = static_cast<int>(f * width + 0.5);
  std::fprintf(stderr, "\r  planning [%.*s%*s] %3.0f %%  generation %d/%d", done, "########################################",
               width - done, "", 100.0 * f, gen, of);
  if (gen >= of) std::fputc('\n', stderr);
  std::fflush(stderr);
}

kin::RcmIk robot_ik(const cli::Args& a) {
  const config::RobotConfig rc = config::load_robot_config(cli::config_file("pcnl-plan", a, "robot", "meca500.toml"));
  return kin::RcmIk(rc.chain, *rc.find_limits("default"), rc.ik);
}

std::string mm(double m, int prec = 1) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, m / kMm);
  return b;
}

// ------------------------------------------------------------------------------ plan

struct Pick {
  plan::PickMode mode = plan::PickMode::knee;
  std::array<double, plan::kPathObjectives> weights{};
  int index = 0;
  std::string text = "knee";
};

Pick parse_pick(const std::string& v) {
  Pick p;
  p.text = v;
  const std::string head = v.substr(0, v.find('='));
  const std::string arg = v.find('=') == std::string::npos ? "" : v.substr(v.find('=') + 1);
  if (head == "knee") p.mode = plan::PickMode::knee;
  else if (head == "safest") p.mode = plan::PickMode::safest;
  else if (head == "shortest") p.mode = plan::PickMode::shortest;
  else if (head == "weights") {
    p.mode = plan::PickMode::weights;
    const std::vector<double> w =
        cli::parse_numbers(arg, 4, "--pick weights", "w1,w2,w3,w4 (smoothness, proximity, entry strain, length)");
    for (int k = 0; k < 4; ++k) {
      if (w[static_cast<std::size_t>(k)] < 0) throw cli::UsageError("--pick weights: expected weights >= 0");
      p.weights[static_cast<std::size_t>(k)] = w[static_cast<std::size_t>(k)];
    }
    if (w[0] + w[1] + w[2] + w[3] <= 0) throw cli::UsageError("--pick weights: expected at least one weight > 0");
    p.text = "weights " + arg;
  } else if (head == "index") {
    p.mode = plan::PickMode::index;
    const double i = cli::parse_numbers(arg, 1, "--pick index", "a candidate number")[0];
    if (!(i >= 0 && i == std::floor(i))) throw cli::UsageError("--pick index: expected a candidate number >= 0");
    p.index = static_cast<int>(i);
    p.text = "index " + arg;
  } else {
    throw cli::UsageError("--pick: expected knee, weights w1,w2,w3,w4, safest, shortest or index N, found '" + v + "'");
  }
  return p;
}

/// The candidates' table; `all`: every row (else about 20 of a large front, the marked ones kept).
void print_table(const plan::Scenario& s, const plan::PlanResult& r, int chosen, const std::array<int, 3>& marks,
                 bool all = false) {
  std::printf("\n  %3s  %-9s %8s %-18s %7s %8s %8s %8s %8s %6s\n", "#", "", "closest", "(structure)", "length", "bend r",
              "energy", "strain", "stretch", "entry");
  std::printf("  %3s  %-9s %8s %-18s %7s %8s %8s %8s %8s %6s\n", "", "", "mm", "", "mm", "mm", "1/m", "mJ", "mm", "deg");
  const int n = static_cast<int>(r.front.size());
  std::vector<int> rows;
  for (int i = 0; i < n; ++i) {
    const bool marked = i == chosen || i == marks[0] || i == marks[1] || i == marks[2];
    if (all || n <= 24 || marked || i % ((n + 19) / 20) == 0) rows.push_back(i);
  }
  for (int i : rows) {
    const plan::Candidate& c = r.front[static_cast<std::size_t>(i)];
    std::string tag;
    if (i == marks[0]) tag += "knee ";
    if (i == marks[1]) tag += "safest ";
    if (i == marks[2]) tag += "shortest";
    const std::string who = c.m.closest_structure >= 0 ? s.structures[static_cast<std::size_t>(c.m.closest_structure)].name : "-";
    const double bend = c.m.max_curvature > 1e-9 ? 1.0 / c.m.max_curvature / kMm : HUGE_VAL;
    char bend_text[16];
    if (bend > 99999) std::snprintf(bend_text, sizeof bend_text, "%s", "straight");
    else std::snprintf(bend_text, sizeof bend_text, "%.0f", bend);
    std::printf("%s %3d  %-9.9s %8.2f %-18.18s %7.1f %8s %8.3f %8.4f %8.2f %6.1f\n", i == chosen ? " *" : "  ", i, tag.c_str(),
                c.m.closest_approach / kMm, ("(" + who + ")").c_str(), c.m.length / kMm, bend_text, c.m.bending_energy,
                c.m.entry_strain * 1e3, c.m.entry_stretch / kMm, c.m.entry_angle / kDeg);
  }
  if (static_cast<int>(rows.size()) < n)
    std::printf("  (%d of %d candidates shown; all are in pareto.toml)\n", static_cast<int>(rows.size()), n);
}

plan::PlannerSettings planner_settings(const plan::Scenario& s, const cli::Args& a) {
  plan::PlannerSettings set = s.planner;
  set.population = int_option(a, "pop", set.population, 8, 100000);
  if (set.population % 2) throw cli::UsageError("--pop: expected an even number");
  set.generations = int_option(a, "generations", set.generations, 0, 1000000);
  set.seed = static_cast<std::uint64_t>(int_option(a, "seed", static_cast<int>(set.seed), 0, 2147483647));
  return set;
}

/// The target named by --target (default the first), by index; a name not in the scenario is
/// a usage error listing the ones it has.
int target_option(const plan::Scenario& s, const std::string& file, const std::string& target_name) {
  const int target = s.target_index(target_name);
  if (target < 0) {
    std::string list;
    for (const auto& t : s.targets) list += (list.empty() ? "\"" : ", \"") + t.name + "\"";
    throw cli::UsageError("--target: no target \"" + target_name + "\" in " + file + " (it has " + list + ")");
  }
  return target;
}

/// The entry named by --entry (default the first; "free": -1, anywhere on the skin patch).
int entry_option(const plan::Scenario& s, const std::string& file, const std::string& entry_name) {
  const int entry = entry_name == "free" ? -1 : s.entry_index(entry_name);
  if (entry_name != "free" && entry < 0) {
    std::string list;
    for (const auto& e : s.entries) list += (list.empty() ? "\"" : ", \"") + e.name + "\"";
    throw cli::UsageError("--entry: no entry \"" + entry_name + "\" in " + file + " (it has " + list + ", or \"free\")");
  }
  return entry;
}

/// What the least-violating candidate still violates, e.g. "clearance by 1.20 mm, …".
std::string least_violations(const plan::PlanResult& r) {
  std::string worst;
  const char* units[plan::kPathConstraints] = {"mm", "x kappa_max", "mm", "deg", "mm", "deg"};
  for (int k = 0; k < plan::kPathConstraints; ++k) {
    if (r.least_violation[static_cast<std::size_t>(k)] > 0) {
      char b[96];
      std::snprintf(b, sizeof b, "%s%s by %.2f %s", worst.empty() ? "" : ", ", plan::constraint_name(k),
                    r.least_violation[static_cast<std::size_t>(k)], units[k]);
      worst += b;
    }
  }
  return worst;
}

void print_plan_json(const plan::Scenario& s, const plan::PlannerSettings& set, const plan::PlanResult& r, int chosen,
                     const Pick& pick, bool reachable, const std::string& dir) {
  const plan::Candidate& c = r.front[static_cast<std::size_t>(chosen)];
  cli::JsonObject o;
  o.field("scenario", s.name).field("scenario_hash", plan::hash_hex(s.hash)).field("entry", r.entry_name);
  o.field("target", r.target_name).field("population", set.population).field("generations", set.generations);
  o.field("evaluations", static_cast<double>(r.evaluations)).field("duration_s", r.seconds);
  o.field("candidates", static_cast<int>(r.front.size())).field("hypervolume_normalised", r.hypervolume);
  o.field("chosen", chosen).field("pick", pick.text).field("reachable", reachable);
  o.field("closest_approach_m", c.m.closest_approach).field("length_m", c.m.length);
  o.field("smoothness_per_m", c.m.bending_energy).field("entry_strain_j", c.m.entry_strain);
  o.field("max_curvature_per_m", c.m.max_curvature).field("entry_stretch_m", c.m.entry_stretch);
  o.vec("entry_m", c.control.front());
  o.field("path_file", dir + "/path.toml").field("pareto_file", dir + "/pareto.toml");
  std::printf("%s\n", o.str().c_str());
}

void print_plan_text(const plan::Scenario& s, const plan::PlanResult& r, int chosen, const std::array<int, 3>& marks,
                     const Pick& pick, const std::string& dir) {
  const plan::Candidate& c = r.front[static_cast<std::size_t>(chosen)];
  std::printf("  %ld evaluations in %.2f s; %zu feasible Pareto paths (normalised hypervolume %.3f)\n", r.evaluations, r.seconds,
              r.front.size(), r.hypervolume);
  print_table(s, r, chosen, marks);
  std::printf("\nchosen: #%d by %s: closest approach %s mm (%s), length %s mm, entry strain %.4f mJ\n", chosen, pick.text.c_str(),
              mm(c.m.closest_approach, 2).c_str(),
              c.m.closest_structure >= 0 ? s.structures[static_cast<std::size_t>(c.m.closest_structure)].name.c_str() : "-",
              mm(c.m.length).c_str(), c.m.entry_strain * 1e3);
  std::printf("wrote %s/pareto.toml and %s/path.toml (scenario hash %s)\n", dir.c_str(), dir.c_str(),
              plan::hash_hex(s.hash).c_str());
}

/// "" when the arm reaches the whole of candidate `c` (25 tips along it, the shaft through its
/// entry), else where it leaves the reach and why.
/// An image-frame scenario's coordinates are the patient's (LPS), not the robot's: its reach
/// is checked on the box once the registration has taken the path into the base frame (the
/// joint route of every phase, System::make_registered_plan), never here.
bool reach_checkable(const plan::Scenario& s) { return s.frame == plan::Frame::base; }
constexpr const char* kReachLater = "reach: not checked here (the scenario is in the image frame): the box checks it after registration";

std::string reach_problem(const kin::RcmIk& ik, const plan::Candidate& c) {
  std::string why;
  const int bad = plan::first_unreachable(ik, c.control.front(), plan::sample_path(c.control, 25), &why);
  if (bad < 0) return "";
  return "the chosen path leaves the arm's reach at " + std::to_string(bad * 100 / 24) + " % of its length (IK " + why + ")";
}

int plan_cmd(const std::string& file, const cli::Args& a, const Pick& pick) {
  const plan::Scenario s = plan::load_scenario(file);
  const plan::PlannerSettings set = planner_settings(s, a);
  const std::string target_name = a.value_or("target", s.targets.front().name);
  const int target = target_option(s, file, target_name);
  const std::string entry_name = a.value_or("entry", s.entries.front().name);
  const int entry = entry_option(s, file, entry_name);
  // The robot config only where its reach means something (not for an image-frame scenario).
  std::optional<kin::RcmIk> ik;
  if (reach_checkable(s)) ik.emplace(robot_ik(a));
  const Vec3 e0 = entry < 0 ? s.skin.center : s.entries[static_cast<std::size_t>(entry)].position;
  std::string why;
  if (ik && plan::first_unreachable(*ik, e0, {s.targets[static_cast<std::size_t>(target)].position}, &why) >= 0) {
    std::fprintf(stderr, "pcnl-plan: %s: the arm cannot reach target \"%s\" through \"%s\": IK %s\n", file.c_str(),
                 target_name.c_str(), entry_name.c_str(), why.c_str());
    return 1;
  }
  const bool json = a.flag("json");
  if (!json) {
    std::printf("%s: %s, %s to %s, tool %s\n", file.c_str(), s.name.c_str(), entry_name.c_str(), target_name.c_str(),
                s.tool.name.c_str());
    std::printf("  NSGA-II: population %d, %d generations, seed %llu, %d free control points\n", set.population, set.generations,
                static_cast<unsigned long long>(set.seed), set.control_points);
  }
  const auto t0 = std::chrono::steady_clock::now();  // the caller times the plan: src/ reads no clock
  plan::PlanResult r = plan::plan(s, entry, target, set, threads_of(a), json ? std::function<void(int, int)>{} : progress_bar);
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (r.front.empty()) {
    std::fprintf(stderr,
                 "pcnl-plan: no feasible path from \"%s\" to \"%s\"; the best candidate still violates: %s "
                 "(try another entry, --entry free, or more generations)\n",
                 entry_name.c_str(), target_name.c_str(), least_violations(r).c_str());
    return 1;
  }
  int chosen = 0;
  try {
    chosen = plan::pick(r.front, pick.mode, pick.weights, pick.index);
  } catch (const std::invalid_argument& e) {
    throw cli::UsageError(std::string("--pick: ") + e.what());
  }
  const std::array<int, 3> marks = {plan::pick(r.front, plan::PickMode::knee), plan::pick(r.front, plan::PickMode::safest),
                                    plan::pick(r.front, plan::PickMode::shortest)};
  const std::string dir = a.value_or("out", "out/plan-" + s.name);
  cli::make_directories(dir);
  plan::write_pareto_file(dir + "/pareto.toml", s, r, chosen);
  const std::string unreachable = ik ? reach_problem(*ik, r.front[static_cast<std::size_t>(chosen)]) : "";
  if (!reach_checkable(s) && !json) std::printf("  %s\n", kReachLater);
  plan::write_path_file(dir + "/path.toml", s, r, chosen, pick.text);
  if (json) print_plan_json(s, set, r, chosen, pick, unreachable.empty(), dir);
  else print_plan_text(s, r, chosen, marks, pick, dir);
  int rc = 0;
  if (!a.flag("no-plot")) rc = plan_tool::write_plan_plots(s, r, chosen, marks, dir);
  if (!unreachable.empty()) {
    std::fprintf(stderr, "pcnl-plan: %s\n", unreachable.c_str());
    return 1;
  }
  return rc;
}

// ------------------------------------------------------------------------------ check, show

int check_cmd(const std::string& file, const cli::Args& a) {
  const plan::Scenario s = plan::load_scenario(file);
  std::printf("%s: scenario \"%s\" (hash %s)\n  %s\n", file.c_str(), s.name.c_str(), plan::hash_hex(s.hash).c_str(),
              s.description.c_str());
  std::printf("  tool: %s, radius %s mm, bend radius >= %s mm\n", s.tool.name.c_str(), mm(s.tool.radius, 2).c_str(),
              mm(1.0 / s.tool.max_curvature, 0).c_str());
  std::printf("  %zu structures:\n", s.structures.size());
  for (const plan::Structure& st : s.structures) {
    const std::string what = st.obstacle ? "margin " + mm(st.margin) + " mm" : st.imaged ? anatomy::name(st.role) : "not an obstacle";
    std::printf("    %-22s %-17s %-9s %s\n", st.name.c_str(), plan::name(st.tissue),
                st.imaged ? "imaged" : safety::shape_name(st.region.shape), what.c_str());
  }
  if (s.sdf) std::printf("  distance fields: %s (%zu fields)\n", s.sdf_file.c_str(), s.sdf->fields.size());
  int bad = 0;
  if (!reach_checkable(s)) {
    std::printf("  %s\n", kReachLater);
    return 0;
  }
  const kin::RcmIk ik = robot_ik(a);
  for (const plan::Entry& e : s.entries) {
    for (const plan::Target& t : s.targets) {
      std::string why;
      const bool ok = plan::first_unreachable(ik, e.position, {t.position}, &why) < 0;
      std::printf("  %-18s -> %-20s %5s mm deep   %s\n", e.name.c_str(), t.name.c_str(),
                  mm(-(t.position - s.skin.center).dot(s.skin.normal), 0).c_str(),
                  ok ? "reachable" : ("NOT reachable: IK " + why).c_str());
      bad += !ok;
    }
  }
  return bad ? 1 : 0;
}

int show_cmd(const std::string& file, const cli::Args& a) {
  const auto sf = a.value("scenario");
  if (!sf) throw cli::UsageError("show: --scenario SCENARIO is required (the path is checked against it)");
  const plan::Scenario s = plan::load_scenario(*sf);
  const plan::PlannedPath p = plan::load_path_file(file, s);
  std::printf("%s: %s to %s in \"%s\" (hash %s), %s, picked by %s (candidate %d)\n", file.c_str(), p.entry.c_str(),
              p.target.c_str(), p.scenario.c_str(), p.scenario_hash.c_str(), p.tool.c_str(), p.pick.c_str(), p.candidate);
  std::printf("  re-checked against %s: every figure recomputed from the control points agrees, every constraint holds\n",
              sf->c_str());
  std::printf("  closest approach %s mm, length %s mm, bend radius %s mm, entry strain %.4f mJ\n",
              mm(p.m.closest_approach, 2).c_str(), mm(p.m.length).c_str(),
              p.m.max_curvature > 1e-9 ? mm(1 / p.m.max_curvature, 0).c_str() : "inf", p.m.entry_strain * 1e3);
  for (std::size_t i = 0; i < p.control.size(); ++i) {
    std::printf("  P%zu = (%s, %s, %s) mm\n", i, mm(p.control[i].x()).c_str(), mm(p.control[i].y()).c_str(),
                mm(p.control[i].z()).c_str());
  }
  return 0;
}

// ------------------------------------------------------------------------------ choose

/// Lists the candidates of a Pareto file, each re-checked against the scenario; with --index N
/// writes candidate N's path file with the planner's own writer, as `plan --pick index N` would.
int choose_cmd(const std::string& file, const cli::Args& a) {
  const auto sf = a.value("scenario");
  if (!sf) throw cli::UsageError("choose: --scenario SCENARIO is required (the candidates are checked against it)");
  const plan::Scenario s = plan::load_scenario(*sf);
  const plan::ParetoSet set = plan::load_pareto_file(file, s);
  const plan::PlanResult& r = set.result;
  const int n = static_cast<int>(r.front.size());
  const bool write = a.value("index").has_value();
  const int index = write ? int_option(a, "index", 0, 0, 100000) : set.chosen;
  if (index >= n) throw cli::UsageError("--index: expected a candidate of " + file + ", 0 to " + std::to_string(n - 1));
  std::printf("%s: %d candidates, %s to %s in \"%s\" (hash %s), %s\n", file.c_str(), n, r.entry_name.c_str(),
              r.target_name.c_str(), set.scenario.c_str(), set.scenario_hash.c_str(), set.tool.c_str());
  std::printf("  re-checked against %s: every candidate's figures recomputed agree, every constraint holds\n", sf->c_str());
  // The knee needs the objectives as optimised, which the file does not keep: not marked here.
  const std::array<int, 3> marks = {-1, plan::pick(r.front, plan::PickMode::safest),
                                    plan::pick(r.front, plan::PickMode::shortest)};
  print_table(s, r, set.chosen, marks, true);
  std::printf("  (* the candidate the plan wrote to path.toml: #%d)\n", set.chosen);
  if (!write) {
    std::printf("\nto write another: pcnl-plan choose %s --scenario %s --index N\n", file.c_str(), sf->c_str());
    return 0;
  }
  const std::string parent = std::filesystem::path(file).parent_path().string();
  const std::string dir = a.value_or("out", parent.empty() ? "." : parent);
  const std::string unreachable = reach_checkable(s) ? reach_problem(robot_ik(a), r.front[static_cast<std::size_t>(index)]) : "";
  if (!reach_checkable(s)) std::printf("  %s\n", kReachLater);
  cli::make_directories(dir);
  plan::write_path_file(dir + "/path.toml", s, r, index, "index " + std::to_string(index));
  const plan::Candidate& c = r.front[static_cast<std::size_t>(index)];
  std::printf("\nchosen: #%d by index: closest approach %s mm, length %s mm; wrote %s/path.toml (scenario hash %s)\n", index,
              mm(c.m.closest_approach, 2).c_str(), mm(c.m.length).c_str(), dir.c_str(), plan::hash_hex(s.hash).c_str());
  if (!unreachable.empty()) {
    std::fprintf(stderr, "pcnl-plan: %s\n", unreachable.c_str());
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return pcnl::cli::run_main("pcnl-plan", pcnl::cli::with_config_help(kUsage).c_str(), argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    // "--pick weights 1,2,3,4" and "--pick index 3" take two words: join them.
    std::vector<std::string> words(argv, argv + argc);
    for (std::size_t i = 0; i + 2 < words.size(); ++i) {
      if (words[i] == "--pick" && (words[i + 1] == "weights" || words[i + 1] == "index") && words[i + 2].rfind("--", 0) != 0) {
        words[i + 1] += "=" + words[i + 2];
        words.erase(words.begin() + static_cast<long>(i) + 2);
      }
    }
    std::vector<char*> av;
    for (std::string& w : words) av.push_back(w.data());
    const int ac = static_cast<int>(av.size());
    const std::vector<std::string> valued = {"target", "entry",   "pick",  "out",      "pop",     "generations",
                                             "seed",   "threads", "robot", "scenario", "problem", "index"};
    const std::vector<std::string> flags = {"no-plot", "json"};
    if (cmd == "benchmark") return benchmark_cmd(cli::Args(ac, av.data(), 2, valued, flags));
    if (cmd == "plan" || cmd == "check" || cmd == "show" || cmd == "choose") {
      if (ac < 3 || std::string(av[2]).rfind("--", 0) == 0) {
        throw cli::UsageError(cmd + ": " + (cmd == "show" ? "PATH" : cmd == "choose" ? "PARETO" : "SCENARIO") + " is required");
      }
      const cli::Args args(ac, av.data(), 3, valued, flags);
      if (cmd == "plan") return plan_cmd(av[2], args, parse_pick(args.value_or("pick", "knee")));
      if (cmd == "check") return check_cmd(av[2], args);
      if (cmd == "choose") return choose_cmd(av[2], args);
      return show_cmd(av[2], args);
    }
    throw cli::UsageError("unknown subcommand '" + cmd + "'; expected plan, check, show, choose or benchmark");
  });
}
