#include "tools/pcnl-register/predict_cmd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <optional>

#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/paired_point.hpp"
#include "src/reg/registration_limits.hpp"
#include "tools/common/plot.hpp"
#include "tools/pcnl-register/csv_input.hpp"
#include "tools/pcnl-register/report.hpp"
#include "tools/pcnl-register/scenario_input.hpp"

namespace pcnl::register_tool {

namespace {

using reg::Vec3;

constexpr const char* kTool = "pcnl-register";
constexpr double kMm = 1e-3;

reg::Points columns(const std::vector<Vec3>& p, const std::vector<int>& pick) {
  reg::Points x(3, static_cast<Eigen::Index>(pick.size()));
  for (std::size_t k = 0; k < pick.size(); ++k) x.col(static_cast<Eigen::Index>(k)) = p[static_cast<std::size_t>(pick[k])];
  return x;
}

/// The worst eq. 46 over the targets (not the entries) for the fiducials `pick` [m].
double worst_over_targets(const std::vector<Vec3>& fid, const std::vector<int>& pick, const NamedTargets& t, double fle) {
  const reg::FiducialGeometry g = reg::fiducial_geometry(columns(fid, pick));
  double worst = 0.0;
  for (Eigen::Index k = 0; k < t.set.points.cols(); ++k) {
    if (!t.entry[static_cast<std::size_t>(k)]) worst = std::max(worst, reg::predicted_tre(g, t.set.points.col(k), fle));
  }
  return worst;
}

/// K of the candidates, greedily: the three with the least worst TRE (exhaustive: ≤ 560 triples
/// of 16), then one at a time the one that lowers it most (first in file order on a tie). Eq. 46
/// is +inf for collinear picks, so those never win.
std::vector<int> choose(const std::vector<Vec3>& fid, int k, const NamedTargets& t, double fle) {
  const int n = static_cast<int>(fid.size());
  std::vector<int> best;
  double best_tre = std::numeric_limits<double>::infinity();
  for (int a = 0; a < n; ++a)
    for (int b = a + 1; b < n; ++b)
      for (int c = b + 1; c < n; ++c) {
        const double w = worst_over_targets(fid, {a, b, c}, t, fle);
        if (w < best_tre || best.empty()) best_tre = w, best = {a, b, c};
      }
  while (static_cast<int>(best.size()) < k) {
    int add = -1;
    double add_tre = std::numeric_limits<double>::infinity();
    for (int c = 0; c < n; ++c) {
      if (std::find(best.begin(), best.end(), c) != best.end()) continue;
      std::vector<int> trial = best;
      trial.push_back(c);
      const double w = worst_over_targets(fid, trial, t, fle);
      if (add < 0 || w < add_tre) add = c, add_tre = w;
    }
    best.push_back(add);
  }
  std::sort(best.begin(), best.end());
  return best;
}

struct Prediction {
  std::vector<std::string> cand_names;  ///< the fit fiducials, file order
  std::vector<Vec3> cand;               ///< [m]
  std::vector<int> used;                ///< indices into cand
  reg::FiducialGeometry geometry;
  std::vector<double> tre;  ///< [m] per target/entry point
  int worst = -1;           ///< over targets and entries
  double worst_target = 0.0, worst_target_all = 0.0;  ///< [m] over the targets: the fiducials used, all candidates
  reg::PairedPointResult check;  ///< register_points on the noise-free touches: configuration and TRE guard
  std::optional<PathTre> path;
};

int plot(const Prediction& p, const plan::Scenario& s, const NamedTargets& t, double fle, const reg::RegistrationLimits& lim,
         bool accepted, const std::string& dir) {
  cli::Plot pl(kTool, "tools/pcnl-register/plot_register.py");
  if (!pl.available()) return 2;
  {
    std::ofstream f(pl.data_file("predict_fiducials.csv"));
    f << "name,x_mm,y_mm,z_mm,role,used\n";
    for (const plan::Fiducial& d : s.fiducials) {
      const auto it = std::find(p.cand_names.begin(), p.cand_names.end(), d.name);
      const bool used = it != p.cand_names.end() &&
                        std::find(p.used.begin(), p.used.end(), static_cast<int>(it - p.cand_names.begin())) != p.used.end();
      f << d.name << ',' << cli::num(d.position.x() * 1e3) << ',' << cli::num(d.position.y() * 1e3) << ','
        << cli::num(d.position.z() * 1e3) << ',' << plan::name(d.role) << ',' << (used ? 1 : 0) << '\n';
    }
    std::ofstream o(pl.data_file("predict_points.csv"));
    o << "index,name,kind,x_mm,y_mm,z_mm,tre_mm\n";
    for (Eigen::Index k = 0; k < t.set.points.cols(); ++k) {
      const Vec3 x = t.set.points.col(k);
      o << k << ',' << t.names[static_cast<std::size_t>(k)] << ',' << (t.entry[static_cast<std::size_t>(k)] ? "entry" : "target") << ','
        << cli::num(x.x() * 1e3) << ',' << cli::num(x.y() * 1e3) << ',' << cli::num(x.z() * 1e3) << ','
        << cli::num(p.tre[static_cast<std::size_t>(k)] * 1e3) << '\n';
    }
    std::ofstream sm(pl.data_file("predict_summary.csv"));
    sm << "fle_mm,max_tre_mm,status,fiducials,candidates\n"
       << cli::num(fle * 1e3) << ',' << cli::num(lim.max_predicted_tre * 1e3) << ',' << (accepted ? "accepted" : "refused") << ','
       << p.used.size() << ',' << p.cand.size() << '\n';
    // Two planes through each target (x–y and x–z of the scenario frame) spanning every fiducial,
    // the targets and entries with a margin.
    Vec3 lo = t.set.points.col(0), hi = lo;
    for (const plan::Fiducial& d : s.fiducials) lo = lo.cwiseMin(d.position), hi = hi.cwiseMax(d.position);
    for (Eigen::Index k = 0; k < t.set.points.cols(); ++k) lo = lo.cwiseMin(t.set.points.col(k)), hi = hi.cwiseMax(t.set.points.col(k));
    const Vec3 pad = 0.15 * (hi - lo) + Vec3::Constant(10 * kMm);
    lo -= pad, hi += pad;
    std::ofstream m(pl.data_file("predict_map.csv"));
    m << "index,plane,a_mm,b_mm,tre_mm\n";
    constexpr int kCells = 80;
    const int planes[2][2] = {{0, 1}, {0, 2}};
    for (Eigen::Index k = 0; k < t.set.points.cols(); ++k) {
      if (t.entry[static_cast<std::size_t>(k)]) continue;
      for (int pn = 0; pn < 2; ++pn) {
        const int ia = planes[pn][0], ib = planes[pn][1];
        for (int i = 0; i <= kCells; ++i)
          for (int j = 0; j <= kCells; ++j) {
            Vec3 q = t.set.points.col(k);
            q[ia] = lo[ia] + (hi[ia] - lo[ia]) * i / kCells;
            q[ib] = lo[ib] + (hi[ib] - lo[ib]) * j / kCells;
            m << k << ',' << (pn == 0 ? "xy" : "xz") << ',' << cli::num(q[ia] * 1e3) << ',' << cli::num(q[ib] * 1e3) << ','
              << cli::num(reg::predicted_tre(p.geometry, q, fle) * 1e3) << '\n';
          }
      }
    }
    if (p.path) {
      std::ofstream pa(pl.data_file("predict_path.csv"));
      pa << "s_mm,x_mm,y_mm,z_mm,tre_mm\n";
      for (std::size_t i = 0; i < p.path->points.size(); ++i) {
        const Vec3& x = p.path->points[i];
        pa << cli::num(p.path->s[i] * 1e3) << ',' << cli::num(x.x() * 1e3) << ',' << cli::num(x.y() * 1e3) << ','
           << cli::num(x.z() * 1e3) << ',' << cli::num(p.path->tre[i] * 1e3) << '\n';
      }
    }
  }
  if (pl.run({"predict", pl.data_dir(), dir}) != cli::Plot::Outcome::drawn) return 2;
  std::fprintf(stderr, "%s: wrote %s/predict_tre_target*.png%s\n", kTool, dir.c_str(), p.path ? " and predict_tre_path.png" : "");
  return 0;
}

}  // namespace

int predict_cmd(const cli::Args& a) {
  const auto scenario_file = a.value("scenario");
  if (!scenario_file) throw cli::UsageError("predict: expected --scenario S.toml");
  // The arguments first (a bad one is named before any file is looked for), then the files.
  const double fle_arg = a.quantity_or("fle-mm", cli::Dim::length, -1.0, {0.0, 10 * kMm});
  const long k_arg = whole_option(a, "choose", 0, 1, reg::kMaxFiducials);
  reg::RegistrationLimits lim = reg::load_registration_limits(cli::config_file(kTool, a, "config", "registration.toml"));
  if (fle_arg >= 0.0) lim.fle_assumed = fle_arg;
  const double fle = lim.fle_assumed;
  const plan::Scenario s = plan::load_scenario(*scenario_file);
  std::optional<plan::PlannedPath> path;
  if (a.value("path")) path = plan::load_path_file(*a.value("path"), s);

  Prediction p;
  for (const plan::Fiducial& f : s.fiducials) {
    if (f.role == plan::Fiducial::Role::fit) p.cand_names.push_back(f.name), p.cand.push_back(f.position);
  }
  const int n = static_cast<int>(p.cand.size());
  if (n == 0) throw InputError(*scenario_file + ": expected [[fiducial]] tables with role \"fit\", found none");
  const int lo_k = lim.min_fiducials;  // ≥ 4 (the loader)
  if (k_arg && (k_arg < lo_k || k_arg > n)) {
    throw cli::UsageError("--choose: expected a value in [" + std::to_string(lo_k) + ", " + std::to_string(n) +
                          "] (min_fiducials to the scenario's fit fiducials), found " + std::to_string(k_arg));
  }
  if (!k_arg && n > reg::kMaxFiducials) {
    throw cli::UsageError("predict: the scenario has " + std::to_string(n) + " fit fiducials, the registration takes at most " +
                          std::to_string(reg::kMaxFiducials) + ": --choose K");
  }
  NamedTargets t;
  scenario_targets(s, true, t);
  if (t.set.points.cols() == 0) throw InputError(*scenario_file + ": expected targets or entries, found none");
  if (k_arg) {
    p.used = choose(p.cand, static_cast<int>(k_arg), t, fle);
  } else {
    for (int i = 0; i < n; ++i) p.used.push_back(i);
  }
  std::vector<int> all(static_cast<std::size_t>(std::min(n, reg::kMaxFiducials)));
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  p.worst_target = worst_over_targets(p.cand, p.used, t, fle);
  p.worst_target_all = worst_over_targets(p.cand, all, t, fle);
  reg::FiducialSet set;
  set.image = columns(p.cand, p.used);
  set.robot = set.image;  // noise-free touches: the configuration and TRE checks alone decide
  std::vector<std::string> used_names;
  for (int i : p.used) used_names.push_back(p.cand_names[static_cast<std::size_t>(i)]);
  for (std::size_t i = 0; i < used_names.size(); ++i) set.names[i] = used_names[i];
  p.check = reg::register_points(set, t.set, lim);
  p.geometry = reg::fiducial_geometry(set.image);
  for (Eigen::Index k = 0; k < t.set.points.cols(); ++k) {
    p.tre.push_back(reg::predicted_tre(p.geometry, t.set.points.col(k), fle));
    if (p.worst < 0 || p.tre.back() > p.tre[static_cast<std::size_t>(p.worst)]) p.worst = static_cast<int>(k);
  }
  if (path) p.path = path_tre(p.geometry, fle, path->control);

  bool accepted = p.check.status != reg::RegStatus::refused;
  std::string reason = accepted ? "" : p.check.reason.data();
  if (accepted && p.tre[static_cast<std::size_t>(p.worst)] > lim.max_predicted_tre) {  // the entries (register_points had them too)
    accepted = false;
    reason = "predicted TRE " + mm(p.tre[static_cast<std::size_t>(p.worst)]) + " mm at " + t.names[static_cast<std::size_t>(p.worst)] +
             " > max_predicted_tre_mm " + mm(lim.max_predicted_tre, 2);
  }
  if (accepted && p.path && p.path->max() > lim.max_predicted_tre) {
    accepted = false;
    reason = "predicted TRE " + mm(p.path->max()) + " mm at " + mm(p.path->s[static_cast<std::size_t>(p.path->worst)], 1) +
             " mm along the path > max_predicted_tre_mm " + mm(lim.max_predicted_tre, 2);
  }
  const std::string warning = p.check.status == reg::RegStatus::warning ? p.check.reason.data() : "";

  if (a.flag("json")) {
    Json j;
    j.str("status", accepted ? "accepted" : "refused").raw("reason", accepted ? "null" : Json::quote(reason));
    j.raw("warning", warning.empty() ? "null" : Json::quote(warning)).str("check", reg::reg_check_name(p.check.check));
    j.num("fle_mm", fle * 1e3).num("max_predicted_tre_mm", lim.max_predicted_tre * 1e3);
    std::vector<std::string> cn, un;
    for (const std::string& c : p.cand_names) cn.push_back(Json::quote(c));
    for (const std::string& c : used_names) un.push_back(Json::quote(c));
    j.raw("candidates", Json::list(cn)).raw("fiducials", Json::list(un)).boolean("chosen", k_arg != 0);
    Json tre, kind;
    for (std::size_t k = 0; k < p.tre.size(); ++k) {
      tre.num(t.names[k], p.tre[k] * 1e3);
      kind.str(t.names[k], t.entry[k] ? "entry" : "target");
    }
    j.raw("predicted_tre_mm", tre.text()).raw("kind", kind.text());
    j.num("worst_tre_mm", p.tre[static_cast<std::size_t>(p.worst)] * 1e3).str("worst_at", t.names[static_cast<std::size_t>(p.worst)]);
    j.num("worst_target_tre_mm", p.worst_target * 1e3).num("all_fit_worst_target_tre_mm", p.worst_target_all * 1e3);
    j.num("tre_centroid_mm", reg::predicted_tre(p.geometry, p.geometry.centroid, fle) * 1e3);
    j.boolean("coplanar", p.check.coplanar);
    if (p.path) {
      Json q;
      q.integer("samples", static_cast<long>(p.path->tre.size())).num("length_mm", p.path->s.back() * 1e3);
      q.num("max_predicted_tre_mm", p.path->max() * 1e3).num("at_s_mm", p.path->s[static_cast<std::size_t>(p.path->worst)] * 1e3);
      q.raw("at_mm", Json::mm3(p.path->points[static_cast<std::size_t>(p.path->worst)]));
      j.raw("path", q.text());
    } else {
      j.null("path");
    }
    std::printf("%s\n", j.text().c_str());
  } else {
    std::printf("predicted TRE (Fitzpatrick, West & Maurer 1998, eq. 46): scenario %s, FLE %s mm, %zu of %d fit fiducials%s\n",
                scenario_file->c_str(), mm(fle).c_str(), p.used.size(), n,
                k_arg ? " (chosen greedily)" : "");
    std::printf("  status        %s\n", accepted ? "accepted" : ("REFUSED: " + reason).c_str());
    if (!warning.empty()) std::printf("  warning       %s\n", warning.c_str());
    std::string names;
    for (const std::string& u : used_names) names += (names.empty() ? "" : ", ") + u;
    std::printf("  fiducials     %s\n", names.c_str());
    for (std::size_t k = 0; k < p.tre.size(); ++k) {
      std::printf("  %-7s %-24s %8s mm%s\n", t.entry[k] ? "entry" : "target", t.names[k].c_str(), mm(p.tre[k]).c_str(),
                  static_cast<int>(k) == p.worst ? "  <- worst" : "");
    }
    if (k_arg) {
      std::printf("  worst over the targets %s mm with these %zu, %s mm with all %d fit fiducials\n", mm(p.worst_target).c_str(),
                  p.used.size(), mm(p.worst_target_all).c_str(), n);
    }
    if (p.path) {
      std::printf("  along the path: max %s mm at %s mm of %s mm (limit %s)\n", mm(p.path->max()).c_str(),
                  mm(p.path->s[static_cast<std::size_t>(p.path->worst)], 1).c_str(), mm(p.path->s.back(), 1).c_str(),
                  mm(lim.max_predicted_tre, 2).c_str());
    }
  }
  const std::string dir = plot_dir(a);
  if (!dir.empty() && plot(p, s, t, fle, lim, accepted, dir) != 0) return 2;
  return accepted ? 0 : 1;
}

}  // namespace pcnl::register_tool
