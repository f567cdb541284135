#include "tools/pcnl-register/montecarlo.hpp"

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <random>

#include "src/plan/scenario.hpp"
#include "src/reg/fiducial_sim.hpp"
#include "src/reg/paired_point.hpp"
#include "tools/common/plot.hpp"
#include "tools/pcnl-register/csv_input.hpp"
#include "tools/pcnl-register/report.hpp"
#include "tools/pcnl-register/scenario_input.hpp"

namespace pcnl::register_tool {

namespace {

using reg::Vec3;
using reg::sim::mm3;

constexpr const char* kTool = "pcnl-register";
constexpr double kTolerance = 0.20;  ///< relative, on every ratio
constexpr int kMaxSpread = 16;

/// A point where the TRE is compared: the unit test's (§3.4's target, two off-centre, as
/// test/unit/test_paired_point_montecarlo.cpp), or a scenario's targets and entries.
struct Point {
  std::string name;
  Vec3 r;  ///< [m] image frame
};

std::vector<Point> check_points() {
  std::vector<Point> p;
  for (const reg::sim::CheckPoint& c : reg::sim::check_points()) p.push_back({c.name, c.r});
  return p;
}

/// The spread layout's first `n` points [m]: the corners of a 120 × 100 × 60 mm box above the
/// target (z from −60 to 0 mm), ordered so that the first four form a tetrahedron, then face
/// centres and two edge midpoints up to 16.
reg::Points spread_layout(int n) {
  static const double kMm[kMaxSpread][3] = {
      {60, 50, 0},  {-60, -50, 0}, {-60, 50, -60}, {60, -50, -60}, {60, -50, 0}, {-60, 50, 0}, {-60, -50, -60}, {60, 50, -60},
      {60, 0, -30}, {-60, 0, -30}, {0, 50, -30},   {0, -50, -30},  {0, 0, 0},    {0, 0, -60},  {0, 50, 0},      {0, -50, -60}};
  reg::Points p(3, n);
  for (int k = 0; k < n; ++k) p.col(k) = mm3(kMm[k][0], kMm[k][1], kMm[k][2]);
  return p;
}

struct Layout {
  std::string name;
  reg::Points image;
  std::vector<Point> points;  ///< the first is "the target" of the FRE–TRE correlation
};

struct Outcome {
  std::vector<double> expected, observed;
  double fre_expected = 0.0, fre_observed = 0.0;
  double rho = 0.0;
  std::vector<double> fre, tre;  ///< [m] per trial; TRE at the target
};

/// Progress on stderr once a run has taken more than a second: one redrawn line on a terminal,
/// a line per 10 % in a log.
class Progress {
 public:
  explicit Progress(long total) : total_(total), start_(std::chrono::steady_clock::now()), tty_(isatty(2) != 0) {}
  void at(long done, const std::string& what) {
    if (done % 64 != 0 && done != total_) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (s < 1.0) return;
    const int pct = static_cast<int>(100 * done / total_);
    if (pct == last_ || (!tty_ && pct % 10 != 0)) return;
    last_ = pct;
    std::fprintf(stderr, tty_ ? "\r  montecarlo %3d %%  %-40s" : "  montecarlo %3d %%  %s\n", pct, what.c_str());
    shown_ = true;
  }
  ~Progress() {
    if (shown_ && tty_) std::fputc('\n', stderr);
  }
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

