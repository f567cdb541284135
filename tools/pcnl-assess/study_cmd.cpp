#include "tools/pcnl-assess/study_cmd.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include "src/assess/stats.hpp"
#include "tools/common/plot.hpp"
#include "tools/pcnl-assess/study.hpp"

namespace pcnl::assess::study {

namespace {

int int_option(const cli::Args& a, const char* key, int fallback, int lo, int hi, const char* extra = "") {
  const double v = a.number_or(key, fallback);
  if (!(v >= lo && v <= hi && v == std::floor(v))) {
    throw cli::UsageError("--" + std::string(key) + ": expected an integer from " + std::to_string(lo) + " to " +
                          std::to_string(hi) + extra);
  }
  return static_cast<int>(v);
}

LearningRates rates_option(const cli::Args& a) {
  LearningRates r;
  if (!a.value("rates")) return r;
  const std::vector<double> v = a.numbers("rates", 4, "KR,HAPTIC,USE,MOTOR (each 0 to 1)");
  for (double x : v) {
    if (!(x >= 0 && x <= 1)) throw cli::UsageError("--rates: expected KR,HAPTIC,USE,MOTOR each from 0 to 1");
  }
  r.kr = v[0], r.haptic = v[1], r.use = v[2], r.motor = v[3];
  return r;
}

std::string trial_label(int index, int trials) { return index == trials ? "retention" : std::to_string(index + 1); }

/// Pads to `width` display columns (the text may hold UTF-8 such as "±").
std::string pad(const std::string& s, std::size_t width) {
  std::size_t cols = 0;
  for (unsigned char c : s) cols += (c & 0xC0) != 0x80;
  return cols >= width ? s : std::string(width - cols, ' ') + s;
}

/// The column's SI values as "mean ± sd" in the table's unit.
std::string mean_sd(const std::vector<double>& v, const Column& c) {
  const Summary s = summarize(v);
  char b[64];
  std::snprintf(b, sizeof b, "%.*f ± %.*f", c.precision, s.mean * c.scale, c.precision, s.sd * c.scale);
  return b;
}

void print_table(const StudyResult& r) {
  const int n = r.options.trials;
  std::printf("\n%-9s %-9s", "group", "trial");
  for (const Column& c : columns()) std::printf(" %17s", c.label);
  std::printf("\n");
  for (int k = 0; k <= n; ++k) {
    if (k == n) std::printf("\n");
    for (Group g : {Group::guided, Group::unguided}) {
      std::printf("%-9s %-9s", name(g), trial_label(k, n).c_str());
      for (const Column& c : columns()) std::printf(" %s", pad(mean_sd(values(r, g, k, c), c), 17).c_str());
      std::printf("\n");
    }
  }
}

struct Comparison {
  std::string label;
  const Column* column;
  Summary guided, unguided;
  WelchResult welch;
  MannWhitneyResult mw;
};

std::vector<Comparison> compare(const StudyResult& r) {
  std::vector<Comparison> out;
  const int n = r.options.trials;
  for (int k : {n - 1, n}) {
    for (const Column& c : columns()) {
      const std::vector<double> g = values(r, Group::guided, k, c), u = values(r, Group::unguided, k, c);
      out.push_back({k == n ? "retention" : "training " + std::to_string(k + 1), &c, summarize(g), summarize(u), welch_t(g, u),
                     mann_whitney(g, u)});
    }
  }
  return out;
}

void print_comparisons(const std::vector<Comparison>& cs) {
  std::printf("\nGuided vs unguided (Welch's t, Hedges' g; Mann-Whitney U, rank-biserial r; two-sided p):\n\n");
  std::printf("%-12s %-14s %9s %9s %7s %6s %8s %7s %5s %8s %6s\n", "trial", "metric", "guided", "unguided", "t", "df", "p", "g",
              "U", "p(U)", "r");
  for (const Comparison& c : cs) {
    std::printf("%-12s %-14s %9.*f %9.*f", c.label.c_str(), c.column->label, c.column->precision, c.guided.mean * c.column->scale,
                c.column->precision, c.unguided.mean * c.column->scale);
    if (c.welch.valid) std::printf(" %7.2f %6.1f %8.2g %7.2f", c.welch.t, c.welch.df, c.welch.p, c.welch.hedges_g);
    else std::printf(" %7s %6s %8s %7s", "-", "-", "-", "-");
    std::printf(" %5.1f %8.2g %6.2f%s\n", c.mw.u, c.mw.p, c.mw.rank_biserial, c.mw.exact ? "" : " (normal approx.)");
  }
}

std::string json(const World& w, const StudyResult& r, const std::vector<Comparison>& cs, double world_s) {
  const int n = r.options.trials;
  cli::JsonObject top;
  top.field("novices", r.options.novices).field("trials", n).field("seed", static_cast<double>(r.options.seed));
  top.field("rate_kr", r.options.rates.kr).field("rate_haptic", r.options.rates.haptic).field("rate_use", r.options.rates.use);
  top.field("rate_motor", r.options.rates.motor).field("path_length_m", w.path_length());
  top.field("world_s", world_s).field("trials_s", r.seconds);
  for (const Column& c : columns()) {
    std::vector<double> v;
    for (const TrialOutcome& d : w.demonstrations()) v.push_back(c.get(d.metrics));
    top.field(std::string("expert_") + c.key, summarize(v).mean);
  }
  std::string out = top.str();
  out.pop_back();
  out += ",\"cells\":[";
  bool first = true;
  for (int k = 0; k <= n; ++k) {
    for (Group g : {Group::guided, Group::unguided}) {
      cli::JsonObject o;
      o.field("group", name(g)).field("trial", k + 1).field("retention", k == n);
      o.field("n", static_cast<int>(values(r, g, k, columns().front()).size()));
      for (const Column& c : columns()) {
        const Summary s = summarize(values(r, g, k, c));
        o.field(std::string(c.key) + "_mean", s.mean).field(std::string(c.key) + "_sd", s.sd);
      }
      out += (first ? "" : ",") + o.str();
      first = false;
    }
  }
  out += "],\"comparisons\":[";
  for (std::size_t i = 0; i < cs.size(); ++i) {
    const Comparison& c = cs[i];
    cli::JsonObject o;
    o.field("trial", c.label)
        .field("metric", c.column->key)
        .field("guided_mean", c.guided.mean)
        .field("unguided_mean", c.unguided.mean);
    o.field("welch_valid", c.welch.valid).field("welch_t", c.welch.t).field("welch_df", c.welch.df).field("welch_p", c.welch.p);
    o.field("hedges_g", c.welch.hedges_g).field("mw_u", c.mw.u).field("mw_p", c.mw.p).field("mw_exact", c.mw.exact);
    o.field("rank_biserial", c.mw.rank_biserial);
    out += (i ? "," : "") + o.str();
  }
  out += "],\"participants\":[";
  for (std::size_t i = 0; i < r.participants.size(); ++i) {
    const Participant& p = r.participants[i];
    cli::JsonObject o;
    o.field("id", p.id).field("group", name(p.group));
    for (const Column& c : columns()) {
      std::vector<double> v;
      for (const TrialOutcome& t : p.trials) v.push_back(c.get(t.metrics));
      o.array(c.key, v.data(), v.size());
    }
    out += (i ? "," : "") + o.str();
  }
  return out + "]}";
}

void write_plot_data(const World& w, const StudyResult& r, const std::string& tmp) {
  std::ofstream trials(tmp + "/trials.csv"), paths(tmp + "/paths.csv");
  trials << "id,group,trial,retention";
  for (const Column& c : columns()) trials << ',' << c.key;
  trials << '\n';
  for (const Participant& p : r.participants) {
    for (std::size_t k = 0; k < p.trials.size(); ++k) {
      trials << p.id << ',' << name(p.group) << ',' << k + 1 << ',' << (static_cast<int>(k) == r.options.trials ? 1 : 0);
      for (const Column& c : columns()) trials << ',' << cli::num(c.get(p.trials[k].metrics));
      trials << '\n';
    }
  }
  paths << "kind,trial,x_mm,y_mm,z_mm\n";
  auto put = [&](const std::string& kind, const std::string& trial, const std::vector<kin::Vec3>& pts) {
    for (const kin::Vec3& p : pts) {
      paths << kind << ',' << trial << ',' << cli::num(p.x() * 1e3) << ',' << cli::num(p.y() * 1e3) << ','
            << cli::num(p.z() * 1e3) << '\n';
    }
  };
  put("planned", "-", w.reference());
  for (const Participant& p : r.participants) {
    for (std::size_t k = 0; k < p.trials.size(); ++k) {
      if (p.trials[k].tip_path.empty()) continue;
      put(name(p.group), trial_label(static_cast<int>(k), r.options.trials), p.trials[k].tip_path);
    }
  }
}

int plot(const World& w, const StudyResult& r, const std::string& dir, const std::string& scenario_file) {
  // Plots are a bonus here: without matplotlib the table above is the result (status 0).
  cli::Plot plot("pcnl-assess", "tools/pcnl-assess/plot_study.py");
  if (!plot.available()) return 0;
  cli::make_directories(dir);
  write_plot_data(w, r, plot.data_dir());
  // the scenario: its anatomy, skin and entry under the example tip paths
  if (plot.run({plot.data_dir(), dir, "--scenario", scenario_file}) != cli::Plot::Outcome::drawn) return 1;
  std::fprintf(stderr, "wrote %s/learning_curves.png, %s/retention.png and %s/example_paths.png\n", dir.c_str(), dir.c_str(),
               dir.c_str());
  return 0;
}

}  // namespace

int study_command(const cli::Args& a) {
  StudyOptions o;
  o.novices = int_option(a, "novices", o.novices, 2, 200, " (even: half guided, half unguided)");
  if (o.novices % 2) throw cli::UsageError("--novices: expected an even number (half guided, half unguided)");
  o.trials = int_option(a, "trials", o.trials, 1, 50);
  o.seed = static_cast<std::uint64_t>(int_option(a, "seed", 1, 0, 2147483647));
  o.threads = int_option(a, "threads", 0, 0, 256);
  o.rates = rates_option(a);
  WorldOptions wo;
  wo.scenario_file = cli::config_file("pcnl-assess", a, "scenario", "scenarios/phantom.toml");
  wo.robot_file = cli::config_file("pcnl-assess", a, "robot", "meca500.toml");
  wo.field_file = cli::config_file("pcnl-assess", a, "field-config", "field.toml");
  wo.seed = o.seed;
  wo.threads = o.threads;
  const bool json_out = a.flag("json");

  const auto t0 = std::chrono::steady_clock::now();
  const World w(wo, [](const std::string& m) { std::fprintf(stderr, "pcnl-assess: %s\n", m.c_str()); });
  const double world_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::fprintf(stderr, "pcnl-assess: %d novices x %d trials + retention\n", o.novices, o.trials);
  const StudyResult r = run_study(w, o, [](int done, int total) {
    if (done % 8 == 0 || done == total) std::fprintf(stderr, "  trials %3d / %d\n", done, total);
  });
  const std::vector<Comparison> cs = compare(r);
  if (json_out) {
    std::printf("%s\n", json(w, r, cs, world_s).c_str());
  } else {
    const plan::Scenario& s = w.scenario();
    std::printf(
        "Simulated training study (%s): %d novices, %d guided / %d unguided, %d training trials + 1 retention "
        "trial without guidance, seed %llu\n",
        s.name.c_str(), o.novices, o.novices / 2, o.novices / 2, o.trials, static_cast<unsigned long long>(o.seed));
    std::printf(
        "  %s to %s, planned path %.1f mm; field from %zu expert demonstrations; learning rates kr %.2f, "
        "haptic %.2f, use %.2f, motor %.2f\n",
        s.entries.front().name.c_str(), s.targets.front().name.c_str(), w.path_length() * 1e3, w.demonstrations().size(),
        o.rates.kr, o.rates.haptic, o.rates.use, o.rates.motor);
    std::printf("  expert demonstrations:");
    for (const Column& c : columns()) {
      std::vector<double> v;
      for (const TrialOutcome& d : w.demonstrations()) v.push_back(c.get(d.metrics));
      std::printf("  %s %.*f", c.label, c.precision, summarize(v).mean * c.scale);
    }
    std::printf("\n");
    print_table(r);
    print_comparisons(cs);
    std::printf("\n(values: mean ± sd over the group; world %.1f s, trials %.1f s)\n", world_s, r.seconds);
  }
  if (a.flag("no-plot")) return 0;
  return plot(w, r, a.value_or("out", "out/assess"), wo.scenario_file);
}

}  // namespace pcnl::assess::study
