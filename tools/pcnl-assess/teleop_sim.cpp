#include "tools/pcnl-assess/teleop_sim.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "src/config/robot_config.hpp"
#include "src/field/demonstration.hpp"
#include "src/field/field_builder.hpp"
#include "src/plan/planner.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::assess::study {

using kin::Vec3;

namespace {

constexpr int kBins = 40;                 // of s, for an offset's modes
const Vec3 kHandAnchor(0.0, 0.0, 0.165);  // [m] device frame: the grip at the top of the workspace

double min_jerk(double sigma) {
  const double x = std::clamp(sigma, 0.0, 1.0);
  return x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
}

std::array<double, 3> arr(const Vec3& v) { return {v.x(), v.y(), v.z()}; }

/// Mean offset per bin of s, then aⱼ = 2∫ o(s) sin(jπs) ds by the midpoint rule; empty bins
/// take the nearest filled bin's mean (zero if none is filled).
class OffsetBins {
 public:
  OffsetBins() { sum_.fill(Vec3::Zero()); }
  void add(double s, const Vec3& v) {
    const int b = std::clamp(static_cast<int>(s * kBins), 0, kBins - 1);
    sum_[static_cast<std::size_t>(b)] += v;
    ++count_[static_cast<std::size_t>(b)];
  }
  PathOffset modes() const {
    std::array<Vec3, kBins> mean;
    for (int b = 0; b < kBins; ++b) {
      int near = -1;
      for (int d = 0; d < kBins && near < 0; ++d) {
        if (b - d >= 0 && count_[static_cast<std::size_t>(b - d)]) near = b - d;
        else if (b + d < kBins && count_[static_cast<std::size_t>(b + d)]) near = b + d;
      }
      const auto n = static_cast<std::size_t>(near);
      mean[static_cast<std::size_t>(b)] = near < 0 ? Vec3(Vec3::Zero()) : Vec3(sum_[n] / static_cast<double>(count_[n]));
    }
    PathOffset o;
    for (int j = 0; j < kModes; ++j) {
      Vec3 a = Vec3::Zero();
      for (int b = 0; b < kBins; ++b) a += mean[static_cast<std::size_t>(b)] * std::sin((j + 1) * M_PI * (b + 0.5) / kBins);
      o.a[static_cast<std::size_t>(j)] = 2.0 * a / kBins;
    }
    return o;
  }

 private:
  std::array<Vec3, kBins> sum_;
  std::array<int, kBins> count_{};
};

/// The operator's view, `delay` ticks late: the tip and the point it intended then, per slot
/// of a ring indexed by the tick.
class DelayedView {
 public:
  DelayedView(int delay, const Vec3& tip0)
      : tip_(static_cast<std::size_t>(delay), tip0),
        aim_(static_cast<std::size_t>(delay), tip0),
        s_(static_cast<std::size_t>(delay), 0.0) {}
  std::size_t slot(std::uint64_t k) const { return k % tip_.size(); }
  /// The error the operator sees in `slot`; while moving, only its part across the path.
  Vec3 error(std::size_t slot, bool moving, const World& w) const {
    Vec3 e = aim_[slot] - tip_[slot];
    if (moving) {
      const Vec3 dir = w.tangent(s_[slot]);
      e -= e.dot(dir) * dir;
    }
    return e;
  }
  void see(std::size_t slot, const Vec3& tip, const Vec3& aim, double s) {
    tip_[slot] = tip;
    aim_[slot] = aim;
    s_[slot] = s;
  }