 private:
  long total_;
  std::chrono::steady_clock::time_point start_;
  bool tty_;
  int last_ = -1;
  bool shown_ = false;
};

Outcome simulate(const Layout& l, long trials, double fle, std::uint64_t seed, Progress& progress, long& done) {
  std::mt19937_64 rng(seed);
  const reg::FiducialGeometry g = reg::fiducial_geometry(l.image);
  Outcome o;
  const std::size_t points = l.points.size();
  std::vector<double> sum2(points, 0.0);
  double fre2 = 0.0;
  std::array<double, reg::kMaxFiducials> rk{};
  for (long t = 0; t < trials; ++t) {
    const reg::RigidTransform truth = reg::sim::random_pose(rng);
    const reg::FiducialSet f = reg::sim::touched(l.image, truth, fle, rng);
    const reg::RigidTransform est = reg::fit_rigid(f.image, f.robot);
    const double fre = reg::fiducial_residuals(est, f.image, f.robot, rk.data());
    fre2 += fre * fre;
    o.fre.push_back(fre);
    for (std::size_t i = 0; i < points; ++i) {
      const double e = reg::sim::error_at(est, truth, l.points[i].r);
      sum2[i] += e * e;
      if (i == 0) o.tre.push_back(e);
    }
    progress.at(++done, l.name);
  }
  const auto n = static_cast<double>(trials);
  for (std::size_t i = 0; i < points; ++i) {
    o.expected.push_back(reg::predicted_tre(g, l.points[i].r, fle));
    o.observed.push_back(std::sqrt(sum2[i] / n));
  }
  o.fre_expected = reg::expected_fre(static_cast<int>(l.image.cols()), fle);
  o.fre_observed = std::sqrt(fre2 / n);
  o.rho = reg::sim::pearson(o.fre, o.tre);
  return o;
}

/// A scenario's fit fiducials (image frame), its targets and then its entries: the registration
/// pcnld's Setup would make on it.
Layout scenario_layout(const std::string& file) {
  const plan::Scenario s = plan::load_scenario(file);
  std::vector<Vec3> fit;
  for (const plan::Fiducial& f : s.fiducials) {
    if (f.role == plan::Fiducial::Role::fit) fit.push_back(f.position);
  }
  if (fit.size() < 4) {
    throw InputError(file + ": expected at least 4 [[fiducial]] tables with role \"fit\", found " + std::to_string(fit.size()));
  }
  if (fit.size() > static_cast<std::size_t>(reg::kMaxFiducials)) {
    throw InputError(file + ": expected at most " + std::to_string(reg::kMaxFiducials) + " fit fiducials, found " +
                     std::to_string(fit.size()));
  }
  Layout l{"scenario", reg::Points(3, static_cast<Eigen::Index>(fit.size())), {}};
  for (std::size_t k = 0; k < fit.size(); ++k) l.image.col(static_cast<Eigen::Index>(k)) = fit[k];
  NamedTargets t;
  scenario_targets(s, true, t);
  if (t.set.points.cols() == 0) throw InputError(file + ": expected targets or entries, found none");
  for (Eigen::Index k = 0; k < t.set.points.cols(); ++k) {
    const auto i = static_cast<std::size_t>(k);
    l.points.push_back({std::string(t.entry[i] ? "entry " : "target ") + t.names[i], t.set.points.col(k)});
  }
  return l;
}

bool within(double ratio) { return std::abs(ratio - 1.0) <= kTolerance; }

/// |ρ| bound: 0.1 (the spec's), or 3 standard errors of a zero correlation (3/√trials) when wider.
double rho_bound(long trials) { return std::max(0.1, 3.0 / std::sqrt(static_cast<double>(trials))); }

int plot(const std::vector<Layout>& layouts, const std::vector<Outcome>& outcomes, const std::string& dir) {
  cli::Plot p(kTool, "tools/pcnl-register/plot_register.py");
  if (!p.available()) return 2;
  {
    std::ofstream s(p.data_file("mc_samples.csv"));
    s << "layout,trial,fre_mm,tre_mm\n";
    std::ofstream m(p.data_file("mc_summary.csv"));
    m << "layout,n,expected_tre_mm,observed_tre_mm,expected_fre_mm,observed_fre_mm,rho\n";
    for (std::size_t l = 0; l < layouts.size(); ++l) {
      const Outcome& o = outcomes[l];
      for (std::size_t t = 0; t < o.fre.size(); ++t) {
        s << layouts[l].name << ',' << t << ',' << cli::num(o.fre[t] * 1e3) << ',' << cli::num(o.tre[t] * 1e3) << '\n';
      }
      m << layouts[l].name << ',' << layouts[l].image.cols() << ',' << cli::num(o.expected[0] * 1e3) << ','
        << cli::num(o.observed[0] * 1e3) << ',' << cli::num(o.fre_expected * 1e3) << ',' << cli::num(o.fre_observed * 1e3) << ','
        << cli::num(o.rho) << '\n';
    }
  }
  if (p.run({"montecarlo", p.data_dir(), dir}) != cli::Plot::Outcome::drawn) return 2;
  std::fprintf(stderr, "%s: wrote %s/mc_tre_histogram.png and %s/mc_fre_tre.png\n", kTool, dir.c_str(), dir.c_str());
  return 0;
}

void print_text(const std::vector<Layout>& layouts, const std::vector<Outcome>& outcomes, long trials, double fle,
                unsigned long seed) {
  std::printf("Monte Carlo of paired-point registrations: %ld trials per layout, FLE %.2f mm, seed %lu\n", trials, fle * 1e3,
              seed);
  std::printf(
      "(a uniformly random true pose and isotropic touch noise per trial; agreement: ratio within %.0f %%, |rho| < %.2f)\n\n",
      kTolerance * 100, rho_bound(trials));
  std::printf("%-14s %-6s %-3s %-26s %12s %12s %7s  %s\n", "layout", "FLE mm", "N", "point", "expected mm", "observed mm",
              "ratio", "agrees");
  for (std::size_t l = 0; l < layouts.size(); ++l) {
    const Outcome& o = outcomes[l];
    const auto n = static_cast<int>(layouts[l].image.cols());
    const char* name = layouts[l].name.c_str();
    for (std::size_t i = 0; i < o.expected.size(); ++i) {
      const double ratio = o.observed[i] / o.expected[i];
      std::printf("%-14s %-6.2f %-3d %-26s %12.4f %12.4f %7.3f  %s\n", name, fle * 1e3, n, layouts[l].points[i].name.c_str(),
                  o.expected[i] * 1e3,
                  o.observed[i] * 1e3, ratio, within(ratio) ? "yes" : "NO");
    }
    const double fr = o.fre_observed / o.fre_expected;
    std::printf("%-14s %-6.2f %-3d %-26s %12.4f %12.4f %7.3f  %s\n", name, fle * 1e3, n, "RMS FRE vs sqrt(1-2/N)*FLE",
                o.fre_expected * 1e3, o.fre_observed * 1e3, fr, within(fr) ? "yes" : "NO");
    std::printf("%-14s %-6.2f %-3d %-26s %12s %12.3f %7s  %s\n", name, fle * 1e3, n, "rho(FRE, TRE at target)", "0", o.rho, "",
                std::abs(o.rho) < rho_bound(trials) ? "yes" : "NO");
  }
}

void print_json(const std::vector<Layout>& layouts, const std::vector<Outcome>& outcomes, long trials, double fle,
                unsigned long seed, bool agrees) {
  std::vector<std::string> ls;
  for (std::size_t l = 0; l < layouts.size(); ++l) {
    const Outcome& o = outcomes[l];
    std::vector<std::string> pts;
    for (std::size_t i = 0; i < o.expected.size(); ++i) {
      const double ratio = o.observed[i] / o.expected[i];
      Json j;
      j.str("point", layouts[l].points[i].name).raw("point_mm", Json::mm3(layouts[l].points[i].r));
      j.num("expected_mm", o.expected[i] * 1e3).num("observed_mm", o.observed[i] * 1e3).num("ratio", ratio);
      j.boolean("agrees", within(ratio));
      pts.push_back(j.text());
    }
    const double fr = o.fre_observed / o.fre_expected;
    Json fre;
    fre.num("expected_mm", o.fre_expected * 1e3).num("observed_mm", o.fre_observed * 1e3).num("ratio", fr);
    fre.boolean("agrees", within(fr));
    Json j;
    j.str("layout", layouts[l].name).integer("n", static_cast<long>(layouts[l].image.cols()));
    j.raw("tre", Json::list(pts)).raw("fre", fre.text());
    j.num("rho", o.rho).boolean("rho_agrees", std::abs(o.rho) < rho_bound(trials));
    ls.push_back(j.text());
  }
  Json j;
  j.str("status", agrees ? "agrees" : "disagrees").integer("trials", trials).num("fle_mm", fle * 1e3);
  j.integer("seed", static_cast<long>(seed)).num("tolerance", kTolerance).num("rho_bound", rho_bound(trials));
  j.raw("layouts", Json::list(ls));
  std::printf("%s\n", j.text().c_str());
}

}  // namespace

int montecarlo_cmd(const cli::Args& a) {
  const long trials = whole_option(a, "trials", 1000, 10, 10000000);
  const double fle = a.quantity_or("fle-mm", cli::Dim::length, 0.3e-3, {1e-6, 10e-3});
  const auto seed = static_cast<unsigned long>(whole_option(a, "seed", 1, 0, 0x7fffffffffffffffL));
  std::vector<Layout> layouts;
  if (const auto scenario = a.value("scenario")) {
    if (a.value("fiducials")) throw cli::UsageError("montecarlo: --fiducials and --scenario exclude each other");
    layouts.push_back(scenario_layout(*scenario));
  } else if (a.value("fiducials")) {
    const int n = static_cast<int>(whole_option(a, "fiducials", 6, 4, kMaxSpread));
    layouts.push_back({"spread N=" + std::to_string(n), spread_layout(n), check_points()});
  } else {
    layouts.push_back({"check layout", reg::sim::check_layout(), check_points()});
    for (const int n : {4, 6, 8}) layouts.push_back({"spread N=" + std::to_string(n), spread_layout(n), check_points()});
  }
  const std::string dir = plot_dir(a);  // made once the options have been read
  std::vector<Outcome> outcomes;
  Progress progress(trials * static_cast<long>(layouts.size()));
  long done = 0;
  for (std::size_t l = 0; l < layouts.size(); ++l) {
    outcomes.push_back(simulate(layouts[l], trials, fle, seed + l, progress, done));
  }
  bool agrees = true;
  for (const Outcome& o : outcomes) {
    for (std::size_t i = 0; i < o.expected.size(); ++i) agrees = agrees && within(o.observed[i] / o.expected[i]);
    agrees = agrees && within(o.fre_observed / o.fre_expected) && std::abs(o.rho) < rho_bound(trials);
  }
  if (a.flag("json")) {
    print_json(layouts, outcomes, trials, fle, seed, agrees);
  } else {
    print_text(layouts, outcomes, trials, fle, seed);
    std::printf("\n%s\n", agrees ? "every figure agrees with its prediction within 20 %"
                                 : "NOT every figure agrees with its prediction within 20 % (rows marked NO)");
  }
  if (!dir.empty() && plot(layouts, outcomes, dir) != 0) return 2;
  return agrees ? 0 : 1;
}

}  // namespace pcnl::register_tool
