// The constrained inverse kinematics of thesis §2.2.2: find joints that put the tool tip on a
// target while the shaft passes through the skin entry point (the remote centre of motion),
// inside the joint limits.
//
// The task is two points, x = [p_tip; p_c] (six equations, Jacobian of rank 5: the roll about
// the shaft moves neither point). Each iteration maps the joints to ψ (joint_limits.hpp) and
// takes the damped least-squares step Δψ = k·Jcᵀ(Jc·Jcᵀ + λI)⁻¹·e (eqs 2.16–2.18). Beyond the
// thesis, as specs/kinematics.md suggests:
//   - the step is applied to first order in q (dq = dq/dψ·Δψ) with a cap and a
//     fraction-to-the-boundary rule, so q stays strictly inside the limits and converges fast;
//   - λ adapts Levenberg–Marquardt style: a step that lowers |e| is kept and λ shrinks, one
//     that does not is refused and λ grows; past damping_max the attempt has stalled;
//   - an attempt far from its target that stops making progress gives up early;
//   - solutions within a hair of a limit, which the barrier approaches slowly, are finished by
//     a few box-projected steps in q (polish_iterations; 0 gives the thesis's method alone);
//   - a cold solve tries the mid-range seed, then a fixed low-discrepancy set of seeds.
// Every loop is bounded by IkParams.
//
// Fixed-size Eigen only; no heap, no exceptions, never NaN out: safe on the control tick.
#pragma once

#include <cstdint>

#include "src/kinematics/chain.hpp"

namespace pcnl::kin {

struct IkParams {
  int max_iterations = 60;           ///< forward evaluations per attempt, 1..10000
  int polish_iterations = 20;        ///< box-projected steps after the barrier phase, 0..1000
  int cold_attempts = 64;            ///< seeds a cold solve may try, 1..256 (first: mid-range)
  double tolerance = 1e-7;           ///< [m] |e| (both points) for `converged`
  double degraded_tolerance = 1e-4;  ///< [m] |e| still usable: `degraded`
  double gain = 1.0;                 ///< k of eq. 2.18, per iteration, in (0, 1]
  double damping = 1e-6;             ///< [m²] λ at the start of a solve
  double damping_min = 1e-12;        ///< [m²]
  double damping_max = 1e-1;         ///< [m²] past this the solve has stalled
  double max_joint_step = 0.35;      ///< [rad] largest joint change per iteration
  double depth_tolerance = 1e-6;     ///< [m] allowed | |p_tip − p_c| − depth |
};

enum class IkStatus : std::uint8_t {
  converged,       ///< |e| ≤ tolerance
  degraded,        ///< tolerance < |e| ≤ degraded_tolerance: usable, flag it
  max_iterations,  ///< bound hit with |e| > degraded_tolerance
  failed,          ///< see IkReason; joints are the seed (or mid-range), finite
};

enum class IkReason : std::uint8_t {
  none,
  non_finite_input,    ///< NaN or inf in a target or the depth
  depth_out_of_range,  ///< depth < 0 or beyond the tool length
  inconsistent_depth,  ///< |p_tip − p_c| differs from depth by more than depth_tolerance
  out_of_reach,        ///< a target point lies beyond the arm's reach bound
  stalled,             ///< damping reached damping_max without progress (local minimum)
};

const char* to_string(IkStatus s);
const char* to_string(IkReason r);

/// The desired tip and shaft point [m, base frame] and the insertion depth between them [m].
struct TwoPointTarget {
  Vec3 tip = Vec3::Zero();
  Vec3 shaft_point = Vec3::Zero();
  double depth = 0.0;

  /// The usual target: the shaft point is the entry point, depth = |tip − entry|
  /// (the "tool of variable length").
  static TwoPointTarget through_entry(const Vec3& tip, const Vec3& entry) { return {tip, entry, (tip - entry).norm()}; }
};

struct IkResult {
  IkStatus status = IkStatus::failed;
  IkReason reason = IkReason::none;
  Joints q = Joints::Zero();  ///< [rad] always finite and inside the limits
  int iterations = 0;         ///< forward evaluations, over all attempts
  int attempts = 0;           ///< seeds tried
  double tip_error = 0.0;     ///< [m] |p_tip(q) − target tip|
  double shaft_error = 0.0;   ///< [m] |p_c(q) − target shaft point|
  double rcm_error = 0.0;     ///< [m] distance from the target shaft point to the shaft line
  double damping = 0.0;       ///< [m²] λ at the end

  bool usable() const { return status == IkStatus::converged || status == IkStatus::degraded; }
};

class RcmIk {
 public:
  RcmIk(const ChainParams& chain, const JointLimits& limits, const IkParams& params);

  const Chain& chain() const { return chain_; }
  const JointLimits& limits() const { return limits_; }
  const IkParams& params() const { return params_; }

  /// Warm start from `seed` (normally the last solution). One attempt, at most
  /// max_iterations + polish_iterations forward evaluations.
  IkResult solve(const TwoPointTarget& target, const Joints& seed) const noexcept;

  /// Cold start: the mid-range seed first, then a fixed, deterministic set of other seeds while
  /// the previous attempt was not converged; returns the best attempt. At most
  /// cold_attempts × (max_iterations + polish_iterations) forward evaluations.
  IkResult solve_cold(const TwoPointTarget& target) const noexcept;

 private:
  IkReason check_target(const TwoPointTarget& t) const;
  struct Iterate;
  enum class Phase { barrier, projected };
  /// Levenberg–Marquardt steps from `it` for at most `budget` evaluations; true if stalled.
  bool descend(const TwoPointTarget& t, const TaskVec& xd, Phase phase, int budget, Iterate& it) const;
  void attempt(const TwoPointTarget& t, const Joints& seed, IkResult& out) const;
  Joints cold_seed(int k, const TwoPointTarget& t) const;

  Chain chain_;
  JointLimits limits_;
  IkParams params_;
};

}  // namespace pcnl::kin