 private:
  std::vector<Vec3> tip_, aim_;
  std::vector<double> s_;
};

/// The telemetry record of simulated tick k (1 ms apart, puncture phase, pedal and clutch held)
/// without its positions, which the caller fills in.
telemetry::TickRecord trial_record(std::uint64_t k, bool guided, bool inside, const kin::IkResult& ik, const kin::Joints& q,
                                   const kin::Joints& q_cmd) {
  telemetry::TickRecord r;
  r.t_ns = static_cast<std::int64_t>(k) * 1'000'000;
  r.tick = k;
  r.tick_ns = 1'000'000;
  r.flags = static_cast<std::uint16_t>(telemetry::kPedal | telemetry::kClutch | (inside ? telemetry::kInside : 0) |
                                       (guided ? telemetry::kGuidance : 0));
  r.phase = 2;  // puncture
  r.ik_status = static_cast<std::uint8_t>(ik.status);
  for (int j = 0; j < kin::kJoints; ++j) {
    r.q_measured[static_cast<std::size_t>(j)] = q[j];
    r.q_command[static_cast<std::size_t>(j)] = q_cmd[j];
  }
  return r;
}

}  // namespace

Vec3 PathOffset::at(double s) const {
  Vec3 o = Vec3::Zero();
  for (int j = 0; j < kModes; ++j) o += a[static_cast<std::size_t>(j)] * std::sin((j + 1) * M_PI * s);
  return o;
}

double PathOffset::rms() const {
  double sq = 0;
  for (const Vec3& v : a) sq += v.squaredNorm();
  return std::sqrt(sq / 2.0);
}

Operator expert_operator() {
  Operator e;
  e.hand.bandwidth = 8.0;
  e.hand.tremor = 0.0001;
  e.hand.tremor_hz = 9.0;
  e.hand.noise = 0.00005;
  e.hand.drift = 0.0;
  e.hand.compliance = 0.004;
  e.visual_gain = 3.0;
  e.visual_leak = 1.0;
  e.visual_delay = 0.12;
  e.movement_time = 4.0;
  return e;  // knowledge: zero, it knows the path
}

// ---------------------------------------------------------------------------- the world

std::size_t World::segment_at(double arc) const {
  const auto it = std::upper_bound(arc_.begin(), arc_.end(), arc);
  const std::size_t i = it == arc_.begin() ? 0 : static_cast<std::size_t>(it - arc_.begin()) - 1;
  return std::min(i, reference_.size() - 2);
}

Vec3 World::planned(double s) const {
  const double arc = arc_at(std::clamp(s, 0.0, 1.0));
  const std::size_t i = segment_at(arc);
  const double len = arc_[i + 1] - arc_[i];
  const double t = len > 0 ? std::clamp((arc - arc_[i]) / len, 0.0, 1.0) : 0.0;
  return reference_[i] + t * (reference_[i + 1] - reference_[i]);
}

Vec3 World::tangent(double s) const {
  const std::size_t i = segment_at(arc_at(std::clamp(s, 0.0, 1.0)));
  return (reference_[i + 1] - reference_[i]).normalized();
}

Projection World::project(const Vec3& p) const {
  Projection best;
  best.distance = 1e300;
  for (std::size_t i = 0; i + 1 < reference_.size(); ++i) {
    const Vec3 ab = reference_[i + 1] - reference_[i];
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0 ? std::clamp((p - reference_[i]).dot(ab) / l2, 0.0, 1.0) : 0.0;
    const Vec3 q = reference_[i] + t * ab;
    const double d = (p - q).norm();
    if (d < best.distance) {
      best.distance = d;
      best.point = q;
      best.tangent = l2 > 0 ? Vec3(ab / std::sqrt(l2)) : Vec3(Vec3::UnitZ());
      best.s = (arc_[i] + t * (arc_[i + 1] - arc_[i]) - start_arc_) / (arc_.back() - start_arc_);
    }
  }
  best.s = std::clamp(best.s, 0.0, 1.0);
  return best;
}

PathOffset World::offset_of(const std::vector<Vec3>& points) const {
  OffsetBins bins;
  for (const Vec3& p : points) {
    const Projection pr = project(p);
    const Vec3 d = p - pr.point;
    bins.add(pr.s, d - d.dot(pr.tangent) * pr.tangent);
  }
  return bins.modes();
}

