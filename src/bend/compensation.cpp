#include "src/bend/compensation.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include "src/opt/nsga2.hpp"

namespace pcnl::bend {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kVars = 6;        // α, β, depth, o1, o2, roll
constexpr int kResiduals = 11;  // tip (3), offset (2), motion (6)

constexpr double kRollLever = 1e-3;  // [m/rad] roll costs like 1 mm of motion per radian

bool finite(const Vec3& v) { return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z()); }

using VecV = Eigen::Matrix<double, kVars, 1>;
using VecR = Eigen::Matrix<double, kResiduals, 1>;

/// One Levenberg–Marquardt iteration at v (residual e, cost |e|²): a forward-difference
/// Jacobian, then up to six damped steps, each projected onto the bounds by to_pose; the first
/// that lowers the cost is taken (v, e, cost, beam updated, λ relaxed). False when none does.
template <class Residual, class ToPose>
bool lm_iteration(VecV& v, VecR& e, double& cost, double& lambda, BeamResult& beam, Residual&& residual, ToPose&& to_pose) {
  const double step[kVars] = {1e-6, 1e-6, 1e-7, 1e-7, 1e-7, 1e-5};
  Eigen::Matrix<double, kResiduals, kVars> J;
  for (int k = 0; k < kVars; ++k) {
    VecV vk = v;
    vk[k] += step[k];
    J.col(k) = (residual(vk, nullptr).first - e) / step[k];
  }
  const Eigen::Matrix<double, kVars, kVars> A = J.transpose() * J;
  const VecV g = J.transpose() * e;
  for (int tries = 0; tries < 6; ++tries) {
    Eigen::Matrix<double, kVars, kVars> M = A;
    for (int k = 0; k < kVars; ++k) M(k, k) += lambda * (A(k, k) + 1e-12);
    const VecV dv = -M.ldlt().solve(g);
    VecV vn = v + dv;
    const BasePose pn = to_pose(vn);  // project onto the bounds
    vn << pn.alpha, pn.beta, pn.depth, pn.o1, pn.o2, pn.roll;
    BeamResult rn;
    auto [en, okn] = residual(vn, &rn);
    if (okn && en.squaredNorm() < cost) {
      v = vn, e = en, cost = en.squaredNorm(), beam = rn;
      lambda = std::max(lambda / 3, 1e-9);
      return true;
    }
    lambda *= 8;
  }
  return false;
}

/// The status of a finished solve from its tip error; out_of_range when it failed with the
/// pose on a bound.
void classify(Compensation& out, const CompParams& params, double tool_length) {
  if (out.tip_error <= params.tolerance) {
    out.status = CompStatus::converged;
  } else if (out.tip_error <= params.degraded_tolerance) {
    out.status = CompStatus::degraded;
  } else {
    out.status = CompStatus::max_iterations;
    const BasePose& p = out.pose;
    const double a = params.max_pivot_angle - 1e-9, o = params.max_offset - 1e-12;
    if (std::abs(p.alpha) >= a || std::abs(p.beta) >= a || std::abs(p.o1) >= o || std::abs(p.o2) >= o ||
        p.depth >= std::min(params.max_depth, tool_length) - 1e-12) {
      out.reason = CompReason::out_of_range;
    }
  }
}

}  // namespace

const char* to_string(CompStatus s) {
  switch (s) {
    case CompStatus::converged: return "converged";
    case CompStatus::degraded: return "degraded";
    case CompStatus::max_iterations: return "max_iterations";
    case CompStatus::failed: return "failed";
  }
  return "?";
}

const char* to_string(CompReason r) {
  switch (r) {
    case CompReason::none: return "none";
    case CompReason::non_finite_input: return "non_finite_input";
    case CompReason::out_of_range: return "out_of_range";
    case CompReason::model_failed: return "model_failed";
  }
  return "?";
}

Compensator::Compensator(const BeamModel& model, const EntryFrame& entry, const CompParams& params)
    : model_(model), entry_(entry), params_(params) {
  entry_.direction.normalize();
  entry_.u1 = (entry_.u1 - entry_.u1.dot(entry_.direction) * entry_.direction).normalized();
  u2_ = entry_.direction.cross(entry_.u1);
}

