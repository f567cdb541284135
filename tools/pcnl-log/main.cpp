// pcnl-log: read a controller's telemetry log — a summary, or CSV for plotting and analysis.
#include <algorithm>
#include <bit>
#include <cstdio>
#include <fstream>
#include <string>
#include <vector>

#include <cstdlib>
#include <filesystem>
#include "fsm/states.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/reg/registration_file.hpp"
#include "src/telemetry/record.hpp"
#include "src/telemetry/report.hpp"
#include "tools/common/cli.hpp"
#include "tools/common/plot.hpp"

namespace {

// The fatal path's last record (telemetry::kFatal), if the log has one: "SIGSEGV (signal 11)",
// "assertion 12"; "" otherwise.
std::string fatal_cause(const std::vector<pcnl::telemetry::TickRecord>& r) {
  for (auto it = r.rbegin(); it != r.rend(); ++it) {
    if (!(it->flags & pcnl::telemetry::kFatal)) continue;
    const std::uint32_t c = it->tick_ns;
    if (c >= pcnl::telemetry::kFatalAssertion) return "assertion " + std::to_string(c - pcnl::telemetry::kFatalAssertion);
    const char* name = c == 11  ? "SIGSEGV"
                       : c == 7 ? "SIGBUS"
                       : c == 8 ? "SIGFPE"
                       : c == 4 ? "SIGILL"
                       : c == 6 ? "SIGABRT"
                                : "signal";
    return std::string(name) + " (signal " + std::to_string(c) + ")";
  }
  return "";
}

using namespace pcnl;

const char* kUsage = R"(pcnl-log — read a pcnld telemetry log (one record per control tick)

usage:
  pcnl-log info LOG [--json]          records, duration, phases, interlock trips (by name), the
                                      last state, how it ends
  pcnl-log events LOG [--json]        the events in time order, one a line: time [s since the
                                      log opened], kind, text — interlock trips with what they
                                      measured and their limit, state changes, the latch
                                      cleared, Fault, devices up/down with the reason, console
                                      commands with the peer and the reply, the configs and
                                      plans loaded with their FNV-1a 64 hashes, events lost;
                                      --json: one object per line (t_s, kind, text, and per
                                      kind interlock, value_si, limit_si, index, from, to, …)
  pcnl-log csv  LOG [--out FILE.csv]  one CSV row per tick (to stdout without --out); state,
                                      phase and interlocks by name ("Fault/EStop",
                                      "estop_chain|safety_node_fault"), the numbers at the end
                                      (state_id, interlock_mask)
  pcnl-log report LOG [--path PATH --scenario SCENARIO [--registration FILE] | --stone-mm X,Y,Z]
                      [--route FILE.csv] [--plot DIR [--safety FILE]]
                                      the per-phase report: time, tip travel, tip error,
                                      RCM deviation, path deviation, guidance force, depth,
                                      trips; the closest approach to the stone; with --plot,
                                      PNGs of the tip against the planned route (pcnld
                                      --route-out) over the scenario's anatomy, the forces,
                                      the RCM deviation and the phase timeline, each limit
                                      drawn from the safety config (--safety, default
                                      config/safety.toml, the file config/box.toml names);
                                      a scenario and path in the image frame are drawn and
                                      measured in the base frame through --registration (the
                                      registration file of the run's setup, its scenario hash
                                      checked against SCENARIO's)

Units: --stone-mm is in millimetres in the robot base frame (within +-1000 mm); a value may
carry a suffix instead (120mm, 0.12m). The report prints mm, s and N. The CSV is SI (tick_us
in µs), every figure's column naming its unit: t_s, tick_us, q1_rad..q6_rad (measured),
qc1_rad..qc6_rad (commanded), tip_x_m, target_x_m, device_x_m (the Falcon's handle), f_x_n
(guidance force), rcm_deviation_m, tip_error_m, path_deviation_m, depth_m. info --json is SI
too (duration_s, max_tick_s).

Log versions: 2 (ticks and events, pcnld from issue 18 on) and 1 (ticks only: no events,
trips counted from the tick records' interlock masks); a newer version is refused by number.

A log that ends in a torn record (the controller was killed mid-write) reads cleanly up to it;
a record with a bad checksum or sequence ends the read there. Both are reported on stderr.

exit status: 0 clean, 1 read up to a torn or corrupt record, 2 bad usage or not a log.

examples:
  pcnl-log info out/run.log
  pcnl-log events out/run.log
  pcnl-log csv out/run.log --out out/run.csv
  pcnl-log report out/run/procedure.log --path out/run/plan/path.toml \
      --scenario config/scenarios/phantom.toml --route out/run/route.csv --plot out/run
)";

/// T_base←image of a registration file made for `scen` (its scenario hash checked).
reg::Rigid base_from_image(const std::string& file, const plan::Scenario& scen) {
  const reg::RegistrationRecord r = reg::load_registration(file);
  if (r.scenario_hash != scen.hash)
    throw std::runtime_error(file + ": scenario_hash " + plan::hash_hex(r.scenario_hash) + " is not " + scen.file + "'s (" +
                             plan::hash_hex(scen.hash) + "): a registration for another scenario");
  return r.base_from_image;
}

const char* end_name(telemetry::LogEnd e) {
  return e == telemetry::LogEnd::clean ? "clean" : e == telemetry::LogEnd::torn_tail ? "torn_tail" : "corrupt";
}

int info(const telemetry::LogContents& c, const std::string& file, bool json) {
  const auto& r = c.records;
  const double secs = r.empty() ? 0.0 : static_cast<double>(r.back().t_ns - r.front().t_ns) * 1e-9;
  int phase_changes = 0, trips = 0;
  std::uint32_t tripped = 0;
  double max_tick_us = 0;
  for (std::size_t i = 1; i < r.size(); ++i) {
    phase_changes += r[i].phase != r[i - 1].phase;
    const std::uint32_t fresh = r[i].interlocks & ~r[i - 1].interlocks;
    if (c.events.empty()) trips += std::popcount(fresh), tripped |= fresh;  // a log without events: each newly latched bit
    if (!(r[i].flags & telemetry::kFatal)) max_tick_us = std::max(max_tick_us, r[i].tick_ns * 1e-3);
  }
  for (const telemetry::EventRecord& e : c.events) {  // each trip event is one interlock tripping, as status counts
    if (e.kind != telemetry::EventKind::trip) continue;
    ++trips;
    tripped |= std::uint32_t{1} << (e.subject & 31);
  }
  const std::string fatal = fatal_cause(r);
  const std::string last = r.empty() ? "none" : fsm::state_path_of_id(r.back().state);
  const std::string names = telemetry::interlock_names(tripped);
  if (json) {
    cli::JsonObject o;
    o.field("file", file).field("records", static_cast<int>(r.size())).field("duration_s", secs);
    o.field("phase_changes", phase_changes).field("interlock_trips", trips).field("tripped", names);
    o.field("last_state", last).field("max_tick_s", max_tick_us * 1e-6);
    o.field("end", end_name(c.end)).field("problem", c.problem).field("fatal", fatal);
    std::printf("%s\n", o.str().c_str());
  } else {
    std::printf("%s: %zu records over %.3f s, %d phase changes, %d interlock trips, longest tick %.1f us, ends %s\n",
                file.c_str(), r.size(), secs, phase_changes, trips, max_tick_us, end_name(c.end));
    std::printf("  last state %s; interlocks tripped: %s\n", last.c_str(), names.empty() ? "none" : names.c_str());
    if (!fatal.empty())
      std::printf("  ended by the fatal path: %s (the devices were stopped, then pcnld exited)\n", fatal.c_str());
  }
  return 0;
}

// The events in time order (the writer drains the tick's and the other threads' events in turns).
int events(const telemetry::LogContents& c, bool json) {
  std::vector<telemetry::EventRecord> ev = c.events;
  std::stable_sort(ev.begin(), ev.end(), [](const auto& a, const auto& b) { return a.t_ns < b.t_ns; });
  if (c.version < 2 && !json) std::printf("(a version %u log: it holds no events)\n", c.version);
  for (const telemetry::EventRecord& e : ev) {
    if (json) {
      std::printf("%s\n", telemetry::event_json(e, c.start_ns, &fsm::state_path_of_id).c_str());
      continue;
    }
    std::printf("%10.3f  %-13s  %s\n", static_cast<double>(e.t_ns - c.start_ns) * 1e-9,
                telemetry::event_kind_name(static_cast<std::uint8_t>(e.kind)), telemetry::event_text(e).c_str());
  }
  return 0;
}

void write_csv(std::FILE* f, const std::vector<telemetry::TickRecord>& records) {
  std::fprintf(f, "%s\n", telemetry::csv_header().c_str());
  for (const telemetry::TickRecord& r : records) std::fprintf(f, "%s\n", telemetry::csv_row(r, &fsm::state_path_of_id).c_str());
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run_main("pcnl-log", kUsage, argc, argv, [&]() -> int {
    const std::string cmd = argv[1];
    if (cmd != "info" && cmd != "events" && cmd != "csv" && cmd != "report")
      throw cli::UsageError("unknown subcommand '" + cmd + "'; expected info, events, csv or report");
    if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) throw cli::UsageError(cmd + ": LOG is required");
    const cli::Args args(argc, argv, 3, {"out", "stone-mm", "route", "plot", "path", "scenario", "safety", "registration"}, {"json"});
    const std::string file = argv[2];
    const telemetry::LogContents c = telemetry::read_log(file);
    if (cmd == "info") {
      info(c, file, args.flag("json"));
    } else if (cmd == "events") {
      events(c, args.flag("json"));
    } else if (cmd == "report") {
      double stone[3];
      // The stone in the base frame: bare numbers are mm, or with a suffix (120mm, 0.12m).
      const auto st = args.value("stone-mm");
      if (st) {
        const std::vector<double> v = args.quantities("stone-mm", 3, cli::Dim::length, {-1.0, 1.0}, "X,Y,Z");
        for (int i = 0; i < 3; ++i) stone[i] = v[i];
      }
      bool have_stone = st.has_value();
      if (const auto pf = args.value("path")) {
        const auto sc = args.value("scenario");
        if (!sc) throw cli::UsageError("--path needs --scenario (the path is checked against its anatomy)");
        const plan::Scenario scen = plan::load_scenario(*sc);
        const plan::PlannedPath path = plan::load_path_file(*pf, scen);
        kin::Vec3 s(path.control.back()[0], path.control.back()[1], path.control.back()[2]);
        if (const auto rf = args.value("registration")) s = base_from_image(*rf, scen)(s);
        for (int i = 0; i < 3; ++i) stone[i] = s[i];
        have_stone = true;
      } else if (args.value("registration")) {
        throw cli::UsageError("--registration needs --path and --scenario (it maps the image-frame plan into the base frame)");
      }
      const telemetry::RunReport rep = telemetry::run_report(c.records, have_stone ? stone : nullptr);
      std::fputs(telemetry::format_report(rep, &fsm::state_path_of_id).c_str(), stdout);
      std::fflush(stdout);
      if (const auto dir = args.value("plot")) {
        std::filesystem::create_directories(*dir);
        const std::string csv = (std::filesystem::path(*dir) / "ticks.csv").string();
        std::FILE* f = std::fopen(csv.c_str(), "w");
        if (!f) throw std::runtime_error(csv + ": cannot write");
        write_csv(f, c.records);
        std::fclose(f);
        std::vector<std::string> plot_args = {csv, *dir};
        if (const auto route = args.value("route")) plot_args.insert(plot_args.end(), {"--route", *route});
        if (const auto sc = args.value("scenario")) plot_args.insert(plot_args.end(), {"--scenario", *sc});
        if (const auto rf = args.value("registration")) plot_args.insert(plot_args.end(), {"--registration", *rf});
        plot_args.insert(plot_args.end(), {"--safety", args.value_or("safety", "config/safety.toml")});  // the limit lines
        if (have_stone) {
          char b[96];
          std::snprintf(b, sizeof b, "%.3f,%.3f,%.3f", stone[0] * 1e3, stone[1] * 1e3, stone[2] * 1e3);
          plot_args.insert(plot_args.end(), {"--stone", b});
        }
        cli::Plot("pcnl-log", "tools/pcnl-log/plot_run.py").run(plot_args);  // says on stderr what went wrong
      }
    } else {
      const auto out = args.value("out");
      std::FILE* f = out ? std::fopen(out->c_str(), "w") : stdout;
      if (!f) throw std::runtime_error(*out + ": cannot write");
      write_csv(f, c.records);
      if (out) {
        std::fclose(f);
        std::printf("wrote %s (%zu rows)\n", out->c_str(), c.records.size());
      }
    }
    if (c.end != telemetry::LogEnd::clean) {
      std::fprintf(stderr, "pcnl-log: %s: %s; read %zu records up to it\n", file.c_str(), c.problem.c_str(), c.records.size());
      return 1;
    }
    return 0;
  });
}