World::World(const WorldOptions& o, const std::function<void(const std::string&)>& log) {
  auto say = [&](const std::string& m) {
    if (log) log(m);
  };
  scenario_ = plan::load_scenario(o.scenario_file);
  const config::RobotConfig rc = config::load_robot_config(o.robot_file);
  field_cfg_ = field::load_field_config(o.field_file);
  const kin::JointLimits& lim = *rc.find_limits("default");
  ik_ = std::make_unique<kin::RcmIk>(rc.chain, lim, rc.ik);
  assess_.lower = lim.lower, assess_.upper = lim.upper;

  say("planning " + scenario_.entries.front().name + " to " + scenario_.targets.front().name + " in " + o.scenario_file);
  const plan::PlanResult r = plan::plan(scenario_, 0, 0, scenario_.planner, o.threads);
  if (r.front.empty()) throw std::runtime_error(o.scenario_file + ": no feasible path from the first entry to the first target");
  const plan::Candidate& c = r.front[static_cast<std::size_t>(plan::pick(r.front, plan::PickMode::knee))];
  reference_ = plan::sample_path(c.control, 200);
  arc_.assign(reference_.size(), 0.0);
  for (std::size_t i = 1; i < reference_.size(); ++i) arc_[i] = arc_[i - 1] + (reference_[i] - reference_[i - 1]).norm();
  start_arc_ = kStartDepth;
  start_ = planned(0.0);
  std::string why;
  if (plan::first_unreachable(*ik_, entry(), plan::sample_path(c.control, 25), &why) >= 0) {
    throw std::runtime_error(o.scenario_file + ": the arm cannot follow the planned path: IK " + why);
  }
  const kin::IkResult q0 = ik_->solve_cold(kin::TwoPointTarget::through_entry(start_, entry()));
  if (!q0.usable()) throw std::runtime_error(o.scenario_file + ": no IK solution at the start of the path");
  q_start_ = q0.q;

  say("recording " + std::to_string(o.demonstrations) + " expert demonstration(s)");
  std::vector<field::Demonstration> demos;
  for (int k = 0; k < o.demonstrations; ++k) {
    TrialOutcome d = run_trial(*this, expert_operator(), false, o.seed * 1000003u + static_cast<std::uint64_t>(k), 1);
    field::Demonstration demo;
    demo.source = "expert demonstration " + std::to_string(k + 1);
    demo.points = d.tip_path;
    for (std::size_t i = 0; i < demo.points.size(); ++i) demo.t.push_back(static_cast<double>(i) * kDt);
    demos.push_back(std::move(demo));
    demos_.push_back(std::move(d));
  }

  const std::vector<field::KernelPoint> pts = field::kernel_points(demos, field_cfg_.params);
  Vec3 lo = pts.front().p, hi = pts.front().p;
  for (const field::KernelPoint& k : pts) lo = lo.cwiseMin(k.p), hi = hi.cwiseMax(k.p);
  lo -= Vec3::Constant(field_cfg_.margin);
  hi += Vec3::Constant(field_cfg_.margin);
  field::GridSpec grid;
  grid.origin = lo;
  grid.spacing = (hi - lo).maxCoeff() / (field_cfg_.resolution - 1);
  for (int a = 0; a < 3; ++a) grid.dims[a] = std::max(2, static_cast<int>(std::ceil((hi[a] - lo[a]) / grid.spacing - 1e-9)) + 1);
  say("building the field: " + std::to_string(pts.size()) + " kernel points, grid " + std::to_string(grid.dims[0]) + "x" +
      std::to_string(grid.dims[1]) + "x" + std::to_string(grid.dims[2]));
  grid_ = field::build_field(pts, grid, field_cfg_.params, o.threads);
  grid_.demo_hash = field::hash_points(demos);
  lookup_ = std::make_unique<field::FieldLookup>(grid_, field_cfg_.outside, field_cfg_.max_force);
}

// ---------------------------------------------------------------------------- one trial

