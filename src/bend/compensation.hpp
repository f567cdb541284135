// Bending compensation (specs/tool-bending.md, the inverse problem): for a waypoint of the path,
// the base pose whose deflected tip — by the beam model — reaches it.
//
// The pose: the tool axis tilted from the entry direction by two pivot angles (α about u2, β
// about u1, as tangents: d ∝ a₀ + tan α·u1 + tan β·u2), the nominal insertion depth l below
// the pivot, the roll (the bevel's direction), and the pivot's offset (o1, o2) from the puncture
// point in the skin plane, bounded by a few mm (relaxing the RCM is what lets a flexible tool be
// steered from its base). The undeflected tool then runs from base = pivot + (l − L)·d to the
// nominal tip pivot + l·d, which is what the constrained IK is asked for (ik_target()).
//
// Two solvers:
//  - solve(): Levenberg–Marquardt on the model over all six variables (the roll matters only
//    with a bevel: it turns the tip force), Jacobian by forward differences (7 beam solves per
//    step), box-projected onto the bounds; minimises the tip error plus small costs on the
//    offset and on the motion from the previous waypoint. Bounded iterations, no heap: for the
//    loop.
//  - solve_pareto(): NSGA-II (the planner's) over all six variables with the objectives tip
//    error, entry strain energy, peak bending stress and motion smoothness, stress ≤ yield as a
//    constraint, warm-started from the previous pose and the fast solution; the choice is the
//    least tip error whose entry energy stays under a threshold. Offline.
#pragma once

#include <cstdint>
#include <vector>

#include "src/bend/beam.hpp"
#include "src/kinematics/rcm_ik.hpp"

namespace pcnl::bend {

struct CompParams {
  double max_pivot_angle = 0.436;  ///< [rad]
  double max_depth = 0.14;         ///< [m]
  double max_offset = 0.003;       ///< [m]
  double tolerance = 2e-5;         ///< [m] tip error for `converged`
  double degraded_tolerance = 2e-4;
  int max_iterations = 20;
  double offset_weight = 0.05;      ///< tip-error metres per metre of offset
  double smoothness_weight = 0.01;  ///< tip-error metres per metre of base motion
  double max_entry_energy = 5e-4;   ///< [J] for the multi-objective choice
};

enum class CompStatus : std::uint8_t { converged, degraded, max_iterations, failed };
enum class CompReason : std::uint8_t { none, non_finite_input, out_of_range, model_failed };
const char* to_string(CompStatus s);
const char* to_string(CompReason r);

struct BasePose {
  double alpha = 0, beta = 0;  ///< [rad] pivot angles about the entry (as tangents of d)
  double depth = 0;            ///< [m] nominal insertion depth below the pivot
  double roll = 0;             ///< [rad] the bevel (e1) about the axis
  double o1 = 0, o2 = 0;       ///< [m] pivot offset from the puncture point, skin plane
};

/// The entry geometry the poses are expressed in.
struct EntryFrame {
  Vec3 puncture = Vec3::Zero();      ///< [m] on the skin
  Vec3 skin_normal = Vec3::UnitZ();  ///< unit, outward
  Vec3 direction = -Vec3::UnitZ();   ///< unit, the entry direction a₀ (into the body)
  Vec3 u1 = Vec3::UnitX();           ///< unit ⟂ direction (u2 = direction × u1)
};

struct Compensation {
  CompStatus status = CompStatus::failed;
  CompReason reason = CompReason::none;
  BasePose pose;
  BeamResult beam;       ///< the model at the pose
  double tip_error = 0;  ///< [m] model tip to the waypoint
  int iterations = 0;
  bool usable() const { return status == CompStatus::converged || status == CompStatus::degraded; }
};

class Compensator {
 public:
  Compensator(const BeamModel& model, const EntryFrame& entry, const CompParams& params);

  /// The beam case of a pose, with the tissue resting on `tract` (from the puncture inward).
  BeamCase make_case(const BasePose& p, const Vec3* tract, int tract_count) const noexcept;
  /// What the constrained IK is asked for: the nominal tip, the pivot as shaft point, the depth.
  kin::TwoPointTarget ik_target(const BasePose& p) const noexcept;
  Vec3 pivot(const BasePose& p) const noexcept;
  Vec3 axis(const BasePose& p) const noexcept;

  /// The rigid-tool pose that aims the undeflected tip at `target` through the puncture point
  /// (what one would command without compensation).
  BasePose rigid(const Vec3& target) const noexcept;

  /// The fast solve, warm-started from `warm` (normally the previous waypoint's pose).
  Compensation solve(const Vec3& target, const BasePose& warm, const Vec3* tract, int tract_count) const noexcept;

  /// The multi-objective solve; `threads` for the evaluations (0: every core).
  Compensation solve_pareto(const Vec3& target, const BasePose& previous, const Vec3* tract, int tract_count, int population = 40,
                            int generations = 40, int threads = 1) const;

  const BeamModel& model() const { return model_; }
  const CompParams& params() const { return params_; }

 private:
  void clamp(BasePose& p) const noexcept;
  const BeamModel& model_;
  EntryFrame entry_;
  Vec3 u2_;
  CompParams params_;
};

}  // namespace pcnl::bend