Vec3 Compensator::axis(const BasePose& p) const noexcept {
  return (entry_.direction + std::tan(p.alpha) * entry_.u1 + std::tan(p.beta) * u2_).normalized();
}

Vec3 Compensator::pivot(const BasePose& p) const noexcept {
  const Vec3& n = entry_.skin_normal;
  const Vec3 s1 = (entry_.u1 - entry_.u1.dot(n) * n).normalized();
  const Vec3 s2 = n.cross(s1);
  return entry_.puncture + p.o1 * s1 + p.o2 * s2;
}

BeamCase Compensator::make_case(const BasePose& p, const Vec3* tract, int tract_count) const noexcept {
  BeamCase c;
  const Vec3 d = axis(p), pv = pivot(p);
  c.axis = d;
  c.base = pv + (p.depth - model_.tool().length) * d;
  const Vec3 q1 = (entry_.u1 - entry_.u1.dot(d) * d).normalized();
  c.e1 = std::cos(p.roll) * q1 + std::sin(p.roll) * d.cross(q1);
  c.skin_point = entry_.puncture;
  c.skin_normal = entry_.skin_normal;
  c.puncture = entry_.puncture;
  c.tract = tract, c.tract_count = tract_count;
  return c;
}

kin::TwoPointTarget Compensator::ik_target(const BasePose& p) const noexcept {
  const Vec3 pv = pivot(p);
  return {pv + p.depth * axis(p), pv, p.depth};
}

BasePose Compensator::rigid(const Vec3& target) const noexcept {
  BasePose p;
  const Vec3 v = target - entry_.puncture;
  const double a = std::max(v.dot(entry_.direction), 1e-9);
  p.alpha = std::atan(v.dot(entry_.u1) / a);
  p.beta = std::atan(v.dot(u2_) / a);
  p.depth = v.norm();
  return p;
}

void Compensator::clamp(BasePose& p) const noexcept {
  const double a = params_.max_pivot_angle, o = params_.max_offset;
  p.alpha = std::clamp(p.alpha, -a, a), p.beta = std::clamp(p.beta, -a, a);
  p.depth = std::clamp(p.depth, 0.0, std::min(params_.max_depth, model_.tool().length));
  p.o1 = std::clamp(p.o1, -o, o), p.o2 = std::clamp(p.o2, -o, o);
}

Compensation Compensator::solve(const Vec3& target, const BasePose& warm, const Vec3* tract, int tract_count) const noexcept {
  Compensation out;
  if (!finite(target) || !std::isfinite(warm.alpha + warm.beta + warm.depth + warm.roll + warm.o1 + warm.o2)) {
    out.reason = CompReason::non_finite_input;
    return out;
  }
  const BasePose start = warm.depth > 0 ? warm : rigid(target);
  const double scale = std::max(start.depth, 0.01);  // angles as lateral motion at the tip
  auto to_pose = [&](const VecV& v) {
    BasePose p = start;
    p.alpha = v[0], p.beta = v[1], p.depth = v[2], p.o1 = v[3], p.o2 = v[4], p.roll = v[5];
    clamp(p);
    return p;
  };
  auto residual = [&](const VecV& v, BeamResult* beam) {
    const BasePose p = to_pose(v);
    const BeamResult r = model_.solve(make_case(p, tract, tract_count));
    if (beam) *beam = r;
    VecR e;
    const Vec3 d = r.tip - target;
    const double wo = params_.offset_weight, ws = params_.smoothness_weight;
    e << d, wo * p.o1, wo * p.o2, ws * scale * (p.alpha - start.alpha), ws * scale * (p.beta - start.beta),
        ws * (p.depth - start.depth), ws * (p.o1 - start.o1), ws * (p.o2 - start.o2), ws * kRollLever * (p.roll - start.roll);
    return std::pair<VecR, bool>(e, r.ok);
  };
  VecV v;
  {
    BasePose s = start;
    clamp(s);
    v << s.alpha, s.beta, s.depth, s.o1, s.o2, s.roll;
  }
  auto [e, ok] = residual(v, &out.beam);
  if (!ok) {
    out.reason = CompReason::model_failed;
    out.pose = to_pose(v);
    return out;
  }
  double cost = e.squaredNorm(), lambda = 1e-3;
  int it = 0;
  for (; it < params_.max_iterations; ++it) {
    if ((out.beam.tip - target).norm() <= params_.tolerance * 0.25) break;  // well inside: stop early
    // No step lowers the cost: at a (constrained) minimum.
    if (!lm_iteration(v, e, cost, lambda, out.beam, residual, to_pose)) break;
  }
  out.pose = to_pose(v);
  out.iterations = it;
  out.tip_error = (out.beam.tip - target).norm();
  classify(out, params_, model_.tool().length);
  return out;
}

