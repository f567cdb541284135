#include "src/kinematics/rcm_ik.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "src/kinematics/joint_limits.hpp"

namespace pcnl::kin {

const char* to_string(IkStatus s) {
  switch (s) {
    case IkStatus::converged: return "converged";
    case IkStatus::degraded: return "degraded";
    case IkStatus::max_iterations: return "max_iterations";
    case IkStatus::failed: return "failed";
  }
  return "unknown";
}

const char* to_string(IkReason r) {
  switch (r) {
    case IkReason::none: return "none";
    case IkReason::non_finite_input: return "non_finite_input";
    case IkReason::depth_out_of_range: return "depth_out_of_range";
    case IkReason::inconsistent_depth: return "inconsistent_depth";
    case IkReason::out_of_reach: return "out_of_reach";
    case IkReason::stalled: return "stalled";
  }
  return "unknown";
}

namespace {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// λ is divided by kDampingDown after an accepted step and multiplied by kDampingUp after a
// refused one (Levenberg–Marquardt; Nielsen's factors are of this order).
constexpr double kDampingDown = 5.0;
constexpr double kDampingUp = 10.0;
// Evaluations over which an attempt far from its target must halve its error.
constexpr int kStagnationWindow = 15;
// A step may cover at most this fraction of the distance from a joint to its limit.
constexpr double kBoundaryFraction = 0.9;

TaskVec task_of(const ChainState& s) {
  TaskVec x;
  x << s.tip, s.shaft_point;
  return x;
}

bool finite(const Vec3& v) { return v.allFinite(); }

/// Radical-inverse (van der Corput) of k in `base`: a low-discrepancy fraction in [0, 1).
double radical_inverse(int k, int base) {
  double f = 1.0, r = 0.0;
  for (int n = k; n > 0; n /= base) {  // at most log_base(k) steps
    f /= base;
    r += f * (n % base);
  }
  return r;
}

}  // namespace

RcmIk::RcmIk(const ChainParams& chain, const JointLimits& limits, const IkParams& params)
    : chain_(chain), limits_(limits), params_(params) {}

IkReason RcmIk::check_target(const TwoPointTarget& t) const {
  if (!finite(t.tip) || !finite(t.shaft_point) || !std::isfinite(t.depth)) return IkReason::non_finite_input;
  if (t.depth < 0.0 || t.depth > chain_.tool_length()) return IkReason::depth_out_of_range;
  if (std::abs((t.tip - t.shaft_point).norm() - t.depth) > params_.depth_tolerance) return IkReason::inconsistent_depth;
  const double reach = chain_.reach_bound();
  if ((t.tip - chain_.shoulder()).norm() > reach || (t.shaft_point - chain_.shoulder()).norm() > reach)
    return IkReason::out_of_reach;
  return IkReason::none;
}

struct RcmIk::Iterate {
  Joints q;
  ChainState s;
  TaskVec e;
  double err = 0.0;
  int evals = 0;
  double lambda = 0.0;
};

bool RcmIk::descend(const TwoPointTarget& t, const TaskVec& xd, Phase phase, int budget, Iterate& it) const {
  bool fresh_jacobian = false;
  Jacobian jc;
  Mat6 h;
  Joints g;
  Joints w = Joints::Ones();  // column weights: dq/dψ in the barrier phase, 1 when projected
  ChainState trial;
  double checkpoint = it.err;
  for (int k = 0; k < budget && it.err > params_.tolerance; ++k) {
    // An attempt that is far from the target and has not halved its error over a window is in
    // a local minimum or at a limit: give up early so a cold solve can try its next seed.
    if (k > 0 && k % kStagnationWindow == 0) {
      if (it.err > params_.degraded_tolerance && it.err > 0.5 * checkpoint) return true;
      checkpoint = it.err;
    }
    if (!fresh_jacobian) {
      Chain::jacobian(it.s, jc);
      if (phase == Phase::barrier) {
        // Jc(ψ) = J(q)·diag(dq/dψ), eqs 2.12–2.13: a joint's column fades near its limit.
        w = dq_dpsi_at(psi_from_q(it.q, limits_), limits_);
        jc = jc * w.asDiagonal();
      }
      h.noalias() = jc.transpose() * jc;
      g.noalias() = jc.transpose() * it.e;
      fresh_jacobian = true;
    }
    // (Jcᵀ·Jc + λI)⁻¹·Jcᵀ·e equals Jcᵀ·(Jc·Jcᵀ + λI)⁻¹·e (eq. 2.16); λ > 0 keeps it SPD.
    // The step is applied to first order in q, dq = diag(dq/dψ)·Δψ (the thesis's ψ̇ mapped
    // through eq. 2.14): integrating ψ exactly converges slowly where atan is far from linear.
    Mat6 a = h;
    a.diagonal().array() += it.lambda;
    const Joints dq = (params_.gain * a.llt().solve(g)).cwiseProduct(w);
    const double biggest = dq.cwiseAbs().maxCoeff();
    double scale = biggest > params_.max_joint_step ? params_.max_joint_step / biggest : 1.0;
    Joints q_trial;
    if (phase == Phase::barrier) {
      // Fraction to the boundary: every joint stays strictly inside its limits.
      for (int i = 0; i < kJoints; ++i) {
        const double room = dq[i] > 0.0 ? limits_.upper[i] - it.q[i] : it.q[i] - limits_.lower[i];
        if (std::abs(dq[i]) * scale > kBoundaryFraction * room) {
          scale = kBoundaryFraction * room / std::abs(dq[i]);
        }
      }
      q_trial = it.q + scale * dq;
    } else {
      q_trial = (it.q + scale * dq).cwiseMax(limits_.lower).cwiseMin(limits_.upper);
    }
    chain_.forward(q_trial, t.depth, trial);
    ++it.evals;
    const TaskVec e_trial = xd - task_of(trial);
    const double err_trial = e_trial.norm();
    if (err_trial < it.err) {  // false for NaN too: a non-finite trial is refused
      it.q = q_trial;
      it.s = trial;
      it.e = e_trial;
      it.err = err_trial;
      it.lambda = std::max(it.lambda / kDampingDown, params_.damping_min);
      fresh_jacobian = false;
    } else {
      it.lambda *= kDampingUp;
      if (it.lambda > params_.damping_max) return true;
    }
  }
  return false;
}

void RcmIk::attempt(const TwoPointTarget& t, const Joints& seed, IkResult& out) const {
  TaskVec xd;
  xd << t.tip, t.shaft_point;
  Iterate it;
  Joints unused;
  q_from_psi(psi_from_q(seed, limits_), limits_, it.q, unused);  // strictly inside
  chain_.forward(it.q, t.depth, it.s);
  it.e = xd - task_of(it.s);
  it.err = it.e.norm();
  it.evals = 1;
  it.lambda = params_.damping;

  bool stalled = descend(t, xd, Phase::barrier, params_.max_iterations - 1, it);
  // A solution within a few per cent of a limit is approached slowly through the barrier:
  // finish, if asked, with box-projected steps in q (still never outside the limits).
  if (it.err > params_.tolerance && params_.polish_iterations > 0) {
    it.lambda = std::max(it.lambda, params_.damping);
    stalled = descend(t, xd, Phase::projected, params_.polish_iterations, it);
  }

  const ChainState& s = it.s;
  out.q = it.q;
  out.iterations += it.evals;
  out.damping = it.lambda;
  out.tip_error = (t.tip - s.tip).norm();
  out.shaft_error = (t.shaft_point - s.shaft_point).norm();
  out.rcm_error = (t.shaft_point - s.tip).cross(s.shaft_direction).norm();
  out.reason = IkReason::none;
  if (it.err <= params_.tolerance) {
    out.status = IkStatus::converged;
  } else if (it.err <= params_.degraded_tolerance) {
    out.status = IkStatus::degraded;
  } else if (stalled) {
    out.status = IkStatus::failed;
    out.reason = IkReason::stalled;
  } else {
    out.status = IkStatus::max_iterations;
  }
}

IkResult RcmIk::solve(const TwoPointTarget& target, const Joints& seed) const noexcept {
  IkResult r;
  // A non-finite seed falls back to mid-range; any other is clamped into the limits.
  const Joints start = seed.allFinite() ? seed : limits_.mid_range();
  r.q = start.cwiseMax(limits_.lower).cwiseMin(limits_.upper);
  r.reason = check_target(target);
  if (r.reason != IkReason::none) {
    r.status = IkStatus::failed;
    return r;
  }
  r.attempts = 1;
  attempt(target, r.q, r);
  return r;
}

Joints RcmIk::cold_seed(int k, const TwoPointTarget& t) const {
  if (k == 0) return limits_.mid_range();
  // Later seeds spread over the inner 80 % of every range (Halton points, bases 2..13); on
  // odd attempts joint 1 faces the target, which most reachable targets want.
  static constexpr int kBases[kJoints] = {2, 3, 5, 7, 11, 13};
  Joints q;
  for (int i = 0; i < kJoints; ++i) {
    const double f = 0.1 + 0.8 * radical_inverse(k, kBases[i]);
    q[i] = limits_.lower[i] + f * (limits_.upper[i] - limits_.lower[i]);
  }
  if (k % 2 == 1) {
    const Vec3 mid = 0.5 * (t.tip + t.shaft_point) - chain_.shoulder();
    const double facing = std::atan2(mid.y(), mid.x()) - chain_.params().joints[0].theta_offset;
    q[0] = std::clamp(facing, limits_.lower[0], limits_.upper[0]);
  }
  return q;
}

IkResult RcmIk::solve_cold(const TwoPointTarget& target) const noexcept {
  IkResult best;
  best.q = limits_.mid_range();
  best.reason = check_target(target);
  if (best.reason != IkReason::none) {
    best.status = IkStatus::failed;
    return best;
  }
  int evals = 0;
  const int attempts = std::max(1, params_.cold_attempts);
  for (int k = 0; k < attempts; ++k) {
    IkResult r;
    attempt(target, cold_seed(k, target), r);
    evals += r.iterations;
    const bool better = k == 0 || r.tip_error + r.shaft_error < best.tip_error + best.shaft_error;
    if (better) best = r;
    best.attempts = k + 1;
    if (best.status == IkStatus::converged) break;
  }
  best.iterations = evals;
  return best;
}

}  // namespace pcnl::kin
