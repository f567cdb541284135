#include "tools/pcnld/preflight.hpp"

#include <filesystem>
#include <memory>
#include <optional>

#include "hal/box.hpp"
#include "hal/clock.hpp"
#include "hal/rt/host_checks.hpp"
#include "src/bend/bend_config.hpp"
#include "src/config/robot_config.hpp"
#include "src/config/format_text.hpp"
#include "src/field/field_config.hpp"
#include "src/field/field_file.hpp"
#include "src/plan/planner.hpp"
#include "src/plan/scenario.hpp"
#include "src/safety/box_rules.hpp"
#include "src/safety/safety_config.hpp"
#include "tools/common/cli.hpp"
#include "tools/pcnld/sha256.hpp"

namespace pcnl::pcnld {

namespace {

std::string ms(double s) { return config::format_text("%.3f ms", s * 1e3); }

// "FILE sha256 HEX", or "FILE (sha256: why)".
std::string file_and_hash(const std::string& file) {
  std::string hex, why;
  return file + (sha256_file(file, hex, why) ? " sha256 " + hex : " (sha256: " + why + ")");
}

// A file's refusal: the loader's message (naming the file, once), then its hash if it reads.
std::string refusal(const std::string& file, const std::string& what) {
  std::string hex, why;
  const std::string msg = what.rfind(file, 0) == 0 ? what : file + ": " + what;
  return msg + (sha256_file(file, hex, why) ? " (sha256 " + hex + ")" : "");
}

// The rows of the files the box config names, each loaded by its own loader; the safety
// limits (with the box's tick budget) for the latency row, when they loaded.
class ConfigRows {
 public:
  ConfigRows(const config::BoxConfig& cfg, std::vector<CheckRow>& rows) : cfg_(cfg), rows_(rows) {}

  std::optional<safety::SafetyLimits> run() {
    check("config robot", cfg_.robot, [&] {
      const config::RobotConfig r = config::load_robot_config(cfg_.robot);
      if (!r.find_limits(cfg_.limits))
        throw std::runtime_error("no joint-limit set \"" + cfg_.limits + "\" (box.limits; it has " + r.limit_names() + ")");
      return "joint limits \"" + cfg_.limits + "\"";
    });
    std::optional<safety::SafetyLimits> limits;
    check("config safety", cfg_.safety, [&] {
      limits = safety::load_safety_limits(cfg_.safety);
      const double file_budget = limits->tick_budget;
      const bool box = safety::apply_tick_budget(*limits, cfg_.loop.tick_budget);
      return config::format_text("tick budget %s%s", ms(limits->tick_budget).c_str(),
                    box ? config::format_text(" (loop.tick_budget_ms; the file says %s)", ms(file_budget).c_str()).c_str() : "");
    });
    check("config bending", cfg_.bending, [&] {
      const bend::BendConfig b = bend::load_bend_config(cfg_.bending);
      if (!b.find_tool(cfg_.phases.tool))
        throw std::runtime_error("no tool \"" + cfg_.phases.tool + "\" (phases.tool; it has " + b.tool_keys() + ")");
      return "tool \"" + cfg_.phases.tool + "\"";
    });
    std::optional<plan::Scenario> scenario;
    check("config scenario", cfg_.scenario, [&] {
      scenario = plan::load_scenario(cfg_.scenario);
      return "\"" + scenario->name + "\", scenario hash " + plan::hash_hex(scenario->hash);
    });
    check("config path", cfg_.path, [&] {
      if (!scenario) throw std::runtime_error("not checked: the scenario did not load");
      const plan::PlannedPath p = plan::load_path_file(cfg_.path, *scenario);
      return config::format_text("candidate #%d %s -> %s; its scenario hash %s matches", p.candidate, p.entry.c_str(), p.target.c_str(),
                    p.scenario_hash.c_str());
    });
    check("config field", cfg_.field, [&] {
      const field::FieldGrid g = field::load_field(cfg_.field);
      const std::string fc = (std::filesystem::path(cfg_.file).parent_path() / "field.toml").string();
      field::load_field_config(fc);
      (void)g;
      return "loaded; its [load] checks from " + file_and_hash(fc);
    });
    return limits;
  }