Compensation Compensator::solve_pareto(const Vec3& target, const BasePose& previous, const Vec3* tract, int tract_count,
                                       int population, int generations, int threads) const {
  const Compensation fast = solve(target, previous, tract, tract_count);
  const BasePose ref = previous.depth > 0 ? previous : fast.pose;
  const double scale = std::max(ref.depth, 0.01);
  const ToolParams& tool = model_.tool();
  opt::Problem pr;
  pr.variables = 6, pr.objectives = 4, pr.constraints = 1;
  const double a = params_.max_pivot_angle, o = params_.max_offset;
  pr.lower = {-a, -a, 0.005, -kPi, -o, -o};
  pr.upper = {a, a, std::min(params_.max_depth, tool.length), kPi, o, o};
  auto pose_of = [](const double* x) {
    BasePose p;
    p.alpha = x[0], p.beta = x[1], p.depth = x[2], p.roll = x[3], p.o1 = x[4], p.o2 = x[5];
    return p;
  };
  pr.evaluate = [&, pose_of](const double* x, double* f, double* g) {
    const BasePose p = pose_of(x);
    const BeamResult r = model_.solve(make_case(p, tract, tract_count));
    f[0] = r.ok ? (r.tip - target).norm() : 1.0;
    f[1] = r.entry_energy;
    f[2] = r.peak_stress;
    f[3] = std::sqrt(std::pow(scale * (p.alpha - ref.alpha), 2) + std::pow(scale * (p.beta - ref.beta), 2) +
                     std::pow(p.depth - ref.depth, 2) + std::pow(p.o1 - ref.o1, 2) + std::pow(p.o2 - ref.o2, 2) +
                     std::pow(0.001 * (p.roll - ref.roll), 2));
    g[0] = r.peak_stress / tool.yield_stress - 1.0;
  };
  opt::Nsga2Params prm;
  prm.population = population, prm.generations = generations, prm.seed = 7, prm.threads = threads;
  auto as_x = [](const BasePose& p) { return std::vector<double>{p.alpha, p.beta, p.depth, p.roll, p.o1, p.o2}; };
  prm.seeds = {as_x(fast.pose), as_x(ref), as_x(rigid(target))};
  const opt::Nsga2Result res = opt::nsga2(pr, prm);
  // The choice: least tip error among those whose entry energy is under the threshold.
  const opt::Individual* best = nullptr;
  for (const opt::Individual& i : res.front) {
    if (i.f[1] > params_.max_entry_energy) continue;
    if (!best || i.f[0] < best->f[0]) best = &i;
  }
  for (const opt::Individual& i : res.front) {
    if (!best || (best->f[1] > params_.max_entry_energy && i.f[0] < best->f[0])) best = &i;
  }
  Compensation out = fast;
  if (!best) return out;
  out.pose = pose_of(best->x.data());
  out.beam = model_.solve(make_case(out.pose, tract, tract_count));
  out.tip_error = (out.beam.tip - target).norm();
  out.iterations = generations;
  out.reason = CompReason::none;
  out.status = out.tip_error <= params_.tolerance            ? CompStatus::converged
               : out.tip_error <= params_.degraded_tolerance ? CompStatus::degraded
                                                             : CompStatus::max_iterations;
  return out;
}

}  // namespace pcnl::bend
