// pcnl-bend: the tool/tissue bending model (specs/tool-bending.md): one forward solve, and the
// simulation study of trajectory tracking without and with compensation and with a mismatched
// plant, as a table and PNG plots.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "src/bend/bend_config.hpp"
#include "src/bend/study.hpp"
#include "src/config/config_error.hpp"
#include "tools/common/cli.hpp"
#include "tools/common/plot.hpp"

namespace {

using namespace pcnl;
using bend::Vec3;

const char* kUsage = R"(pcnl-bend — how thin tools bend in tissue, and how the robot compensates

usage:
  pcnl-bend forward [--tool KEY] [--depth D] [--angle A] [--offset O] [--tip-force F]
                    [--pivot] [--scale K] [--json]
  pcnl-bend study   [--tools KEY,KEY] [--out DIR] [--pareto] [--no-plot] [--json]

forward: the tool inserted D (default 80 mm) through the skin along the entry direction, tilted
  by A (default 0 deg, within +-45 deg), its pivot O (default 0 mm, within +-20 mm) beside the
  puncture point, with an extra lateral tip force F (default 0 N, within +-10 N); prints the
  tip deflection, the entry stretch and strain energy, and the peak bending stress.
  Units: a bare D or O is millimetres, a bare A degrees, a bare F newtons; each may carry a
  suffix: 80mm, 0.08m, 5deg, 0.087rad, 1.5N. --depth-mm, --angle-deg, --offset-mm and
  --tip-force-n are the older names of the same options. The text is in mm, deg, N, mJ and
  MPa; --json is SI, each key naming its unit (depth_m, angle_rad, offset_m, tip_force_n,
  tip_deflection_m, tip_m, entry_stretch_m, entry_energy_j, peak_stress_pa, yield_pa, ei_n_m2).
study: for each tool (default: every tool of the config), a straight and a curved (radius
  250 mm) path from 10 to 90 mm deep through the layered tissue; the tip error per waypoint
  without compensation (the rigid-tool pose), with compensation, and with compensation against
  a plant whose tissue stiffness is off by -50 % and +50 %; a table of mean, RMS and max error
  (mm) and, under --out (default out/bend), errors.png and shapes.png; --json is SI per run
  (mean_m, rms_m, max_m, solve_mean_s, solve_max_s). --pareto uses the multi-objective
  compensation (NSGA-II per waypoint; slower) instead of the fast solve.

options:
  --config FILE   bending config (default bending.toml by the search order below)
  --tool KEY      a tool of the config (default: the first)
  --scale K       multiply the tissue stiffness (forward)
  --pivot         the skin as a hard pivot instead of a spring (forward)
  -h, --help      this text

exit status: 0 ok, 2 bad usage or config.

examples:
  pcnl-bend forward --tool needle --depth 80 --offset 2
  pcnl-bend forward --tool needle --depth 0.08m --angle 5deg
  pcnl-bend forward --tool nephroscope --offset-mm 2 --json
  pcnl-bend study
  pcnl-bend study --tools needle --pareto --out /tmp/bend
)";

constexpr double kMm = 1e-3;

bend::EntryFrame entry_frame() {
  bend::EntryFrame e;
  e.puncture = Vec3(0.200, 0.0, 0.140);  // the phantom's opening, robot base frame
  e.skin_normal = Vec3::UnitZ();
  e.direction = -Vec3::UnitZ();
  e.u1 = Vec3::UnitX();
  return e;
}

const bend::ToolParams& tool_of(const bend::BendConfig& c, const std::string& key) {
  const bend::ToolParams* t = c.find_tool(key);
  if (!t) throw cli::UsageError("--tool: no tool \"" + key + "\" in " + c.file + " (it has " + c.tool_keys() + ")");
  return *t;
}

/// `--name` (or its older name `--name-mm` / `--name-deg` / `--name-n`) in SI.
double quantity(const cli::Args& a, const std::string& name, cli::Dim dim, double fallback_si, cli::Range range) {
  const char* old = dim == cli::Dim::length ? "-mm" : dim == cli::Dim::angle ? "-deg" : "-n";
  return a.quantity_or(name, name + old, dim, fallback_si, range);
}