TrialOutcome run_trial(const World& w, const Operator& op, bool guided, std::uint64_t seed, int keep_every) {
  if (guided && !w.lookup()) throw std::logic_error("run_trial: a guided trial before the field is built");
  TrialOutcome out;
  out.guided = guided;
  const kin::Chain& chain = w.ik().chain();
  const Vec3 entry = w.entry(), goal = w.goal(), tip0 = w.start();
  const Vec3 skin_normal = w.scenario().skin.normal;
  const double goal_radius = w.assess_options().goal_radius;
  const double t_end = op.movement_time + kOvertime;
  const int delay = std::max(1, static_cast<int>(std::lround(op.visual_delay / kDt)));

  hal::falcon::OperatorHand hand(op.hand, kHandAnchor, static_cast<unsigned>(seed ^ (seed >> 32)));
  kin::Joints q_cmd = w.start_joints(), q = q_cmd;
  kin::ChainState cs;
  DelayedView seen(delay, tip0);
  Vec3 correction = Vec3::Zero(), force = Vec3::Zero(), prev_tip = tip0;
  std::vector<telemetry::TickRecord> records;
  records.reserve(static_cast<std::size_t>(t_end / kDt) + 2);
  OffsetBins executed, felt;
  double reached_at = -1;

  for (std::uint64_t k = 0;; ++k) {
    const double t = static_cast<double>(k) * kDt;
    const bool moving = t < op.movement_time;
    const double s = min_jerk(t / op.movement_time);
    const Vec3 intended = w.planned(s) + op.knowledge.at(s);
    const std::size_t slot = seen.slot(k);
    const Vec3 error = seen.error(slot, moving, w);
    correction += kDt * (op.visual_gain * error - (moving ? op.visual_leak : 0.0) * correction);
    hand.step(kDt, kHandAnchor + (intended + correction - tip0) / kScale, force);
    const Vec3 tip_target = tip0 + kScale * (hand.position() - kHandAnchor);

    const kin::IkResult ik = w.ik().solve(kin::TwoPointTarget::through_entry(tip_target, entry), q_cmd);
    if (ik.usable()) q_cmd = ik.q;
    else ++out.ik_unusable;
    q += std::min(1.0, kArmBandwidth * kDt) * (q_cmd - q);
    chain.forward(q, (tip_target - entry).norm(), cs);
    const Vec3 tip = cs.tip;
    const Vec3 v = (tip - prev_tip) / kDt;
    force = guided ? w.lookup()->force(tip, v).force : Vec3::Zero();

    const Projection pr = w.project(tip);
    const Vec3 dev = tip - pr.point;
    executed.add(pr.s, dev - dev.dot(pr.tangent) * pr.tangent);
    if (guided) felt.add(pr.s, (force - force.dot(pr.tangent) * pr.tangent) / w.stiffness_at(tip));

    const bool inside = (tip - entry).dot(skin_normal) < 0;
    telemetry::TickRecord r = trial_record(k, guided, inside, ik, q, q_cmd);
    r.tip = arr(tip);
    r.tip_target = arr(tip_target);
    r.device = arr(hand.position());
    r.force = arr(force);
    r.rcm_deviation = (entry - tip).cross(cs.shaft_direction).norm();
    r.tip_error = (tip - tip_target).norm();
    r.path_deviation = pr.distance;
    r.depth = (tip - entry).norm();
    records.push_back(r);
    if (keep_every > 0 && k % static_cast<std::uint64_t>(keep_every) == 0) out.tip_path.push_back(tip);

    seen.see(slot, tip, moving ? intended : goal, s);
    prev_tip = tip;
    if (reached_at < 0 && (tip - goal).norm() <= goal_radius) reached_at = t;
    if ((reached_at >= 0 && t >= reached_at + kHold) || t >= t_end) break;
  }
  out.ticks = static_cast<int>(records.size());
  out.metrics = evaluate_trial(records, w.reference(), goal, w.assess_options());
  out.executed = executed.modes();
  out.felt = felt.modes();
  return out;
}

}  // namespace pcnl::assess::study
