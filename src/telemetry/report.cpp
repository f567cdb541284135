#include "src/telemetry/report.hpp"

#include <cmath>
#include <cstdio>

namespace pcnl::telemetry {

namespace {
double dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}
double norm(const std::array<double, 3>& a) { return std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }
// Procedure/Incision/Approach (record.hpp's state table): the arm's move from its home pose to
// the stand-off pose, off the route, whose deviation from the route measures nothing.
constexpr std::uint32_t kApproachState = 3;
}  // namespace

RunReport run_report(const std::vector<TickRecord>& r, const double* stone) {
  RunReport rep;
  rep.records = r.size();
  if (r.empty()) return rep;
  const std::int64_t t0 = r.front().t_ns;
  rep.seconds = static_cast<double>(r.back().t_ns - t0) * 1e-9;
  std::array<int, 5> tracked{}, inside{}, n{};  // n: samples on the route (path deviation)
  std::array<double, 5> rcm_sq{};
  rep.has_stone = stone != nullptr;
  rep.stone_closest = 1e300;
  bool seen_retraction = false;
  for (std::size_t i = 0; i < r.size(); ++i) {
    const TickRecord& x = r[i];
    PhaseFigures& p = rep.phase[x.phase < 5 ? x.phase : 0];
    const double t = static_cast<double>(x.t_ns - t0) * 1e-9;
    if (!p.present) p.present = true, p.start_s = t;
    p.seconds = t - p.start_s;
    const bool approach = x.state == kApproachState;
    if (approach) {
      if (!rep.approach.present) rep.approach.present = true, rep.approach.start_s = t;
      rep.approach.seconds = t - rep.approach.start_s;
      if (i > 0) rep.approach.travel += dist(x.tip, r[i - 1].tip);
    }
    if (i > 0) {
      p.travel += dist(x.tip, r[i - 1].tip);
      const std::uint32_t fresh = x.interlocks & ~r[i - 1].interlocks;
      if (fresh) ++p.trips, ++rep.trips, p.tripped |= fresh, rep.tripped |= fresh;
    }
    if (x.tip_error > 0 || (x.flags & kAutonomous)) {
      p.tip_error_mean += x.tip_error, p.tip_error_max = std::max(p.tip_error_max, x.tip_error);
      ++tracked[x.phase];
    }
    if (x.flags & kInside) {
      p.rcm_max = std::max(p.rcm_max, x.rcm_deviation);
      rcm_sq[x.phase] += x.rcm_deviation * x.rcm_deviation;
      ++inside[x.phase];
    }
    if (!approach) {  // from the route's start: the stand-off pose
      ++n[x.phase];
      p.path_dev_mean += x.path_deviation;
      p.path_dev_max = std::max(p.path_dev_max, x.path_deviation);
    }
    p.force_max = std::max(p.force_max, norm(x.force));
    p.depth_max = std::max(p.depth_max, x.depth);
    rep.tick_max_us = std::max(rep.tick_max_us, x.tick_ns * 1e-3);
    if (stone) {
      const std::array<double, 3> s{stone[0], stone[1], stone[2]};
      const double d = dist(x.tip, s);
      if (d < rep.stone_closest) rep.stone_closest = d, rep.stone_closest_t = t;
    }
    if (x.phase == 4) seen_retraction = true;
  }
  for (int k = 0; k < 5; ++k) {
    PhaseFigures& p = rep.phase[static_cast<std::size_t>(k)];
    if (tracked[static_cast<std::size_t>(k)]) p.tip_error_mean /= tracked[static_cast<std::size_t>(k)];
    if (inside[static_cast<std::size_t>(k)])
      p.rcm_rms = std::sqrt(rcm_sq[static_cast<std::size_t>(k)] / inside[static_cast<std::size_t>(k)]);
    if (n[static_cast<std::size_t>(k)]) p.path_dev_mean /= n[static_cast<std::size_t>(k)];
  }
  rep.last_state = r.back().state;
  rep.retracted = seen_retraction && !(r.back().flags & kInside) && r.back().depth < 0;
  if (!stone) rep.stone_closest = 0;
  return rep;
}

std::string format_report(const RunReport& rep, StateNames names) {
  std::string s;
  char b[256];
  std::snprintf(b, sizeof b, "%-11s %8s %9s %17s %15s %17s %8s %7s %6s\n", "phase", "time", "travel", "tip error", "RCM dev",
                "path dev", "force", "depth", "trips");
  s += b;
  std::snprintf(b, sizeof b, "%-11s %8s %9s %17s %15s %17s %8s %7s %6s\n", "", "s", "mm", "mean / max mm", "rms / max mm",
                "mean / max mm", "max N", "max mm", "");
  s += b;
  for (int k = 1; k < 5; ++k) {
    const PhaseFigures& p = rep.phase[static_cast<std::size_t>(k)];
    if (!p.present) {
      std::snprintf(b, sizeof b, "%-11s %8s\n", phase_name(static_cast<std::uint8_t>(k)), "—");
      s += b;
      continue;
    }
    std::snprintf(b, sizeof b, "%-11s %8.2f %9.1f %8.3f / %6.3f %7.3f / %5.3f %8.3f / %6.3f %8.2f %7.1f %6d\n",
                  phase_name(static_cast<std::uint8_t>(k)), p.seconds, p.travel * 1e3, p.tip_error_mean * 1e3,
                  p.tip_error_max * 1e3, p.rcm_rms * 1e3, p.rcm_max * 1e3, p.path_dev_mean * 1e3, p.path_dev_max * 1e3,
                  p.force_max, p.depth_max * 1e3, p.trips);
    s += b;
  }
  if (rep.approach.present) {
    std::snprintf(b, sizeof b,
                  "approach: %.2f s, %.1f mm travel from the home pose to the stand-off pose (part of incision; path "
                  "deviation is measured from the route's start)\n",
                  rep.approach.seconds, rep.approach.travel * 1e3);
    s += b;
  }
  std::snprintf(b, sizeof b, "run: %.2f s, %zu ticks, %d interlock trips, longest tick %.1f us\n", rep.seconds, rep.records,
                rep.trips, rep.tick_max_us);
  s += b;
  if (rep.tripped) s += "interlocks tripped: " + interlock_names(rep.tripped, ", ") + "\n";
  s += std::string("ends in: ") + names(rep.last_state) + "\n";
  if (rep.has_stone) {
    std::snprintf(b, sizeof b, "stone: closest approach %.2f mm at t = %.2f s\n", rep.stone_closest * 1e3, rep.stone_closest_t);
    s += b;
  }
  s += rep.retracted ? "retraction: the tool ended outside the body\n" : "retraction: the tool did not end outside the body\n";
  return s;
}

}  // namespace pcnl::telemetry
