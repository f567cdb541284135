#include "src/plan/planner.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "src/opt/hypervolume.hpp"
#include "src/plan/bspline.hpp"

namespace pcnl::plan {

namespace {

constexpr double kMm = 1e-3;
constexpr double kDeg = 3.14159265358979323846 / 180.0;

std::string num(double v) {
  std::ostringstream o;
  o.precision(17);
  o << v;
  std::string s = o.str();
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // TOML floats
  return s;
}

std::string vec_mm(const Vec3& v) { return "[" + num(v.x() / kMm) + ", " + num(v.y() / kMm) + ", " + num(v.z() / kMm) + "]"; }

std::string quoted(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\';
    o += c;
  }
  return o + "\"";
}

void write_candidate(std::ostream& o, const Scenario& s, const Candidate& c) {
  o << "control_points_mm = [";
  for (std::size_t i = 0; i < c.control.size(); ++i) o << (i ? ", " : "") << vec_mm(c.control[i]);
  o << "]\n";
  o << "smoothness_per_m = " << num(c.m.bending_energy) << "\n";
  o << "proximity_mm = " << num(c.m.proximity / kMm) << "\n";
  o << "entry_strain_mj = " << num(c.m.entry_strain * 1e3) << "\n";
  o << "length_mm = " << num(c.m.length / kMm) << "\n";
  o << "closest_approach_mm = " << num(c.m.closest_approach / kMm) << "\n";
  o << "closest_structure = "
    << quoted(c.m.closest_structure >= 0 ? s.structures[static_cast<std::size_t>(c.m.closest_structure)].name : "") << "\n";
  o << "max_curvature_per_m = " << num(c.m.max_curvature) << "\n";
  o << "entry_stretch_mm = " << num(c.m.entry_stretch / kMm) << "\n";
  o << "entry_angle_deg = " << num(c.m.entry_angle / kDeg) << "\n";
  o << "approach_angle_deg = " << num(c.m.approach_angle / kDeg) << "\n";
}

void write_header(std::ostream& o, const Scenario& s, const PlanResult& r, const char* what) {
  o << "# " << what << ", written by pcnl-plan. The scenario hash ties it to one anatomy: the\n"
    << "# controller refuses it against any other. Positions: robot base frame, mm.\n\n";
  o << "scenario = " << quoted(s.name) << "\n";
  o << "scenario_file = " << quoted(s.file) << "\n";
  o << "scenario_hash = " << quoted(hash_hex(s.hash)) << "\n";
  o << "entry = " << quoted(r.entry_name) << "\n";
  o << "target = " << quoted(r.target_name) << "\n";
  o << "tool = " << quoted(s.tool.name) << "\n";
}

void save(const std::string& file, const std::string& text) {
  std::ofstream f(file);
  if (!f) throw std::runtime_error(file + ": cannot write");
  f << text;
  if (!f.flush()) throw std::runtime_error(file + ": write failed");
}

}  // namespace

PlanResult plan(const Scenario& s, int entry, int target, const PlannerSettings& settings, int threads,
                const std::function<void(int, int)>& progress) {
  const PathProblem pp(s, entry, target, settings);
  opt::Nsga2Params prm;
  prm.population = settings.population;
  prm.generations = settings.generations;
  prm.seed = settings.seed;
  prm.threads = threads;
  prm.crossover_eta = 20.0;  // the spec's η_c
  prm.progress = progress;
  prm.seeds = {pp.straight()};
  const opt::Nsga2Result res = opt::nsga2(pp.problem(), prm);

  PlanResult out;
  out.entry_name = entry < 0 ? "free" : s.entries[static_cast<std::size_t>(entry)].name;
  out.target_name = s.targets[static_cast<std::size_t>(target)].name;
  out.evaluations = res.evaluations;
  out.generations = settings.generations;
  out.population = settings.population;
  for (const opt::Individual& ind : res.front) {
    bool dup = false;
    for (const Candidate& c : out.front) {
      bool same = true;
      for (int k = 0; k < kPathObjectives; ++k) same = same && std::abs(c.f[k] - ind.f[k]) <= 1e-12 * (1 + std::abs(c.f[k]));
      dup = dup || same;
    }
    if (dup) continue;
    Candidate c;
    c.x = ind.x;
    for (int k = 0; k < kPathObjectives; ++k) c.f[k] = ind.f[k];
    c.control = pp.control_points(ind.x.data());
    c.m = pp.metrics(ind.x.data());
    // The dense re-check is what a path file is held to at load (path_file.cpp): a candidate
    // feasible only on the sparse samples (κ between nodes) would be written and then refused.
    if (!c.m.feasible) continue;
    out.front.push_back(std::move(c));
  }
  if (out.front.empty() && !res.population.empty()) {
    const auto best =
        std::min_element(res.population.begin(), res.population.end(),
                         [](const opt::Individual& a, const opt::Individual& b) { return a.violation < b.violation; });
    double f[kPathObjectives];
    pp.evaluate(best->x.data(), f, out.least_violation.data());
  }
  std::sort(out.front.begin(), out.front.end(), [](const Candidate& a, const Candidate& b) { return a.m.length < b.m.length; });
  // Hypervolume of the normalised front: a scale-free figure of its spread and quality.
  if (!out.front.empty()) {
    std::array<double, kPathObjectives> lo, hi;
    lo.fill(1e300), hi.fill(-1e300);
    for (const Candidate& c : out.front) {
      for (int k = 0; k < kPathObjectives; ++k) lo[k] = std::min(lo[k], c.f[k]), hi[k] = std::max(hi[k], c.f[k]);
    }
    std::vector<std::vector<double>> pts;
    for (const Candidate& c : out.front) {
      std::vector<double> p(kPathObjectives);
      for (int k = 0; k < kPathObjectives; ++k)
        p[static_cast<std::size_t>(k)] = hi[k] > lo[k] ? (c.f[k] - lo[k]) / (hi[k] - lo[k]) : 0.0;
      pts.push_back(p);
    }
    out.hypervolume = opt::hypervolume(pts, std::vector<double>(kPathObjectives, 1.1));
  }
  return out;
}

