// The simulated phantom of specs/registration.md §6: a seeded truth the simulated box hides from
// the controller, and the oracle of the simulated operator's touches.
//
//   truth   T_base←image = a rotation uniform in [0, max_deg] about a random axis (turning about
//           `centre`, the phantom's middle, so that it stays where it was laid out) and a
//           translation uniform in a ball of max_mm, after the nominal placement (identity: the
//           phantom is laid out reachable); the real tool = the design tool with its tip moved
//           tool_error_mm in a random direction and its axis turned tool_axis_error_deg about a
//           random axis ⟂ to it; the calibration divot on the table, in the base frame.
//   oracle  joints that seat the TRUE tip at point + ε (ε ~ N(0, σ²I), σ = rms/√3) with the
//           TRUE shaft along −approach tilted by (tilt_a, tilt_b) about two axes ⟂ approach, by
//           the project's two-point IK (tip and a shaft point, kin::RcmIk) with the true tool,
//           inside the joint limits; then the arm's repeatability: the reported joints put the
//           flange δ ~ N(0, σ_r²I) off where it is (δ mapped to joints through the two-point
//           Jacobian, first order: |error| ~ |δ|²/L, 1e-11 m).
// Deterministic for a seed and a sequence of calls; not for the tick (the IK and the Jacobian
// solve are bounded but the oracle runs between ticks, at setup).
#pragma once

#include <random>

#include "hal/world.hpp"
#include "src/config/box_config.hpp"
#include "src/kinematics/rcm_ik.hpp"

namespace pcnl::hal::sim {

using hal::PhantomTruth;

/// Draws the truth from `cfg` (its seed) and the design tool frame; `centre` [m, image frame]
/// is the point the random rotation turns about (the fiducials' centroid).
PhantomTruth draw_phantom(const config::PhantomConfig& cfg, const kin::ToolFrame& design,
                          const kin::Vec3& centre = kin::Vec3::Zero());

/// The arm the oracle poses: the DH chain (its tool is replaced by the true one), the joint
/// limits and the IK settings (tolerances tightened inside to 1e-11 m), and the repeatability
/// σ [m] per axis of the reported flange position (0: exact joints).
struct OracleRobot {
  kin::ChainParams chain;
  kin::JointLimits limits;
  kin::IkParams ik;
  double repeatability = 0.0;
};

/// The joints of one touch (see above). `approach_base` (unit, base frame) points from the point
/// toward where the tool comes from; the shaft's insertion direction is its opposite. False
/// (q untouched) when the IK finds no converged pose inside the limits.
bool touch_joints(const PhantomTruth& truth, const OracleRobot& robot, const kin::Vec3& point_base,
                  const kin::Vec3& approach_base, double tilt_a, double tilt_b, std::mt19937_64& rng, double touch_error_rms,
                  kin::Joints& q);

/// Tilt k of a pivot set of n ≥ 4 around the divot, tool from above: a cone of half-angle
/// `cone` [rad] (default 30°) at n evenly spaced azimuths (two tilt directions, spread 2·cone
/// between opposite poses).
void pivot_tilt(int k, int n, double& tilt_a, double& tilt_b, double cone = kin::deg_to_rad(30.0));

/// Pose k of n of the pivot calibration: touch_joints at the true divot from above, tilted by
/// pivot_tilt(k, n). `advance` [m]: the needle slid that far through its clamp toward the tip
/// first (the second point of the two-point axis method, specs/registration.md §2.2 B: the true
/// tip then lies advance·u beyond the true tool's). False when unreachable or k outside [0, n).
bool pivot_joints(const PhantomTruth& truth, const OracleRobot& robot, int k, int n, std::mt19937_64& rng,
                  double touch_error_rms, kin::Joints& q, double advance = 0.0);

/// [m] How far the simulated operator slides the needle for the axis set (spec: 20–50 mm; 40 mm
/// gives σ_u ≈ 0.25° at 0.3 mm touch noise, under the 0.3° limit).
inline constexpr double kAxisAdvance = 0.040;

}  // namespace pcnl::hal::sim
