// Reading a path file, and re-checking it: a path file is text anyone can edit, so nothing in it
// is trusted. The control points are the path; every figure the file states (closest approach,
// length, curvature, …) is recomputed from them with the planner's own code
// (PathProblem::metrics_of, the dense check pcnl-plan wrote them from) and must agree, and the
// recomputed path must meet every constraint of its scenario. Otherwise the file is refused with
// its line, the key, the stored and the recomputed value: a control point moved toward a
// structure, or a figure edited to look better, never reaches the robot.
#include <cmath>
#include <string>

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

/// One stored figure: its key, the file's unit in SI (file value = SI value / scale), its field.
struct Figure {
  const char* key;
  double scale;
  double PathMetrics::*field;
};
// The safety-relevant figures first: a moved control point changes nearly all of them, and the
// refusal names the first that disagrees.
constexpr Figure kFigures[] = {
    {"closest_approach_mm", kMm, &PathMetrics::closest_approach}, {"max_curvature_per_m", 1.0, &PathMetrics::max_curvature},
    {"entry_stretch_mm", kMm, &PathMetrics::entry_stretch},       {"entry_angle_deg", kDeg, &PathMetrics::entry_angle},
    {"approach_angle_deg", kDeg, &PathMetrics::approach_angle},   {"length_mm", kMm, &PathMetrics::length},
    {"smoothness_per_m", 1.0, &PathMetrics::bending_energy},      {"proximity_mm", kMm, &PathMetrics::proximity},
    {"entry_strain_mj", 1e-3, &PathMetrics::entry_strain},
};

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
  for (std::size_t i = 0; i < p.control.size(); ++i) {
    if (!(p.control[i].cwiseAbs().maxCoeff() <= kBodyBox)) {
      t.fail("control_points_mm", "point " + std::to_string(i + 1) + ": expected coordinates within ±" +
                                      format_number(kBodyBox / kMm) + " mm of the robot base");
    }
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

}  // namespace

PlannedPath load_path_file(const std::string& file, const Scenario& s) {
  const config::TomlDocument doc = config::TomlDocument::parse_file(file);
  TomlTable t = TomlTable::root(doc);
  PlannedPath p;
  p.scenario = t.string("scenario");
  p.scenario_file = t.string("scenario_file");
  p.scenario_hash = t.string("scenario_hash");
  if (p.scenario_hash != hash_hex(s.hash)) {
    t.fail("scenario_hash", "this path was planned for scenario \"" + p.scenario + "\" (" + p.scenario_file + ", hash " +
                                p.scenario_hash + "); " + s.file + " has hash " + hash_hex(s.hash) +
                                ": refusing a path planned for another anatomy");
  }
  p.entry = t.string("entry");
  p.target = t.string("target");
  p.tool = t.string("tool");
  p.pick = t.string("pick");
  p.candidate = static_cast<int>(t.integer("candidate", 0, 100000));
  for (const auto& row : t.rows<3>("control_points_mm", 5, 7)) p.control.emplace_back(Vec3(row[0], row[1], row[2]) * kMm);
  PathMetrics stored;
  for (const Figure& f : kFigures) stored.*f.field = t.number(f.key) * f.scale;
  const std::string stored_structure = t.string("closest_structure");
  t.finish();
  p.m = recheck(t, s, p, stored, stored_structure);
  return p;
}

}  // namespace pcnl::plan
