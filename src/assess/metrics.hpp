// Skill metrics of a trial (specs/skill-metrics.md), from the telemetry records of a run: RCM
// deviation, path deviation to a reference path, target error, completion time, path length and
// economy, smoothness (log dimensionless jerk), guidance reliance (force and field work), safety
// events (interlock trips, time near joint limits).
#pragma once

#include <vector>

#include "src/kinematics/types.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::assess {

using Vec3 = kin::Vec3;

struct Stat {
  double mean = 0, rms = 0, max = 0;
};

struct TrialMetrics {
  int samples = 0;
  Stat rcm_deviation;          ///< [m] over the ticks with the tool inside
  Stat path_deviation;         ///< [m] tip to the reference polyline
  double target_error = 0;     ///< [m] tip to the goal at the end
  double completion_time = 0;  ///< [s] first motion to goal reached (or the end)
  bool goal_reached = false;
  double path_length = 0;  ///< [m] ∫|ṗ| dt
  double economy = 0;      ///< path length / reference length (≥ 1 is longer)
  double log_dimensionless_jerk =
      0;  ///< ln((T⁵/L²)∫|d³p/dt³|² dt) from onset to offset (onset_fraction of peak speed); lower is smoother
  double mean_force = 0, peak_force = 0;  ///< [N] guidance
  double field_work = 0;                  ///< [J] ∫F·v dt, device frame (positive: the field helped)
  int interlock_trips = 0;
  double time_near_limits = 0;  ///< [s] with any joint within `limit_margin` of a limit
};

struct AssessOptions {
  double goal_radius = 0.002;      ///< [m] the goal counts as reached inside this
  double motion_threshold = 1e-3;  ///< [m] tip displacement that starts the trial's clock
  double limit_margin = 0.087;     ///< [rad] (5°) "near a joint limit"
  double onset_fraction = 0.01;    ///< movement onset/offset for the jerk: this fraction of peak speed
  kin::Joints lower = kin::Joints::Constant(-1e9), upper = kin::Joints::Constant(1e9);
};

/// `reference`: the expert or planned path (≥ 2 points), `goal`: the target. Records in time
/// order; an empty run gives zeros.
TrialMetrics evaluate_trial(const std::vector<telemetry::TickRecord>& records, const std::vector<Vec3>& reference,
                            const Vec3& goal, const AssessOptions& options = {});

/// Distance from p to a polyline.
double distance_to_polyline(const Vec3& p, const std::vector<Vec3>& line);

}  // namespace pcnl::assess
