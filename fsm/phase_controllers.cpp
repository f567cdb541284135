#include "fsm/phase_controllers.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

namespace pcnl::fsm {

namespace {
constexpr double kShaft = 0.03;          // [m] outside the body: shaft point behind the tip on the axis
constexpr double kInsideDepth = 1e-3;    // [m] beyond this the shaft passes through the entry point
constexpr double kTeleopSpeed = 0.03;    // [m/s] the teleoperated tip's speed limit
constexpr double kMinNavDepth = 0.005;   // [m] teleoperation never pulls the tip out of the body
constexpr double kSettledJoint = 0.004;  // [rad] approach done: every joint this close
constexpr int kStillTicks = 50;          // aligned: still for this many ticks
constexpr std::size_t kWindow = 40;      // route points searched around the last nearest one
// Setup's speeds are [setup] max_tip_speed_mm_s and max_pivot_rate_deg_s (src/reg/setup_config.hpp).
constexpr int kSetupSamples = 16;         // FK samples along a setup move's joint path
constexpr double kSetupLift = 0.015;      // [m] a re-seating move withdraws the tip this far first
// Setup teleop's handle (device frame): what counts as a deliberate motion and as rest.
constexpr double kHandFilter = 0.1;   // [s] low-pass of the hand: tremor (8–12 Hz) is not motion
constexpr double kEngage = 0.002;     // [m] the hand this far from its resting point engages
constexpr double kIdleMove = 3e-4;    // [m] the hand within this of where it stopped, for kIdleTime, rests …
constexpr double kIdleTime = 0.3;     // [s] … (a slow drift rests too: its resting point moves with it)
constexpr int kIdleCap = 1 << 20;     // idle ticks counted up to this (no overflow)
constexpr double kPivotLever = 0.05;  // [m] pivot mode: the hand moves the shaft this far behind the tip
constexpr double kMaxLag = 1e-3;      // [m] translate mode: the tip trails the hand's target by this + the dead-band's scaled catch-up
constexpr double kSetupJointSpeed = 30.0 * M_PI / 180.0;  // [rad/s] teleop's joints (safety.toml's joint speed limits ≥ 45°/s)

double min_jerk(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * x * (10 - 15 * x + 6 * x * x);
}

double segment_distance(const kin::Vec3& p, const kin::Vec3& a, const kin::Vec3& b) {
  const kin::Vec3 d = b - a;
  const double l2 = d.squaredNorm();
  const double t = l2 > 0 ? std::clamp((p - a).dot(d) / l2, 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}
}  // namespace

PhaseControllers::PhaseControllers(const kin::ChainParams& chain, const kin::JointLimits& limits, const kin::IkParams& ik,
                                   const config::TeleopConfig& teleop, const config::PhaseConfig& phases, double period)
    : chain_(chain), ik_(chain, limits, ik), map_(teleop), ph_(phases), dt_(period) {}

void PhaseControllers::observe(const kin::Vec3& tip, const kin::Vec3& entry) noexcept {
  live_.tip = tip;
  if (route_) {
    if ((tip - entry).dot(route_->axis) > 0) live_.tip += offset_;  // the bend the tissue holds
    const kin::Vec3 t = live_.tip;
    live_.depth = (t - entry).dot(route_->axis);
    live_.path_deviation = deviation(t);
    live_.at_stone = (t - route_->stone).norm() <= ph_.goal_radius;
  }
  live_.force = kin::Vec3::Zero();
  live_.teleop = live_.autonomous = live_.aligning = live_.guidance = live_.solved = false;
}

void PhaseControllers::update(const MotionInput& in, MotionDemand& out) noexcept {
  live_.tip = in.fk.tip;
  live_.force = kin::Vec3::Zero();
  live_.teleop = live_.autonomous = live_.aligning = live_.guidance = live_.solved = false;
  live_.clutch = (in.haptic.buttons >> map_.clutch_button) & 1u;
  handle_velocity(in.haptic);
  if (in.entered) {
    q_last_ = in.arm.measured_js;
    t_ = 0.0;
  }
  if (in.mode == MotionMode::setup) return setup_motion(in, out);  // needs no route
  if (!route_) {  // nothing to follow: hold (the machine does not start a procedure without a plan)
    out.has_target = false;
    return;
  }
  // Inside the body the tip keeps the bend last estimated until a mode says better.
  if ((in.fk.tip - in.entry_point).dot(route_->axis) > 0) live_.tip = in.fk.tip + offset_;
  switch (in.mode) {
    case MotionMode::approach: approach(in, out); break;
    case MotionMode::insert_auto: follow_route(in, out, true); break;
    case MotionMode::retract: follow_route(in, out, false); break;
    case MotionMode::align: align(in, out); break;
    case MotionMode::insert_teleop:
    case MotionMode::teleop: teleoperate(in, out); break;
    default: out.has_target = false; break;
  }
  live_.depth = (live_.tip - in.entry_point).dot(route_->axis);
  live_.path_deviation = deviation(live_.tip);
  live_.at_stone = (live_.tip - route_->stone).norm() <= ph_.goal_radius;
  offset_ = live_.tip - in.fk.tip;
  const double n = out.force.norm();
  if (!(n <= force_limit_)) out.force = n > 0 && std::isfinite(n) ? kin::Vec3(out.force * (force_limit_ / n)) : kin::Vec3::Zero();
  live_.force = out.force;
}

void PhaseControllers::solve(const kin::TwoPointTarget& t, const kin::Vec3& planned, MotionDemand& out) noexcept {
  const kin::IkResult r = ik_.solve(t, q_last_);
  live_.ik = r.status;
  live_.solved = true;
  out.ik_failed = !r.usable();
  out.has_target = r.usable();
  if (r.usable()) q_last_ = r.q;
  out.q_target = q_last_;
  out.tip_target = planned;
  live_.planned = planned;
}

// ----------------------------------------------------------------------------- approach

void PhaseControllers::approach(const MotionInput& in, MotionDemand& out) noexcept {
  const kin::Joints& goal = route_->q_standoff;
  if (in.entered) {
    q_from_ = in.arm.measured_js;
    const double span = (goal - q_from_).cwiseAbs().maxCoeff();
    duration_ = std::max(0.5, 1.875 * span / ph_.approach_speed);  // min-jerk peak speed = 1.875 × mean
  }
  t_ += dt_;
  const double x = min_jerk(t_ / duration_);
  const kin::Joints q = q_from_ + x * (goal - q_from_);
  chain_.forward(q, kShaft, fk_);
  out.has_target = true;
  out.q_target = q;
  out.tip_target = fk_.tip;
  q_last_ = q;
  live_.planned = fk_.tip;
  live_.aim = route_->standoff;
  live_.autonomous = true;
  out.goal_reached = t_ >= duration_ && (in.arm.measured_js - goal).cwiseAbs().maxCoeff() < kSettledJoint;
}

// ----------------------------------------------------------------------------- setup

void PhaseControllers::set_chain(const kin::ChainParams& chain) noexcept {
  chain_ = kin::Chain(chain);
  const kin::RcmIk ik(chain, ik_.limits(), ik_.params());
  ik_ = ik;
}

// The joint path's tip length and flange turn, sampled: the duration keeps both under the setup
// limits at the minimum-jerk peak (1.875 × the mean speed), and every joint under the approach speed.
double PhaseControllers::setup_leg_duration(const kin::Joints& from, const kin::Joints& to) noexcept {
  double length = 0.0, turn = 0.0;
  kin::ChainState a, b;
  chain_.forward(from, kShaft, a);
  for (int k = 1; k <= kSetupSamples; ++k) {
    chain_.forward(from + (to - from) * (static_cast<double>(k) / kSetupSamples), kShaft, b);
    length += (b.tip - a.tip).norm();
    const Eigen::AngleAxisd d(a.flange_rotation.transpose() * b.flange_rotation);
    turn += std::abs(d.angle());
    a = b;
  }
  const double span = (to - from).cwiseAbs().maxCoeff();
  const double mean = std::max({length / setup_cfg_.max_tip_speed, turn / setup_cfg_.max_pivot_rate, span / ph_.approach_speed});
  return std::max(0.3, 1.875 * mean);
}

bool PhaseControllers::withdrawn(const kin::Joints& q, double back, kin::Joints& out) const noexcept {
  kin::ChainState s;
  chain_.forward(q, kShaft, s);
  const kin::Vec3 tip = s.tip - back * s.shaft_direction;
  const kin::IkResult r = ik_.solve({tip, tip - kShaft * s.shaft_direction, kShaft}, q);
  if (!r.usable()) return false;
  out = r.q;
  return true;
}

double PhaseControllers::set_setup_goal(const kin::Joints& from, const kin::Joints& to, bool lift) noexcept {
  kin::Joints at = from;
  int n = 0;
  double total = 0.0;
  auto leg = [&](const kin::Joints& end) {
    const double d = setup_leg_duration(at, end);
    setup_next_[static_cast<std::size_t>(n)] = end;
    setup_next_duration_[static_cast<std::size_t>(n)] = d;
    ++n, total += d, at = end;
  };
  kin::Joints up, over;
  if (lift && withdrawn(from, kSetupLift, up)) leg(up);
  if (lift && withdrawn(to, kSetupLift, over)) leg(over);
  leg(to);
  setup_next_legs_ = n;
  setup_pending_ = true;
  return total;
}

void PhaseControllers::setup_motion(const MotionInput& in, MotionDemand& out) noexcept {
  const bool button = (in.haptic.buttons >> setup_cfg_.pivot_button) & 1u;
  if (in.entered) {  // hold where the arm is
    setup_from_ = setup_goal_ = in.arm.measured_js;
    setup_t_ = setup_duration_ = 0.0;
    setup_legs_ = setup_leg_ = 0;
    hand_f_ = in.haptic.measured_cp;
    pivot_ = false;
    pivot_held_ = button;  // a button held on entry is not a press
    setup_handle_rests();
  }
  hand_f_ += std::min(1.0, dt_ / kHandFilter) * (in.haptic.measured_cp - hand_f_);
  const bool press = button && !pivot_held_;
  pivot_held_ = button;
  if (setup_pending_) {  // a new move: from where the last setpoint was
    setup_from_ = setup_goal_ = in.entered ? in.arm.measured_js : q_last_;
    setup_leg_end_ = setup_next_;
    setup_leg_duration_ = setup_next_duration_;
    setup_legs_ = setup_next_legs_;
    setup_leg_ = 0;
    setup_t_ = setup_duration_ = 0.0;
    setup_pending_ = false;
  }
  if (setup_t_ >= setup_duration_ && setup_leg_ < setup_legs_) {  // the next leg, from the last one's end
    setup_from_ = setup_goal_;
    setup_goal_ = setup_leg_end_[static_cast<std::size_t>(setup_leg_)];
    setup_duration_ = setup_leg_duration_[static_cast<std::size_t>(setup_leg_)];
    setup_t_ = 0.0;
    ++setup_leg_;
  }
  const bool moving = setup_t_ < setup_duration_;
  if (!moving && setup_teleop_allowed_) {
    setup_teleop(in, press);
  } else {  // a console move (or no teleop here): the handle is ignored, its anchors follow it
    setup_handle_rests();
    setup_t_ = std::min(setup_t_ + dt_, std::max(setup_duration_, dt_));
    const double x = setup_duration_ > 0 ? min_jerk(setup_t_ / setup_duration_) : 1.0;
    q_last_ = setup_from_ + x * (setup_goal_ - setup_from_);
  }
  chain_.forward(q_last_, kShaft, fk_);
  out.has_target = true;
  out.q_target = q_last_;
  out.tip_target = fk_.tip;
  live_.planned = fk_.tip;
  live_.aim = fk_.tip;
  live_.teleop = tele_engaged_;
  live_.pivot = pivot_;
}

void PhaseControllers::setup_handle_rests() noexcept {
  tele_engaged_ = false;
  rest_ = idle_ref_ = hand_f_;
  idle_ticks_ = 0;
}

void PhaseControllers::setup_teleop(const MotionInput& in, bool pivot_press) noexcept {
  const kin::Vec3& hand = in.haptic.measured_cp;
  if (pivot_press) {  // the mode changes; the new one anchors afresh
    pivot_ = !pivot_;
    ++pivot_toggles_;
    setup_handle_rests();
  }
  // At rest: the (filtered) hand within kIdleMove of where it stopped, for kIdleTime.
  if ((hand_f_ - idle_ref_).norm() > kIdleMove) idle_ref_ = hand_f_, idle_ticks_ = 0;
  else idle_ticks_ = std::min(idle_ticks_ + 1, kIdleCap);
  const bool resting = static_cast<double>(idle_ticks_) * dt_ >= kIdleTime;
  if (!tele_engaged_) {
    if (live_.clutch) rest_ = hand_f_;
    else if (resting) rest_ = idle_ref_;
    if (live_.clutch || (hand_f_ - rest_).norm() <= kEngage) return;  // at rest: hold q_last_
    // Engaged: from where the last setpoint put the tool, the hand measured from where it rested.
    chain_.forward(q_last_, kShaft, fk_);
    tele_engaged_ = true;
    tip_cmd_ = tip_anchor_ = fk_.tip;
    u_cmd_ = u_anchor_ = fk_.shaft_direction;
    dev_anchor_ = rest_;
  }
  const kin::Vec3 tip_before = tip_cmd_, u_before = u_cmd_;
  bool caught_up = true;
  if (live_.clutch) {  // decoupled: the tool holds, the anchors follow the hand
    dev_anchor_ = hand;
    tip_anchor_ = tip_cmd_;
    u_anchor_ = u_cmd_;
  } else if (!pivot_) {
    const kin::Vec3 want = tip_anchor_ + setup_cfg_.teleop_scale * (map_.device_to_base * (hand - dev_anchor_));
    const kin::Vec3 d = want - tip_cmd_;
    const double step = setup_cfg_.max_tip_speed * dt_;
    tip_cmd_ = d.norm() <= step ? want : kin::Vec3(tip_cmd_ + step * d.normalized());
    // The tip may trail the hand by kMaxLag (the dead-band's own catch-up fits); a hand that ran
    // further ahead re-anchors, so that the tip does not carry on long after the hand stopped.
    const kin::Vec3 lag = want - tip_cmd_;
    const double max_lag = kMaxLag + 2.0 * setup_cfg_.teleop_scale * kEngage;
    if (lag.norm() > max_lag) tip_anchor_ -= (lag.norm() - max_lag) * lag.normalized();
  } else {
    kin::Vec3 d = map_.device_to_base * (hand - dev_anchor_);
    d -= d.dot(u_anchor_) * u_anchor_;  // along the shaft the hand does nothing
    const kin::Vec3 want = (kPivotLever * u_anchor_ - d).normalized();
    const kin::Vec3 axis = u_cmd_.cross(want);
    const double angle = std::atan2(axis.norm(), u_cmd_.dot(want));
    const double step = setup_cfg_.max_pivot_rate * dt_;
    if (angle <= step || axis.norm() < 1e-12) {
      u_cmd_ = want;
    } else {  // turns at the rate limit toward the hand's direction
      u_cmd_ = (Eigen::AngleAxisd(step, axis.normalized()) * u_cmd_).normalized();
      caught_up = false;
    }
  }
  kin::IkResult r = ik_.solve({tip_cmd_, tip_cmd_ - kShaft * u_cmd_, kShaft}, q_last_);
  // Every joint within kSetupJointSpeed: near a wrist singularity a small turn of the tool is a
  // large one of the wrist; this tick's step shrinks to fit (one more solve), the tool slows.
  const double q_step = kSetupJointSpeed * dt_;
  const double span = r.usable() ? (r.q - q_last_).cwiseAbs().maxCoeff() : 0.0;
  if (span > q_step) {
    const double f = q_step / span;
    tip_cmd_ = tip_before + f * (tip_cmd_ - tip_before);
    u_cmd_ = (u_before + f * (u_cmd_ - u_before)).normalized();
    r = ik_.solve({tip_cmd_, tip_cmd_ - kShaft * u_cmd_, kShaft}, q_last_);
    caught_up = false;
    if (r.usable() && (r.q - q_last_).cwiseAbs().maxCoeff() > 2.0 * q_step) {  // still too fast: wait here
      tip_cmd_ = tip_before, u_cmd_ = u_before;
      r.q = q_last_;
    }
  }
  live_.ik = r.status;
  live_.solved = true;
  if (r.usable()) {
    q_last_ = r.q;
  } else {  // out of reach: hold the last reachable pose, the hand anchored there
    tip_cmd_ = tip_anchor_ = tip_before;
    u_cmd_ = u_anchor_ = u_before;
    dev_anchor_ = hand;
  }
  setup_from_ = setup_goal_ = q_last_;  // a hold after the teleop holds here
  if (caught_up && resting) tele_engaged_ = false, rest_ = idle_ref_;  // lets go: the hand rests
}

// ----------------------------------------------------------------------------- the route

kin::TwoPointTarget PhaseControllers::route_target(double s, kin::Vec3& tip, kin::Vec3& deflection) noexcept {
  const auto& r = route_->route;
  const std::size_t n = r.size();
  cursor_ = std::min(cursor_, n - 1);
  while (cursor_ + 1 < n && r[cursor_ + 1].s <= s) ++cursor_;  // bounded by n, moves ≤ a few per tick
  while (cursor_ > 0 && r[cursor_].s > s) --cursor_;
  if (cursor_ + 1 >= n) {
    tip = r.back().tip;
    deflection = r.back().deflection;
    return r.back().target;
  }
  const plan::RoutePoint& a = r[cursor_];
  const plan::RoutePoint& b = r[cursor_ + 1];
  const double u = std::clamp((s - a.s) / std::max(1e-12, b.s - a.s), 0.0, 1.0);
  tip = a.tip + u * (b.tip - a.tip);
  deflection = a.deflection + u * (b.deflection - a.deflection);
  kin::TwoPointTarget t;
  t.tip = a.target.tip + u * (b.target.tip - a.target.tip);
  t.shaft_point = a.target.shaft_point + u * (b.target.shaft_point - a.target.shaft_point);
  t.depth = (t.tip - t.shaft_point).norm();
  return t;
}

std::size_t PhaseControllers::nearest_target(const kin::Vec3& rigid_tip) const noexcept {
  const auto& r = route_->route;
  std::size_t best = 0;
  double best_d = 1e300;
  for (std::size_t i = 0; i < r.size(); ++i) {  // once per phase entry, bounded by the route
    const double d = (r[i].target.tip - rigid_tip).norm();
    if (d < best_d) best_d = d, best = i;
  }
  return best;
}

void PhaseControllers::follow_route(const MotionInput& in, MotionDemand& out, bool forward) noexcept {
  const auto& r = route_->route;
  const double s_end = r.back().s;
  if (in.entered) {
    const std::size_t best = nearest_target(in.fk.tip);  // start where the arm is
    cursor_ = via_index_ = best;
    s_ = r[best].s;
    // A withdrawal first comes straight back to the route's nearest point (the arm's rigid tip
    // there: the IK target, not the planned, deflected, tip), then retraces the route from
    // there: from the kidney that is the calyx end; from mid-puncture (an abort) the point the
    // tool has reached, so the tool leaves along the track it came in on and keeps the
    // clearances the plan was checked for (an earlier version went to the calyx end first,
    // cutting the route's curve: 2.4 mm from the phantom's rod, margin 5 mm).
    via_ = r[best].target.tip;
    via_done_ = forward || (in.fk.tip - via_).norm() < 1e-4;
    if (!via_done_) tip_cmd_ = in.fk.tip;
  }
  live_.autonomous = true;
  if (!via_done_) {
    const kin::Vec3 d = via_ - tip_cmd_;
    const double step = ph_.retract_speed * dt_;
    tip_cmd_ = d.norm() <= step ? via_ : kin::Vec3(tip_cmd_ + step * d.normalized());
    via_done_ = (tip_cmd_ - via_).norm() < 1e-9;
    live_.aim = via_;
    const kin::Vec3& bend = r[via_index_].deflection;
    if (route_->compensated) live_.tip = in.fk.tip + bend;
    solve(teleop_target(tip_cmd_, in.entry_point), route_->compensated ? kin::Vec3(tip_cmd_ + bend) : tip_cmd_, out);
    return;
  }
  s_ = forward ? std::min(s_end, s_ + ph_.insert_speed * dt_) : std::max(0.0, s_ - ph_.retract_speed * dt_);
  kin::Vec3 planned, deflection;
  const kin::TwoPointTarget t = route_target(s_, planned, deflection);
  live_.tip = in.fk.tip + (route_->compensated ? deflection : kin::Vec3::Zero());
  live_.aim = forward ? r.back().tip : r.front().tip;
  solve(t, planned, out);
  const bool at_end = forward ? s_ >= s_end : s_ <= 0.0;
  out.goal_reached = out.has_target && at_end && (in.fk.tip - t.tip).norm() < ph_.settle;
}

// ----------------------------------------------------------------------------- teleoperation

void PhaseControllers::handle_velocity(const hal::HapticSample& h) noexcept {
  if (!have_handle_) last_handle_ = h.measured_cp, have_handle_ = true;
  const kin::Vec3 v = (h.measured_cp - last_handle_) / dt_;
  handle_velocity_ += 0.02 * (v - handle_velocity_);  // ~50 ms low-pass: tremor is not motion
  last_handle_ = h.measured_cp;
}

void PhaseControllers::align(const MotionInput& in, MotionDemand& out) noexcept {
  const kin::Vec3 e = map_.handle_home - in.haptic.measured_cp;
  out.force = map_.align_stiffness * e - 4.0 * handle_velocity_;
  out.has_target = false;
  live_.aligning = true;
  live_.aim = in.fk.tip;
  const bool still = e.norm() < map_.align_tolerance && handle_velocity_.norm() < map_.align_speed;
  still_ticks_ = still ? still_ticks_ + 1 : 0;
  out.aligned = still_ticks_ >= kStillTicks && in.haptic.homed;
  if (in.entered) still_ticks_ = 0;
}

kin::TwoPointTarget PhaseControllers::teleop_target(const kin::Vec3& tip, const kin::Vec3& entry) const noexcept {
  const double depth = (tip - entry).dot(route_->axis);
  if (depth > kInsideDepth) return kin::TwoPointTarget::through_entry(tip, entry);
  return {tip, tip - kShaft * route_->axis, kShaft};
}

void PhaseControllers::teleoperate(const MotionInput& in, MotionDemand& out) noexcept {
  if (in.mode == MotionMode::insert_teleop) return guided_insertion(in, out);
  const kin::Vec3& hand = in.haptic.measured_cp;
  if (in.entered) {
    tip_cmd_ = in.fk.tip;
    dev_anchor_ = hand;
    tip_anchor_ = tip_cmd_;
    last_tip_ = in.fk.tip;
    tip_velocity_.setZero();
  }
  live_.teleop = true;
  // Beyond the calyx the tissue holds the tool's bend: the tip is the rigid tip plus the
  // deflection the model predicted at the end of the route.
  const kin::Vec3 bend = route_->compensated ? route_->route.back().deflection : kin::Vec3::Zero();
  live_.tip = in.fk.tip + bend;
  if (live_.clutch) {  // decoupled: the tip holds, the anchors follow the hand
    dev_anchor_ = hand;
    tip_anchor_ = tip_cmd_;
  } else {
    kin::Vec3 want = tip_anchor_ + map_.scale * (map_.device_to_base * (hand - dev_anchor_));
    const double depth = (want - in.entry_point).dot(route_->axis);
    if (depth < kMinNavDepth) want += (kMinNavDepth - depth) * route_->axis;  // never out through the skin
    const kin::Vec3 d = want - tip_cmd_;
    const double step = kTeleopSpeed * dt_;
    tip_cmd_ = d.norm() <= step ? want : kin::Vec3(tip_cmd_ + step * d.normalized());
    if (d.norm() > step) {  // the hand ran ahead: re-anchor so that the tip does not lurch later
      tip_anchor_ += (tip_cmd_ - want);
    }
  }
  solve(teleop_target(tip_cmd_, in.entry_point), tip_cmd_ + bend, out);

  tip_velocity_ += 0.05 * ((in.fk.tip - last_tip_) / dt_ - tip_velocity_);
  last_tip_ = in.fk.tip;
  kin::Vec3 f_base = kin::Vec3::Zero();
  live_.aim = route_->stone;
  if (field_) {
    const field::GuidanceForce g = field_->force(live_.tip, tip_velocity_);
    f_base = g.force;
    live_.guidance = g.inside;
  }
  out.force = map_.device_to_base.transpose() * f_base;
}

// Guided teleoperated puncture: a virtual fixture on the route. The operator's hand, through
// the teleop mapping, says where the tip should go; only its progress along the route is taken
// (the route's own IK targets — bending-compensated — do the steering, so the RCM and the plan
// hold), and a spring renders the rest as a force pulling the hand back onto the route.
void PhaseControllers::guided_insertion(const MotionInput& in, MotionDemand& out) noexcept {
  const auto& r = route_->route;
  const kin::Vec3& hand = in.haptic.measured_cp;
  kin::Vec3 planned, deflection;
  if (in.entered) {
    const std::size_t best = nearest_target(in.fk.tip);
    cursor_ = best;
    s_ = r[best].s;
    dev_anchor_ = hand;
    tip_anchor_ = r[best].tip;
  }
  live_.teleop = true;
  live_.guidance = true;
  route_target(s_, planned, deflection);
  const kin::Vec3 want = tip_anchor_ + map_.scale * (map_.device_to_base * (hand - dev_anchor_));
  if (live_.clutch) {  // decoupled: the tip holds, the anchors follow the hand
    dev_anchor_ = hand;
    tip_anchor_ = planned;
  } else {
    // Progress along the local tangent, rate-limited, within the route.
    const std::size_t i = std::min(cursor_ + 1, r.size() - 1), j = i > 0 ? i - 1 : 0;
    const kin::Vec3 tangent = i > j ? kin::Vec3((r[i].tip - r[j].tip).normalized()) : route_->axis;
    const double ds = std::clamp((want - planned).dot(tangent), -kTeleopSpeed * dt_, kTeleopSpeed * dt_);
    s_ = std::clamp(s_ + ds, 0.0, r.back().s);
  }
  const kin::TwoPointTarget t = route_target(s_, planned, deflection);
  live_.tip = in.fk.tip + (route_->compensated ? deflection : kin::Vec3::Zero());
  live_.aim = r.back().tip;
  solve(t, planned, out);
  // The fixture: the hand is pulled toward the place that maps onto the route point.
  const kin::Vec3 f_base = map_.path_stiffness * (planned - want);
  out.force = map_.device_to_base.transpose() * f_base;
  out.goal_reached = out.has_target && s_ >= r.back().s && (in.fk.tip - t.tip).norm() < ph_.settle;
}

double PhaseControllers::deviation(const kin::Vec3& p) noexcept {
  // The reference path: the route inside the body, then the navigation reference to the stone.
  const auto& r = route_->route;
  const auto& nav = route_->nav;
  double best = 1e300;
  const std::size_t n = r.size();
  const std::size_t lo = nearest_ > kWindow ? nearest_ - kWindow : 0, hi = std::min(n, nearest_ + kWindow);
  for (std::size_t i = lo; i + 1 < hi; ++i) {
    const double d = segment_distance(p, r[i].tip, r[i + 1].tip);
    if (d < best) best = d, nearest_ = i;
  }
  if (hi + 1 >= n && !nav.empty()) {
    for (std::size_t i = 0; i + 1 < nav.size() && i < 256; ++i) best = std::min(best, segment_distance(p, nav[i], nav[i + 1]));
  }
  if (best > 1e299) {  // the window fell off the route (a jump): search it all once
    for (std::size_t i = 0; i + 1 < n; ++i) {
      const double d = segment_distance(p, r[i].tip, r[i + 1].tip);
      if (d < best) best = d, nearest_ = i;
    }
  }
  return best;
}

}  // namespace pcnl::fsm