int pick(const std::vector<Candidate>& front, PickMode mode, const std::array<double, kPathObjectives>& w, int index) {
  if (front.empty()) throw std::invalid_argument("no feasible candidate to choose from");
  const int n = static_cast<int>(front.size());
  if (mode == PickMode::index) {
    if (index < 0 || index >= n) {
      throw std::invalid_argument("index " + std::to_string(index) + ": expected 0 to " + std::to_string(n - 1));
    }
    return index;
  }
  std::array<double, kPathObjectives> lo, hi;
  lo.fill(1e300), hi.fill(-1e300);
  for (const Candidate& c : front) {
    for (int k = 0; k < kPathObjectives; ++k) lo[k] = std::min(lo[k], c.f[k]), hi[k] = std::max(hi[k], c.f[k]);
  }
  auto norm = [&](const Candidate& c, int k) { return hi[k] > lo[k] ? (c.f[k] - lo[k]) / (hi[k] - lo[k]) : 0.0; };
  if (mode == PickMode::weights) {
    double sum = 0;
    for (double v : w) {
      if (!(v >= 0) || !std::isfinite(v)) throw std::invalid_argument("weights: expected four numbers >= 0");
      sum += v;
    }
    if (!(sum > 0)) throw std::invalid_argument("weights: expected at least one weight > 0");
  }
  int best = 0;
  double best_v = 1e300;
  for (int i = 0; i < n; ++i) {
    const Candidate& c = front[static_cast<std::size_t>(i)];
    double v = 0;
    switch (mode) {
      case PickMode::knee:
        for (int k = 0; k < kPathObjectives; ++k) v += norm(c, k) * norm(c, k);
        break;
      case PickMode::weights:
        for (int k = 0; k < kPathObjectives; ++k) v += w[static_cast<std::size_t>(k)] * norm(c, k);
        break;
      case PickMode::safest: v = -c.m.closest_approach + 1e-9 * norm(c, 1); break;
      case PickMode::shortest: v = c.m.length; break;
      case PickMode::index: break;
    }
    if (v < best_v) best_v = v, best = i;
  }
  return best;
}

void write_path_file(const std::string& file, const Scenario& s, const PlanResult& r, int chosen, const std::string& pick_text) {
  if (chosen < 0 || chosen >= static_cast<int>(r.front.size())) throw std::invalid_argument("no such candidate");
  std::ostringstream o;
  write_header(o, s, r, "A planned access path");
  o << "pick = " << quoted(pick_text) << "\n";
  o << "candidate = " << chosen << "\n";
  write_candidate(o, s, r.front[static_cast<std::size_t>(chosen)]);
  save(file, o.str());
}

void write_pareto_file(const std::string& file, const Scenario& s, const PlanResult& r, int chosen) {
  std::ostringstream o;
  write_header(o, s, r, "The Pareto set of access paths");
  o << "population = " << r.population << "\n";
  o << "generations = " << r.generations << "\n";
  o << "evaluations = " << r.evaluations << "\n";
  o << "seconds = " << num(r.seconds) << "\n";
  o << "hypervolume_normalised = " << num(r.hypervolume) << "\n";
  o << "chosen = " << chosen << "\n";
  for (std::size_t i = 0; i < r.front.size(); ++i) {
    o << "\n[[candidate]]\nindex = " << i << "\n";
    write_candidate(o, s, r.front[i]);
  }
  save(file, o.str());
}

int first_unreachable(const kin::RcmIk& ik, const Vec3& entry, const std::vector<Vec3>& tips, std::string* why) {
  kin::Joints seed = kin::Joints::Zero();
  bool warm = false;
  for (std::size_t i = 0; i < tips.size(); ++i) {
    const Vec3& tip = tips[i];
    // Just under the skin the tool is on its entry axis; IK needs a non-zero depth.
    const kin::TwoPointTarget t = kin::TwoPointTarget::through_entry(tip, entry);
    if (t.depth < 1e-4) continue;
    kin::IkResult r = warm ? ik.solve(t, seed) : ik.solve_cold(t);
    if (!r.usable() && warm) r = ik.solve_cold(t);
    if (!r.usable()) {
      if (why) *why = std::string(kin::to_string(r.status)) + " (" + kin::to_string(r.reason) + ")";
      return static_cast<int>(i);
    }
    seed = r.q, warm = true;
  }
  return -1;
}

std::vector<Vec3> sample_path(const std::vector<Vec3>& control, int n) {
  const BSpline c(control);
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) out.push_back(c.point(n > 1 ? static_cast<double>(i) / (n - 1) : 0.0));
  return out;
}

}  // namespace pcnl::plan
