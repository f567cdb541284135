// pcnl-plan's plots: the data files the plotting script reads, then the script (tools/common/plot).
#include "tools/pcnl-plan/plots.hpp"

#include <cmath>
#include <fstream>

#include "src/safety/region_config.hpp"
#include "tools/common/cli.hpp"
#include "tools/common/plot.hpp"

namespace pcnl::plan_tool {

using plan::Vec3;
constexpr double kMm = 1e-3;  // [m] the plot files are in mm

/// Outlines of each structure in three orthographic views (the projection of a convex body is
/// traced by its support points in directions of the view plane), the candidate paths, the
/// front; then the plotting script.
int write_plan_plots(const plan::Scenario& s, const plan::PlanResult& r, int chosen, const std::array<int, 3>& marks,
                     const std::string& dir) {
  cli::Plot plot("pcnl-plan", "tools/pcnl-plan/plot_plan.py");
  if (!plot.available()) return 2;
  {
    std::ofstream o(plot.data_file("outlines.csv"));
    o << "structure,class,obstacle,view,a_mm,b_mm\n";
    const int views[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (const plan::Structure& st : s.structures) {
      if (st.imaged) continue;  // no convex outline: `pcnl-anatomy plot` draws the labelmap's slices
      for (int v = 0; v < 3; ++v) {
        for (int k = 0; k <= 96; ++k) {
          const double th = 2 * M_PI * k / 96;
          Vec3 d = Vec3::Zero();
          d[views[v][0]] = std::cos(th), d[views[v][1]] = std::sin(th);
          const Vec3 p = safety::support(st.region, d);
          o << st.name << ',' << plan::name(st.tissue) << ',' << (st.obstacle ? 1 : 0) << ',' << v << ','
            << cli::num(p[views[v][0]] / kMm) << ',' << cli::num(p[views[v][1]] / kMm) << '\n';
        }
      }
    }
    const plan::SkinPatch& k = s.skin;  // the skin patch's outline in each view
    for (int v = 0; v < 3; ++v) {
      for (int c = 0; c <= 4; ++c) {
        const double su = (c == 0 || c == 3 || c == 4) ? -1 : 1, sv = (c >= 2 && c <= 3) ? 1 : -1;
        const Vec3 p = k.center + su * k.half_u * k.u_axis + sv * k.half_v * k.v_axis;
        o << "skin patch,skin,0," << v << ',' << cli::num(p[views[v][0]] / kMm) << ',' << cli::num(p[views[v][1]] / kMm) << '\n';
      }
    }
    std::ofstream t(plot.data_file("targets.csv"));
    t << "name,kind,x_mm,y_mm,z_mm\n";
    for (const plan::Target& g : s.targets) {
      t << g.name << ',' << g.kind << ',' << cli::num(g.position.x() / kMm) << ',' << cli::num(g.position.y() / kMm) << ','
        << cli::num(g.position.z() / kMm) << '\n';
    }
    for (const plan::Entry& e : s.entries) {
      t << e.name << ",entry," << cli::num(e.position.x() / kMm) << ',' << cli::num(e.position.y() / kMm) << ','
        << cli::num(e.position.z() / kMm) << '\n';
    }
    std::ofstream p(plot.data_file("paths.csv"));
    p << "candidate,x_mm,y_mm,z_mm\n";
    std::ofstream f(plot.data_file("front.csv"));
    f << "candidate,smoothness_per_m,proximity_mm,entry_strain_mj,length_mm,closest_mm,mark\n";
    for (std::size_t i = 0; i < r.front.size(); ++i) {
      for (const Vec3& q : plan::sample_path(r.front[i].control, 80)) {
        p << i << ',' << cli::num(q.x() / kMm) << ',' << cli::num(q.y() / kMm) << ',' << cli::num(q.z() / kMm) << '\n';
      }
      const plan::PathMetrics& m = r.front[i].m;
      std::string mark = static_cast<int>(i) == chosen ? "chosen" : "";
      const char* names[3] = {"knee", "safest", "shortest"};
      for (int q = 0; q < 3; ++q) {
        if (marks[static_cast<std::size_t>(q)] == static_cast<int>(i)) mark += std::string(mark.empty() ? "" : "+") + names[q];
      }
      f << i << ',' << cli::num(m.bending_energy) << ',' << cli::num(m.proximity / kMm) << ',' << cli::num(m.entry_strain * 1e3)
        << ',' << cli::num(m.length / kMm) << ',' << cli::num(m.closest_approach / kMm) << ',' << mark << '\n';
    }
  }
  const std::string title = s.name + ": " + r.entry_name + " to " + r.target_name + " (" + std::to_string(r.front.size()) +
                            " Pareto paths, " + s.tool.name + ")";
  if (plot.run({plot.data_dir(), dir, "--title", title}) != cli::Plot::Outcome::drawn) return 2;
  std::printf("wrote %s/anatomy.png and %s/front.png\n", dir.c_str(), dir.c_str());
  return 0;
}

}  // namespace pcnl::plan_tool