 private:
  // One row: "" (none configured) passes; a loader's exception fails the row with its text.
  template <typename Load>
  void check(const char* name, const std::string& file, Load load) {
    if (file.empty()) {
      rows_.push_back({name, Verdict::pass, "none configured"});
      return;
    }
    try {
      const std::string what = load();
      rows_.push_back({name, Verdict::pass, file_and_hash(file) + "; " + what});
    } catch (const std::exception& e) {
      rows_.push_back({name, Verdict::fail, refusal(file, e.what())});
    }
  }

  const config::BoxConfig& cfg_;
  std::vector<CheckRow>& rows_;
};

struct DeviceEntry {
  hal::Device* d;
  const char* what;
};

// One device up (configure, activate) and back to its safe state (deactivate, cleanup).
CheckRow device_row(const DeviceEntry& e, hal::World& world, const std::string& backend) {
  const hal::SteadyClock wall;
  const std::int64_t t0 = wall.now_ns();
  CheckRow row{std::string("device ") + e.what, Verdict::pass, ""};
  if (e.d->configure() != hal::HalStatus::ok || e.d->activate() != hal::HalStatus::ok) {
    row.verdict = Verdict::fail;
    row.detail = std::string("did not come up: ") + e.d->last_error();
  } else {
    world.settle();
    const double up = static_cast<double>(wall.now_ns() - t0) * 1e-9;
    if (e.d->deactivate() != hal::HalStatus::ok) {
      row.verdict = Verdict::fail;
      row.detail = config::format_text("up in %.2f s, then not back to its safe state: %s", up, e.d->last_error());
    } else {
      row.detail = config::format_text("up in %.2f s, back down to its safe state", up);
    }
  }
  e.d->cleanup();
  row.detail += " (" + backend + ")";
  return row;
}

void device_rows(const config::BoxConfig& cfg, std::vector<CheckRow>& rows) {
  const char* names[] = {"arm", "haptic", "safety node"};
  hal::Box box;
  try {
    box = hal::make_box(cfg);
  } catch (const std::exception& e) {
    for (const char* n : names)
      rows.push_back({std::string("device ") + n, Verdict::fail, std::string("not built: ") + e.what()});
    return;
  }
  const DeviceEntry devices[] = {{box.arm.get(), names[0]}, {box.haptic.get(), names[1]}, {box.node.get(), names[2]}};
  for (const DeviceEntry& d : devices) {
    std::string backend;
    for (const std::string& b : box.backends)
      if (b.rfind(std::string(d.what) + ": ", 0) == 0) backend = b.substr(std::string(d.what).size() + 2);
    rows.push_back(device_row(d, *box.world, backend));
  }
}

void clock_rows(std::vector<CheckRow>& rows) {
  const hal::ClockCheck c = hal::check_monotonic_clock(200'000);
  // The loop's deadlines are a period apart (0.25 ms at the fastest): a coarse clock cannot
  // pace them.
  rows.push_back({"clock resolution", c.resolution <= 1e-6 ? Verdict::pass : Verdict::fail,
                  config::format_text("CLOCK_MONOTONIC resolution %.0f ns (at most 1000 ns expected)", c.resolution * 1e9)});
  rows.push_back({"clock steady", c.backward == 0 ? Verdict::pass : Verdict::fail,
                  config::format_text("%llu back-to-back reads of CLOCK_MONOTONIC, %llu stepped back, largest gap %s",
                         static_cast<unsigned long long>(c.reads), static_cast<unsigned long long>(c.backward),
                         ms(c.largest_step).c_str())});
}

// The rights the loop asks for, applied to this thread (the latency is measured on it after).
void rights_rows(const config::LoopConfig& loop, bool required, std::vector<CheckRow>& rows) {
  const Verdict missing = required ? Verdict::fail : Verdict::warn;
  const auto right = [&](const std::string& name, const hal::RightCheck& c) {
    rows.push_back({name, c.granted ? Verdict::pass : missing, c.detail});
  };
  right("rt SCHED_FIFO", hal::check_fifo(loop.priority));
  right("rt mlockall", hal::check_memory_lock(loop.lock_memory));
  const hal::RightCheck pin = hal::check_pinning(loop.cpu);
  const hal::CpuIsolation iso = hal::cpu_isolation(loop.cpu);
  std::string d = pin.detail;
  if (loop.cpu >= 0)
    d += iso.readable ? config::format_text("; %s (/sys/devices/system/cpu/isolated: \"%s\")", iso.isolated ? "isolated" : "not isolated",
                               iso.list.c_str())
                      : "; /sys/devices/system/cpu/isolated unreadable";
  rows.push_back({"rt cpu", pin.granted && iso.isolated ? Verdict::pass : missing, d});
  const hal::KernelRealtime k = hal::kernel_realtime();
  rows.push_back({"rt kernel", k.rt ? Verdict::pass : missing, (k.rt ? "PREEMPT_RT: " : "not PREEMPT_RT: ") + k.evidence});
}

CheckRow latency_row(double period, double budget, double seconds) {
  const hal::LatencySummary s = hal::measure_wakeup_latency(period, seconds);
  return {"latency", s.max <= budget ? Verdict::pass : Verdict::fail,
          config::format_text("%.1f s of %llu deadlines %s apart: wake-up late by median %s, p99 %s, p99.9 %s, max %s; tick budget %s; "
                 "overruns (woke after the next deadline) %llu",
                 seconds, static_cast<unsigned long long>(s.ticks), ms(period).c_str(), ms(s.median).c_str(), ms(s.p99).c_str(),
                 ms(s.p999).c_str(), ms(s.max).c_str(), ms(budget).c_str(), static_cast<unsigned long long>(s.overruns))};
}

}  // namespace

const char* to_string(Verdict v) noexcept {
  switch (v) {
    case Verdict::pass: return "pass";
    case Verdict::warn: return "warn";
    case Verdict::fail: return "fail";
  }
  return "?";
}

Preflight run_preflight(const PreflightOptions& o) {
  Preflight p;
  std::optional<config::BoxConfig> cfg;
  try {
    cfg = o.load();
    p.rows.push_back({"config box", Verdict::pass, file_and_hash(o.config_file) + "; \"" + cfg->name + "\""});
  } catch (const cli::UsageError&) {
    throw;
  } catch (const std::exception& e) {
    p.rows.push_back({"config box", Verdict::fail, refusal(o.config_file, e.what())});
  }
  if (!cfg) {
    p.heading = "preflight of " + o.config_file + ": the box config did not load; only the host is checked";
    for (const char* r : {"config robot", "config safety", "config bending", "config scenario", "config path", "config field",
                          "device arm", "device haptic", "device safety node"})
      p.rows.push_back({r, Verdict::fail, "not checked: the box config did not load"});
    clock_rows(p.rows);
    for (const char* r : {"rt SCHED_FIFO", "rt mlockall", "rt cpu", "rt kernel", "latency"})
      p.rows.push_back({r, Verdict::fail, "not checked: the box config did not load"});
    return p;
  }
  const bool required = cfg->realtime_required();
  p.heading = config::format_text("preflight of \"%s\" (%s): %s", cfg->name.c_str(), o.config_file.c_str(),
                     required ? "a real device (not every device simulated), so a missing real-time right is a failure"
                              : "every device simulated, so a missing real-time right is a warning");
  const std::optional<safety::SafetyLimits> limits = ConfigRows(*cfg, p.rows).run();
  device_rows(*cfg, p.rows);
  clock_rows(p.rows);
  rights_rows(cfg->loop, required, p.rows);
  // Without the safety limits the budget is the period itself: a wake-up a period late misses a tick.
  p.rows.push_back(latency_row(cfg->loop.period, limits ? limits->tick_budget : cfg->loop.period, o.seconds));
  return p;
}

int print_preflight(const Preflight& p, std::FILE* out) {
  std::fprintf(out, "%s\n", p.heading.c_str());
  std::size_t width = 5;
  for (const CheckRow& r : p.rows) width = std::max(width, r.check.size());
  std::fprintf(out, "  %-*s  %-6s %s\n", static_cast<int>(width), "check", "result", "detail");
  int counts[3] = {0, 0, 0};
  for (const CheckRow& r : p.rows) {
    ++counts[static_cast<int>(r.verdict)];
    std::fprintf(out, "  %-*s  %-6s %s\n", static_cast<int>(width), r.check.c_str(), to_string(r.verdict), r.detail.c_str());
  }
  const int rc = counts[2] > 0 ? 1 : 0;
  std::fprintf(out, "preflight: %d pass, %d warn, %d fail: exit %d\n", counts[0], counts[1], counts[2], rc);
  return rc;
}

}  // namespace pcnl::pcnld
