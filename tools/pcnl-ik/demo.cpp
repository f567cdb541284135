// `pcnl-ik demo`: the teleoperation IK as the 1 kHz loop will use it, on a scripted tip path
// through a fixed entry point: insert along the entry axis, sweep sideways about the RCM,
// come back, retract. Run for every limit set of the config, it shows the thesis's joint-limit
// experiment: the same path with the default and the narrowed (modified) joint 1.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <vector>

#include "tools/pcnl-ik/ik_tool.hpp"

namespace pcnl::tools {

namespace {

struct Waypoint {
  const char* segment;
  kin::Vec3 tip;
};

struct SegmentStats {
  const char* name = "";
  int ticks = 0, converged = 0, degraded = 0, unusable = 0;
  double max_tip_error = 0, max_rcm_error = 0, iterations = 0;
  int max_iterations = 0;
  double min_margin = 1e9;  ///< [rad] smallest distance of any joint to its limit
  double q1_min = 1e9, q1_max = -1e9;
  double max_solve_us = 0, solve_us = 0;
};

double limit_margin(const kin::Joints& q, const kin::JointLimits& lim) {
  return std::min((q - lim.lower).minCoeff(), (lim.upper - q).minCoeff());
}

}  // namespace

int IkTool::demo(const cli::Args& args) const {
  // Bare numbers are mm/s and mm (m/s and m under --m), or suffixed: 20mm/s, 0.02m/s, 80mm, 0.08m.
  const double speed = args.quantity_or("speed", "speed-mm-s", cli::Dim::velocity, 0.020, {1e-4, 0.5});
  const double rate = args.number_or("rate-hz", 1000.0);
  if (!(rate >= 10.0 && rate <= 100000.0)) throw cli::UsageError("--rate-hz: expected 10 to 100000");
  const double sweep = args.quantity_or("sweep", "sweep-mm", cli::Dim::length, 0.080, {0.0, 0.2});
  const double dt = 1.0 / rate;

  // The entry point with the shaft vertical; depths and sweep in the base frame [m].
  const kin::Vec3 entry(0.200, 0.000, 0.140);
  const kin::Vec3 down(0.0, 0.0, -1.0), side(0.0, 1.0, 0.0);
  const std::vector<Waypoint> path = {
      {"start", entry + 0.005 * down},
      {"insert", entry + 0.045 * down},
      {"sweep +y", entry + 0.045 * down + 0.5 * sweep * side},
      {"sweep -y", entry + 0.045 * down - sweep * side},
      {"centre", entry + 0.045 * down},
      {"retract", entry + 0.005 * down},
  };

  std::printf(
      "pcnl-ik demo: tip path through the entry point (%.0f, %.0f, %.0f) mm, %.0f mm/s, "
      "%.0f Hz; warm-started IK every tick\n",
      entry.x() * 1e3, entry.y() * 1e3, entry.z() * 1e3, speed * 1e3, rate);
  std::printf("config %s, tool length %.0f mm\n\n", cfg_.file.c_str(), cfg_.chain.tool.length * 1e3);

  for (const config::NamedLimits& set : cfg_.limit_sets) {
    const kin::RcmIk ik(cfg_.chain, set.limits, cfg_.ik);
    std::vector<SegmentStats> stats;
    kin::IkResult r = ik.solve_cold(kin::TwoPointTarget::through_entry(path[0].tip, entry));
    kin::Joints q = r.q;
    for (std::size_t w = 1; w < path.size(); ++w) {
      SegmentStats st;
      st.name = path[w].segment;
      const kin::Vec3 a = path[w - 1].tip, b = path[w].tip;
      const int ticks = std::max(1, static_cast<int>(std::ceil((b - a).norm() / (speed * dt))));
      for (int k = 1; k <= ticks; ++k) {
        const kin::Vec3 tip = a + (b - a) * (static_cast<double>(k) / ticks);
        const auto t0 = std::chrono::steady_clock::now();
        r = ik.solve(kin::TwoPointTarget::through_entry(tip, entry), q);
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
        if (r.usable()) q = r.q;  // hold the last good joints otherwise, as the loop will
        ++st.ticks;
        st.converged += r.status == kin::IkStatus::converged;
        st.degraded += r.status == kin::IkStatus::degraded;
        st.unusable += !r.usable();
        st.max_tip_error = std::max(st.max_tip_error, r.tip_error);
        st.max_rcm_error = std::max(st.max_rcm_error, r.rcm_error);
        st.iterations += r.iterations;
        st.max_iterations = std::max(st.max_iterations, r.iterations);
        st.min_margin = std::min(st.min_margin, limit_margin(r.q, set.limits));
        st.q1_min = std::min(st.q1_min, r.q[0]);
        st.q1_max = std::max(st.q1_max, r.q[0]);
        st.solve_us += us;
        st.max_solve_us = std::max(st.max_solve_us, us);
      }
      stats.push_back(st);
    }

    std::printf("limits '%s' (J1 %.1f .. %.1f deg)\n", set.name.c_str(), kin::rad_to_deg(set.limits.lower[0]),
                kin::rad_to_deg(set.limits.upper[0]));
    std::printf("  %-9s %6s %9s %5s %5s %11s %11s %6s %15s %11s %13s\n", "segment", "ticks", "converged", "degr", "lost",
                "tip err um", "rcm err um", "iter", "J1 range deg", "margin deg", "solve us avg");
    for (const SegmentStats& s : stats) {
      std::printf("  %-9s %6d %8.1f%% %5d %5d %11.3f %11.3f %6.1f %7.2f..%-7.2f %11.2f %6.2f/%-6.1f\n", s.name, s.ticks,
                  100.0 * s.converged / s.ticks, s.degraded, s.unusable, s.max_tip_error * 1e6, s.max_rcm_error * 1e6,
                  s.iterations / s.ticks, kin::rad_to_deg(s.q1_min), kin::rad_to_deg(s.q1_max), kin::rad_to_deg(s.min_margin),
                  s.solve_us / s.ticks, s.max_solve_us);
    }
    std::printf("\n");
  }
  std::printf(
      "columns: converged = ticks within %.0e mm on both points; degr = usable but looser "
      "(<= %.0e mm);\nlost = not usable (joints held); margin = closest any joint came to "
      "a limit; solve us = mean/max wall time (host, not a benchmark)\n",
      cfg_.ik.tolerance * 1e3, cfg_.ik.degraded_tolerance * 1e3);
  return 0;
}

}  // namespace pcnl::tools