int forward(const cli::Args& a, const bend::BendConfig& cfg) {
  const bend::ToolParams& tool = tool_of(cfg, a.value_or("tool", cfg.tools.front().key));
  bend::TissueParams tissue = cfg.tissue;
  tissue.pivot = tissue.pivot || a.flag("pivot");
  tissue.stiffness_scale = a.number_or("scale", 1.0);
  if (!(tissue.stiffness_scale >= 0 && tissue.stiffness_scale <= 100)) throw cli::UsageError("--scale: expected 0 to 100");
  const double depth = quantity(a, "depth", cli::Dim::length, 80 * kMm, {0.0, tool.length * (1 - 1e-9)});
  const double angle = quantity(a, "angle", cli::Dim::angle, 0.0, {-kin::deg_to_rad(45), kin::deg_to_rad(45)});
  const double offset = quantity(a, "offset", cli::Dim::length, 0.0, {-20 * kMm, 20 * kMm});
  const double force = quantity(a, "tip-force", cli::Dim::force, 0.0, {-10.0, 10.0});
  const bend::BeamModel m(tool, tissue, cfg.elements);
  const bend::Compensator comp(m, entry_frame(), cfg.compensation);
  bend::BasePose p;
  p.alpha = angle, p.depth = depth, p.o1 = offset;
  bend::BeamCase c = comp.make_case(p, nullptr, 0);
  c.tip_force = bend::Vec2(force, 0);
  const bend::BeamResult r = m.solve(c);
  if (a.flag("json")) {
    // SI throughout, the unit in each key (issue 17 point 7); the text below is for people.
    cli::JsonObject o;
    o.field("tool", tool.name).field("ei_n_m2", tool.ei()).field("depth_m", r.depth).field("angle_rad", angle);
    o.field("offset_m", offset).field("tip_force_n", force).field("pivot", tissue.pivot);
    o.field("tip_deflection_m", r.tip_deflection.norm()).vec("tip_deflection_xy_m", r.tip_deflection).vec("tip_m", r.tip);
    o.field("entry_stretch_m", r.entry_stretch).field("entry_energy_j", r.entry_energy);
    o.field("peak_stress_pa", r.peak_stress).field("yield_pa", tool.yield_stress).field("ok", r.ok);
    std::printf("%s\n", o.str().c_str());
  } else {
    std::printf("%s (EI %.4f N·m², %d elements), %.1f mm inserted, tilt %.1f°, pivot offset %.1f mm, tip force %.2f N%s\n",
                tool.name.c_str(), tool.ei(), cfg.elements, r.depth / kMm, kin::rad_to_deg(angle), offset / kMm, force,
                tissue.pivot ? ", skin as a pivot" : "");
    std::printf("  tip deflection   %8.3f mm  (%.3f, %.3f)\n", r.tip_deflection.norm() / kMm, r.tip_deflection.x() / kMm,
                r.tip_deflection.y() / kMm);
    std::printf("  entry stretch    %8.3f mm  strain energy %.4f mJ\n", r.entry_stretch / kMm, r.entry_energy * 1e3);
    std::printf("  peak stress      %8.1f MPa (yield %.0f MPa)\n", r.peak_stress / 1e6, tool.yield_stress / 1e6);
  }
  return r.ok ? 0 : 2;
}

int plot(const std::vector<bend::StudyRun>& runs, const std::string& dir, const bend::EntryFrame& e) {
  cli::Plot plot("pcnl-bend", "tools/pcnl-bend/plot_study.py");
  if (!plot.available()) return 2;
  {
    std::ofstream err(plot.data_file("errors.csv")), sh(plot.data_file("shapes.csv"));
    err << "tool,path,case,depth_mm,error_mm\n";
    sh << "tool,path,case,shape,lateral_mm,depth_mm\n";
    for (const bend::StudyRun& r : runs) {
      const std::string cs = r.compensated ? "compensated (plant " + r.plant + ")" : "uncompensated";
      for (std::size_t i = 0; i < r.error.size(); ++i) {
        err << r.tool << ',' << r.path << ',' << cs << ',' << cli::num(r.depth[i] / kMm) << ',' << cli::num(r.error[i] / kMm)
            << '\n';
      }
      if (r.plant != "nominal") continue;
      for (std::size_t k = 0; k < r.shapes.size(); ++k) {
        for (const Vec3& p : r.shapes[k]) {
          const Vec3 v = p - e.puncture;
          sh << r.tool << ',' << r.path << ',' << cs << ',' << k << ',' << cli::num(v.dot(e.u1) / kMm) << ','
             << cli::num(v.dot(e.direction) / kMm) << '\n';
        }
      }
    }
  }
  if (plot.run({plot.data_dir(), dir}) != cli::Plot::Outcome::drawn) return 2;
  std::printf("wrote %s/errors.png and %s/shapes.png\n", dir.c_str(), dir.c_str());
  return 0;
}

