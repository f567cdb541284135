// The bending simulation study: a tool driven along a path through layered tissue, with the
// beam model as the plant. At each waypoint the base pose is either the rigid-tool pose aimed at
// it (uncompensated) or the compensator's; the plant — the model, possibly with the tissue's
// stiffness off by a factor — bends the tool, and its tip cuts the tract the next waypoints'
// tissue rests on. Tracking error = plant tip to waypoint.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "src/bend/compensation.hpp"

namespace pcnl::bend {

/// Waypoints from `start` to `depth` [m] below the puncture, every `step`: straight along the
/// entry direction, or an arc of `radius` [m] bending toward u1 (radius ≤ 0: straight).
std::vector<Vec3> study_path(const EntryFrame& e, double start, double depth, double step, double radius);

struct StudyRun {
  std::string tool, path, plant;  ///< plant: "nominal", "K -50 %", "K +50 %"
  bool compensated = false;
  std::vector<double> depth, error;       ///< per waypoint [m]
  std::vector<std::vector<Vec3>> shapes;  ///< the plant's tool centre line at a few waypoints
  std::vector<Vec3> tips;
  double mean = 0, rms = 0, max = 0;           ///< [m]
  int unusable = 0;                            ///< waypoints whose compensation was not usable
  double solve_us_mean = 0, solve_us_max = 0;  ///< [µs] with StudyOptions::clock_ns
};

struct StudyOptions {
  double plant_scale = 1.0;  ///< the plant's K / the model's K
  bool compensate = true;
  bool pareto = false;  ///< the multi-objective solver instead of the fast one
  int shapes = 5;       ///< how many tool shapes to keep
  /// [ns] a monotonic clock to time each compensation solve by (the caller's: src/ reads no
  /// clock); empty: the solve times stay 0.
  std::function<std::int64_t()> clock_ns;
};

StudyRun simulate(const BeamModel& model, const EntryFrame& entry, const CompParams& params, const std::vector<Vec3>& path,
                  const StudyOptions& options);

}  // namespace pcnl::bend
