// Reading a path file or a Pareto file, and re-checking it: both are text anyone can edit, so
// nothing in them is trusted. The control points are the path; every figure the file states
// (closest approach, length, curvature, …) is recomputed from them with the planner's own code
// (PathProblem::metrics_of, the dense check pcnl-plan wrote them from) and must agree, and the
// recomputed path must meet every constraint of its scenario. Otherwise the file is refused with
// its line, the key, the stored and the recomputed value: a control point moved toward a
// structure, or a figure edited to look better, never reaches the robot. A Pareto file is its
// header and one such candidate per [[candidate]] table, each re-checked the same way.
#include <cmath>
#include <string>
#include <vector>

#include "src/config/toml_table.hpp"
#include "src/plan/planner.hpp"

namespace pcnl::plan {

namespace {

using config::format_number;
using config::TomlTable;
constexpr double kMm = 1e-3;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// A stored figure agrees when |stored − recomputed| ≤ kTolerance·max(1, |recomputed|), in the
/// file's unit (mm, deg, mJ, 1/m). pcnl-plan writes 17 significant digits and the recomputation
/// is the same code on the same points, so agreement is to ~1e-13; 1e-6 leaves room for another
/// compiler's rounding while any edit that matters (a micrometre, a thousandth of a degree) is
/// refused.
constexpr double kTolerance = 1e-6;

/// One stored figure: its key, the file's unit in SI (file value = SI value / scale), its field,
/// and the range any path inside the ±1 m body box can have (a value outside it is refused as
/// such; inside, it must still equal the recomputed one).
struct Figure {
  const char* key;
  double scale;
  double PathMetrics::*field;
  config::Range range;
};
// Any two points of the body box are within 2·√3 m ≈ 3464 mm; a clamped cubic B-spline of at most
// 7 control points is no longer than its control polygon, 6 such chords ≈ 20.8 m. The integrals
// and the curvature have no such bound (a kink); 1e12 only refuses the absurd.
constexpr config::Range kDistance{-3500, 3500, "mm"}, kStretch{0, 3500, "mm"}, kLength{0, 21000, "mm"};
constexpr config::Range kAngle{0, 180, "deg"}, kPerM{0, 1e12, "1/m"}, kProximity{0, 1e12, "mm"}, kStrain{0, 1e12, "mJ"};
// The safety-relevant figures first: a moved control point changes nearly all of them, and the
// refusal names the first that disagrees.
constexpr Figure kFigures[] = {
    {"closest_approach_mm", kMm, &PathMetrics::closest_approach, kDistance},
    {"max_curvature_per_m", 1.0, &PathMetrics::max_curvature, kPerM},
    {"entry_stretch_mm", kMm, &PathMetrics::entry_stretch, kStretch},
    {"entry_angle_deg", kDeg, &PathMetrics::entry_angle, kAngle},
    {"approach_angle_deg", kDeg, &PathMetrics::approach_angle, kAngle},
    {"length_mm", kMm, &PathMetrics::length, kLength},
    {"smoothness_per_m", 1.0, &PathMetrics::bending_energy, kPerM},
    {"proximity_mm", kMm, &PathMetrics::proximity, kProximity},
    {"entry_strain_mj", 1e-3, &PathMetrics::entry_strain, kStrain},
};
/// Control points: inside the body box (scenario.hpp kBodyBox), in mm.
constexpr config::Range kPoint{-kBodyBox / kMm, kBodyBox / kMm, "mm"};

bool agrees(double stored, double recomputed) {
  if (std::isinf(recomputed)) return stored == recomputed;                                   // no obstacle: closest approach inf
  return std::abs(stored - recomputed) <= kTolerance * std::max(1.0, std::abs(recomputed));  // false for NaN
}

/// A figure for a person: 4 decimals (all digits when tiny or huge).
std::string fig(double v) { return format_number(std::abs(v) >= 1e-3 && std::abs(v) < 1e9 ? std::round(v * 1e4) / 1e4 : v); }

/// The scenario's entry (or free on the skin patch) and target for the end points; fails the key.
void check_ends(TomlTable& t, const Scenario& s, const PlannedPath& p, int& ei, int& ti) {
  ti = s.target_index(p.target);
  if (ti < 0) t.fail("target", "expected a target of " + s.file + ", found \"" + p.target + "\"");
  if ((p.control.back() - s.targets[static_cast<std::size_t>(ti)].position).norm() > 1e-6) {
    t.fail("control_points_mm", "expected the last point on target \"" + p.target + "\"");
  }
  const Vec3 r = p.control.front() - s.skin.center;
  ei = -1;
  if (p.entry != "free") {
    ei = s.entry_index(p.entry);
    if (ei < 0) t.fail("entry", "expected an entry of " + s.file + " or \"free\", found \"" + p.entry + "\"");
    if ((p.control.front() - s.entries[static_cast<std::size_t>(ei)].position).norm() > 1e-6) {
      t.fail("control_points_mm", "expected the first point on entry \"" + p.entry + "\"");
    }
  } else if (std::abs(r.dot(s.skin.normal)) > 1e-6 || std::abs(r.dot(s.skin.u_axis)) > s.skin.half_u + 1e-9 ||
             std::abs(r.dot(s.skin.v_axis)) > s.skin.half_v + 1e-9) {
    t.fail("control_points_mm", "expected the first point (a free entry) on the skin patch of " + s.file);
  }
}

/// Why constraint k fails, in the surgeon's units.
std::string violation_text(int k, const Scenario& s, const PathMetrics& m, int ti) {
  const Target& tg = s.targets[static_cast<std::size_t>(ti)];
  switch (k) {
    case 0: {
      const Structure* st = m.closest_structure >= 0 ? &s.structures[static_cast<std::size_t>(m.closest_structure)] : nullptr;
      const std::string closest =
          m.closest_approach <= 1e-9 - s.tool.radius ? "the tool's axis inside" : fig(m.closest_approach / kMm) + " mm to";
      return "the tool comes " + fig(-m.min_margin_slack / kMm) +
             " mm inside a structure's margin (closest approach: " + closest +
             (st ? " \"" + st->name + "\", margin " + fig(st->margin / kMm) + " mm" : "") + ")";
    }
    case 1:
      return "bend radius " + fig(1 / m.max_curvature / kMm) + " mm, the tool's min_bend_radius_mm is " +
             fig(1 / s.tool.max_curvature / kMm);
    case 2: return "entry stretch " + fig(m.entry_stretch / kMm) + " mm, max_stretch_mm is " + fig(s.skin.max_stretch / kMm);
    case 3:
      return "entry angle " + fig(m.entry_angle / kDeg) + " deg, max_entry_angle_deg is " + fig(s.skin.max_entry_angle / kDeg);
    case 4: return "the path rises " + fig(m.constraints[4]) + " mm above the skin";
    default:
      return "approach angle " + fig(m.approach_angle / kDeg) + " deg into \"" + tg.name + "\", max_approach_deg is " +
             fig(tg.max_approach_angle / kDeg);
  }
}

/// Recomputes the path's figures and constraints and refuses any disagreement or violation.
PathMetrics recheck(TomlTable& t, const Scenario& s, const PlannedPath& p, const PathMetrics& stored,
                    const std::string& stored_structure) {
  int ei = -1, ti = -1;
  check_ends(t, s, p, ei, ti);
  PlannerSettings set = s.planner;
  set.control_points = static_cast<int>(p.control.size()) - 2;
  const PathProblem pp(s, ei, ti, set);
  const PathMetrics m = pp.metrics_of(p.control);
  int violated = -1;
  for (int k = kPathConstraints - 1; k >= 0; --k) violated = m.constraints[static_cast<std::size_t>(k)] > 0 ? k : violated;
  const std::string also = violated < 0 ? ""
                                        : std::string("; as it stands the path violates \"") + constraint_name(violated) +
                                              "\": " + violation_text(violated, s, m, ti);
  for (const Figure& f : kFigures) {
    const double st = stored.*f.field / f.scale, re = m.*f.field / f.scale;
    if (!agrees(st, re)) {
      // Rounded when that still shows the difference, else every digit.
      const bool apart = fig(st) != fig(re);
      t.fail(f.key, "stored " + (apart ? fig(st) : format_number(st)) + ", recomputed " + (apart ? fig(re) : format_number(re)) +
                        " from the control points (a control point was moved, or the figure edited?)" + also);
    }
  }
  const std::string name = m.closest_structure >= 0 ? s.structures[static_cast<std::size_t>(m.closest_structure)].name : "";
  if (stored_structure != name) {
    t.fail("closest_structure",
           "stored \"" + stored_structure + "\", recomputed \"" + name + "\" (a control point was moved, or the name edited?)");
  }
  if (violated >= 0) {
    t.fail("control_points_mm", std::string("the path violates its constraint \"") + constraint_name(violated) +
                                    "\": " + violation_text(violated, s, m, ti) + "; refusing it");
  }
  return m;
}

/// The keys a path file and a Pareto file share: the scenario (its hash must be `s`'s), entry,
/// target and tool; `what` names the file's kind in the refusal.
void read_header(TomlTable& t, const Scenario& s, PlannedPath& p, const char* what) {
  p.scenario = t.string("scenario");
  p.scenario_file = t.string("scenario_file");
  p.scenario_hash = t.string("scenario_hash");
  if (p.scenario_hash != hash_hex(s.hash)) {
    t.fail("scenario_hash", std::string("this ") + what + " was planned for scenario \"" + p.scenario + "\" (" + p.scenario_file +
                                ", hash " + p.scenario_hash + "); " + s.file + " has hash " + hash_hex(s.hash) +
                                ": refusing a path planned for another anatomy");
  }
  p.entry = t.string("entry");
  p.target = t.string("target");
  p.tool = t.string("tool");
}

/// One candidate's own keys in `t` (control points, stored figures, closest structure): read,
/// `t` finished (unknown keys refused), then re-checked; p.control and p.m (recomputed) are set.
void read_candidate(TomlTable& t, const Scenario& s, PlannedPath& p) {
  for (const auto& row : t.rows_in<3>("control_points_mm", 5, 7, kPoint))
    p.control.emplace_back(Vec3(row[0], row[1], row[2]) * kMm);
  PathMetrics stored;
  for (const Figure& f : kFigures) stored.*f.field = t.number_in(f.key, f.range) * f.scale;
  const std::string stored_structure = t.string("closest_structure");
  t.finish();
  p.m = recheck(t, s, p, stored, stored_structure);
}

/// The run's figures in a Pareto file's header, each in the range pcnl-plan can write.
void read_run(TomlTable& t, PlanResult& r) {
  r.population = static_cast<int>(t.integer_in("population", {8, 100000, ""}));
  r.generations = static_cast<int>(t.integer_in("generations", {0, 1000000, ""}));
  r.evaluations = static_cast<long>(t.integer_in("evaluations", {0, 1e11, ""}));  // ≤ population × (generations + 1)
  r.seconds = t.number_in("seconds", {0, 1e7, "s"});
  r.hypervolume = t.number_in("hypervolume_normalised", {0, 1.5, ""});  // ≤ 1.1⁴ = 1.4641, the reference box
}

}  // namespace

PlannedPath load_path_file(const std::string& file, const Scenario& s) {
  const config::TomlDocument doc = config::TomlDocument::parse_file(file);
  TomlTable t = TomlTable::root(doc);
  PlannedPath p;
  read_header(t, s, p, "path");
  p.pick = t.string("pick");
  p.candidate = static_cast<int>(t.integer("candidate", 0, 100000));
  read_candidate(t, s, p);
  return p;
}

ParetoSet load_pareto_file(const std::string& file, const Scenario& s) {
  const config::TomlDocument doc = config::TomlDocument::parse_file(file);
  TomlTable t = TomlTable::root(doc);
  PlannedPath head;
  read_header(t, s, head, "Pareto set");
  ParetoSet out;
  out.scenario = head.scenario, out.scenario_file = head.scenario_file, out.scenario_hash = head.scenario_hash;
  out.tool = head.tool;
  PlanResult& r = out.result;
  r.entry_name = head.entry, r.target_name = head.target;
  read_run(t, r);
  out.chosen = static_cast<int>(t.integer_in("chosen", {0, 100000, ""}));
  std::vector<TomlTable> cands = t.tables_or_empty("candidate");
  t.finish();
  const int n = static_cast<int>(cands.size());
  if (n == 0)
    t.fail("candidate", "expected at least one [[candidate]] table (pcnl-plan writes none only when it writes no file)");
  if (n > r.population) {
    t.fail("population",
           "expected at least as many as the " + std::to_string(n) + " candidates, found " + std::to_string(r.population));
  }
  t.require_in("chosen", out.chosen, {0, static_cast<double>(n - 1), "(a candidate's index)"});
  for (int i = 0; i < n; ++i) {
    TomlTable& c = cands[static_cast<std::size_t>(i)];
    try {
      const std::int64_t index = c.integer_in("index", {0, static_cast<double>(n - 1), ""});
      if (index != i)
        c.fail("index", "expected " + std::to_string(i) + " (the candidates in order), found " + std::to_string(index));
      PlannedPath p = head;
      read_candidate(c, s, p);
      Candidate k;
      k.control = std::move(p.control);
      k.m = p.m;
      r.front.push_back(std::move(k));
    } catch (const config::ConfigError& e) {
      // Named by its index, as the table and `pcnl-plan choose --index` call it.
      throw config::ConfigError(e.file(), e.key(), e.line(), e.column(), "candidate " + std::to_string(i) + ": " + e.detail());
    }
  }
  return out;
}

}  // namespace pcnl::plan