int study(const cli::Args& a, const bend::BendConfig& cfg) {
  std::vector<std::string> keys;
  for (const std::string& k : cli::split_csv(a.value_or("tools", ""))) {
    if (!k.empty()) keys.push_back(k);
  }
  if (keys.empty()) {
    for (const bend::NamedTool& t : cfg.tools) keys.push_back(t.key);
  }
  const bend::EntryFrame e = entry_frame();
  std::vector<bend::StudyRun> runs;
  const bool json = a.flag("json");
  for (const std::string& key : keys) {
    const bend::BeamModel m(tool_of(cfg, key), cfg.tissue, cfg.elements);
    for (const auto& [pname, radius] : {std::pair<const char*, double>{"straight", 0.0}, {"curved R250", 0.25}}) {
      const std::vector<Vec3> path = bend::study_path(e, 0.010, 0.090, 0.002, radius);
      for (int k = 0; k < 4; ++k) {
        bend::StudyOptions o;
        o.compensate = k > 0;
        o.plant_scale = k == 2 ? 0.5 : k == 3 ? 1.5 : 1.0;
        o.pareto = a.flag("pareto");
        o.clock_ns = [] {
          return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
              .count();
        };
        bend::StudyRun r = bend::simulate(m, e, cfg.compensation, path, o);
        r.path = pname;
        r.tool = key;
        if (!json)
          std::fprintf(stderr, "  %s, %s path, %s ...\n", key.c_str(), pname,
                       o.compensate ? ("compensated (plant " + r.plant + ")").c_str() : "uncompensated");
        runs.push_back(std::move(r));
      }
    }
  }
  if (json) {
    std::string out = "{\"runs\":[";
    for (std::size_t i = 0; i < runs.size(); ++i) {
      const bend::StudyRun& r = runs[i];
      cli::JsonObject o;
      o.field("tool", r.tool).field("path", r.path).field("compensated", r.compensated).field("plant", r.plant);
      o.field("mean_m", r.mean).field("rms_m", r.rms).field("max_m", r.max).field("unusable", r.unusable);
      o.field("solve_mean_s", r.solve_us_mean * 1e-6).field("solve_max_s", r.solve_us_max * 1e-6);
      out += (i ? "," : "") + o.str();
    }
    std::printf("%s]}\n", out.c_str());
  } else {
    std::printf("\nTracking error of the tip, waypoints every 2 mm from 10 to 90 mm deep (%s, %d elements, %s entry):\n\n",
                cfg.file.c_str(), cfg.elements, cfg.tissue.pivot ? "pivot" : "spring");
    std::printf("  %-12s %-12s %-30s %8s %8s %8s  %s\n", "tool", "path", "", "mean mm", "RMS mm", "max mm",
                "solve us (mean/max)");
    for (const bend::StudyRun& r : runs) {
      const std::string cs = r.compensated ? "compensated (plant " + r.plant + ")" : "uncompensated";
      char us[48] = "";
      if (r.compensated) std::snprintf(us, sizeof us, "%.0f / %.0f", r.solve_us_mean, r.solve_us_max);
      std::printf("  %-12s %-12s %-30s %8.3f %8.3f %8.3f  %s%s\n", r.tool.c_str(), r.path.c_str(), cs.c_str(), r.mean / kMm,
                  r.rms / kMm, r.max / kMm, us, r.unusable ? (" (" + std::to_string(r.unusable) + " not usable)").c_str() : "");
    }
  }
  if (a.flag("no-plot")) return 0;
  const std::string dir = a.value_or("out", "out/bend");
  cli::make_directories(dir);
  return plot(runs, dir, e);
}

}  // namespace

int main(int argc, char** argv) {
  return pcnl::cli::run_main("pcnl-bend", pcnl::cli::with_config_help(kUsage).c_str(), argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    const std::vector<std::string> valued = {"config", "tool",      "tools",     "depth-mm",    "angle-deg", "depth", "angle",
                                             "offset", "offset-mm", "tip-force", "tip-force-n", "scale",     "out"};
    const std::vector<std::string> flags = {"pivot", "json", "pareto", "no-plot"};
    if (cmd != "forward" && cmd != "study") throw cli::UsageError("unknown subcommand '" + cmd + "'; expected forward or study");
    const cli::Args args(argc, argv, 2, valued, flags);
    const bend::BendConfig cfg = bend::load_bend_config(cli::config_file("pcnl-bend", args, "config", "bending.toml"));
    return cmd == "forward" ? forward(args, cfg) : study(args, cfg);
  });
}
