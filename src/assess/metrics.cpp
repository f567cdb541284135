#include "src/assess/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace pcnl::assess {

namespace {

Vec3 v3(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

struct Acc {
  double sum = 0, sq = 0, max = 0;
  int n = 0;
  void add(double v) { sum += v, sq += v * v, max = std::max(max, v), ++n; }
  Stat stat() const { return n ? Stat{sum / n, std::sqrt(sq / n), max} : Stat{}; }
};

}  // namespace

double distance_to_polyline(const Vec3& p, const std::vector<Vec3>& line) {
  if (line.empty()) return 0.0;
  if (line.size() == 1) return (p - line[0]).norm();
  double best = 1e300;
  for (std::size_t i = 0; i + 1 < line.size(); ++i) {
    const Vec3 ab = line[i + 1] - line[i];
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0 ? std::clamp((p - line[i]).dot(ab) / l2, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - (line[i] + t * ab)).norm());
  }
  return best;
}

TrialMetrics evaluate_trial(const std::vector<telemetry::TickRecord>& r, const std::vector<Vec3>& reference, const Vec3& goal,
                            const AssessOptions& o) {
  TrialMetrics m;
  m.samples = static_cast<int>(r.size());
  if (r.empty()) return m;
  Acc rcm, dev, force;
  const Vec3 start = v3(r.front().tip);
  std::size_t first_motion = r.size(), reached = r.size();
  for (std::size_t i = 0; i < r.size(); ++i) {
    const Vec3 tip = v3(r[i].tip);
    if (r[i].flags & telemetry::kInside) rcm.add(r[i].rcm_deviation);
    dev.add(distance_to_polyline(tip, reference));
    const double f = v3(r[i].force).norm();
    force.add(f);
    if (first_motion == r.size() && (tip - start).norm() > o.motion_threshold) first_motion = i;
    if (reached == r.size() && (tip - goal).norm() <= o.goal_radius) reached = i;
    if (i > 0) {
      const double dt = static_cast<double>(r[i].t_ns - r[i - 1].t_ns) * 1e-9;
      m.path_length += (tip - v3(r[i - 1].tip)).norm();
      // Field work in the device frame: F · Δx of the handle.
      m.field_work += v3(r[i].force).dot(v3(r[i].device) - v3(r[i - 1].device));
      if ((r[i].interlocks & ~r[i - 1].interlocks) != 0) ++m.interlock_trips;
      bool near = false;
      for (int j = 0; j < kin::kJoints; ++j) {
        const double q = r[i].q_measured[static_cast<std::size_t>(j)];
        near = near || q - o.lower[j] < o.limit_margin || o.upper[j] - q < o.limit_margin;
      }
      if (near) m.time_near_limits += dt;
    }
  }
  m.rcm_deviation = rcm.stat();
  m.path_deviation = dev.stat();
  m.mean_force = force.stat().mean;
  m.peak_force = force.max;
  m.target_error = (v3(r.back().tip) - goal).norm();
  m.goal_reached = reached < r.size();
  const std::size_t t0 = first_motion < r.size() ? first_motion : 0;
  const std::size_t t1 = m.goal_reached ? reached : r.size() - 1;
  m.completion_time = t1 > t0 ? static_cast<double>(r[t1].t_ns - r[t0].t_ns) * 1e-9 : 0.0;
  double ref_len = 0;
  for (std::size_t i = 0; i + 1 < reference.size(); ++i) ref_len += (reference[i + 1] - reference[i]).norm();
  m.economy = ref_len > 0 ? m.path_length / ref_len : 0.0;
  // Dimensionless jerk over the movement: from where the tip's speed first exceeds
  // onset_fraction of its peak to where it last does (the usual onset and offset), by third differences on the ticks.
  std::vector<double> speed(r.size(), 0.0);
  double peak = 0;
  for (std::size_t i = 1; i < r.size(); ++i) {
    const double dt = static_cast<double>(r[i].t_ns - r[i - 1].t_ns) * 1e-9;
    speed[i] = dt > 0 ? (v3(r[i].tip) - v3(r[i - 1].tip)).norm() / dt : 0.0;
    peak = std::max(peak, speed[i]);
  }
  std::size_t on = 0, off = 0;
  for (std::size_t i = 1; i < r.size(); ++i) {
    if (peak > 0 && speed[i] > o.onset_fraction * peak) {
      if (on == 0) on = i - 1;
      off = i;
    }
  }
  if (peak > 0 && off >= on + 4) {
    double integral = 0, length = 0;
    for (std::size_t i = on + 3; i <= off; ++i) {
      const double dt = static_cast<double>(r[i].t_ns - r[i - 1].t_ns) * 1e-9;
      if (!(dt > 0)) continue;
      const Vec3 j = (v3(r[i].tip) - 3 * v3(r[i - 1].tip) + 3 * v3(r[i - 2].tip) - v3(r[i - 3].tip)) / (dt * dt * dt);
      integral += j.squaredNorm() * dt;
    }
    for (std::size_t i = on + 1; i <= off; ++i) length += (v3(r[i].tip) - v3(r[i - 1].tip)).norm();
    const double T = static_cast<double>(r[off].t_ns - r[on].t_ns) * 1e-9;
    if (length > 0 && integral > 0) m.log_dimensionless_jerk = std::log(std::pow(T, 5) / (length * length) * integral);
  }
  return m;
}

}  // namespace pcnl::assess
