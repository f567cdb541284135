#include "test/support/procedure_env.hpp"

#include <gtest/gtest.h>

#include "test/support/kin_fixtures.hpp"

namespace pcnl::testing {

using fsm::MotionMode;
using fsm::ProcedureMachine;

const safety::SafetyLimits& safety_limits() {
  static const safety::SafetyLimits s = safety::load_safety_limits(repo_path("config/safety.toml"));
  return s;
}

// ------------------------------------------------------------------------- ScriptedMotion

ScriptedMotion::ScriptedMotion(const config::RobotConfig& cfg, const kin::JointLimits& limits, const kin::Vec3& entry,
                               const kin::Vec3& axis)
    : ik_(cfg.chain, limits, cfg.ik), entry_(entry), axis_(axis.normalized()) {}

kin::Joints ScriptedMotion::pose_above_entry(double height) const {
  const kin::Vec3 tip = entry_ - height * axis_;
  const kin::IkResult r = ik_.solve_cold({tip, tip - 0.03 * axis_, 0.03});
  EXPECT_TRUE(r.usable()) << "no IK for the pose " << height * 1e3 << " mm above the entry";
  return r.q;
}

void ScriptedMotion::update(const fsm::MotionInput& in, fsm::MotionDemand& out) noexcept {
  if (in.entered || in.mode != mode_) {  // start from where the arm is
    mode_ = in.mode;
    tip_cmd_ = in.fk.tip;
    q_last_ = in.arm.measured_js;
    ticks_in_mode_ = 0;
    // Withdrawal first brings the tip back onto the entry axis at its depth, then out along it.
    via_ = entry_ + std::max(0.0, (tip_cmd_ - entry_).dot(axis_)) * axis_;
    via_reached_ = in.mode != MotionMode::retract;
  }
  ++ticks_in_mode_;
  if (fsm::renders_force(in.mode)) out.force = force;
  if (in.mode == MotionMode::align) {
    out.aligned = auto_align && ticks_in_mode_ >= align_ticks;
    return;
  }

  kin::Vec3 goal = tip_cmd_;
  bool has_goal = true;
  switch (in.mode) {
    case MotionMode::approach: goal = entry_ - standoff * axis_; break;
    case MotionMode::retract:
      if (!via_reached_ && (tip_cmd_ - via_).norm() < 1e-12) via_reached_ = true;
      goal = via_reached_ ? kin::Vec3(entry_ - standoff * axis_) : via_;
      has_goal = via_reached_;
      break;
    case MotionMode::insert_auto:
    case MotionMode::insert_teleop: goal = entry_ + calyx_depth * axis_; break;
    case MotionMode::teleop: {  // a slow side-to-side wiggle about the calyx point
      const kin::Vec3 side = axis_.unitOrthogonal();
      goal = entry_ + calyx_depth * axis_ + 0.004 * std::sin(ticks_in_mode_ * dt * 2.0) * side;
      has_goal = false;
      break;
    }
    default: return;
  }
  const kin::Vec3 to_goal = goal - tip_cmd_;
  const double step = speed * dt;
  tip_cmd_ = to_goal.norm() <= step ? goal : kin::Vec3(tip_cmd_ + step * to_goal.normalized());

  // Outside the body the shaft is kept on the entry axis; inside it pivots about the entry.
  const double depth = (tip_cmd_ - entry_).dot(axis_);
  const kin::TwoPointTarget target = depth > 1e-3 ? kin::TwoPointTarget::through_entry(tip_cmd_, entry_)
                                                  : kin::TwoPointTarget{tip_cmd_, tip_cmd_ - 0.03 * axis_, 0.03};
  const kin::IkResult r = ik_.solve(target, q_last_);
  out.ik_failed = fail_ik || !r.usable();
  out.has_target = !out.ik_failed;
  if (r.usable()) q_last_ = r.q;
  out.q_target = q_override ? *q_override : r.q;
  out.tip_target = tip_override ? *tip_override : tip_cmd_;
  out.goal_reached = has_goal && out.has_target && (tip_cmd_ - goal).norm() < 1e-12;
}

// ------------------------------------------------------------------------- ProcedureEnv

const char* to_string(Place p) {
  switch (p) {
    case Place::standby: return "Standby";
    case Place::approach: return "Incision/Approach";
    case Place::await_incision: return "Incision/AwaitIncision";
    case Place::puncture_aligning: return "Puncture/Aligning";
    case Place::inserting: return "Puncture/Inserting(auto)";
    case Place::inserting_teleop: return "Puncture/Inserting(teleop)";
    case Place::at_calyx: return "Puncture/AtCalyx";
    case Place::navigation_aligning: return "Navigation/Aligning";
    case Place::teleop: return "Navigation/Teleop";
    case Place::withdrawing: return "Retraction/Withdrawing";
    case Place::complete: return "Retraction/Complete";
    case Place::paused_outside: return "Paused(outside)";
    case Place::paused_inside: return "Paused(inside)";
    case Place::safe_hold: return "Fault/SafeHold(abort)";
    case Place::estop: return "Fault/EStop(console)";
  }
  return "?";
}

ProcedureEnv::ProcedureEnv(fsm::PunctureMode mode)
    : cfg(robot_config()),
      joint_limits(*cfg.find_limits("default")),
      limits(safety_limits()),
      motion(cfg, joint_limits, entry, axis),
      runner({haptic, arm, node}, cfg.chain, joint_limits, limits, motion) {
  runner.set_puncture_mode(mode);
}

void ProcedureEnv::bring_up() {
  for (hal::Device* d : {static_cast<hal::Device*>(&haptic), static_cast<hal::Device*>(&arm), static_cast<hal::Device*>(&node)}) {
    ASSERT_EQ(d->configure(), hal::HalStatus::ok);
    ASSERT_EQ(d->activate(), hal::HalStatus::ok);
  }
  hal::HapticSample& h = haptic.sample();
  h.homed = true;
  h.measured_cp = kin::Vec3(0.0, 0.0, 0.11);
  hal::ArmSample& a = arm.sample();
  a.activated = a.homed = true;
  a.measured_js = motion.pose_above_entry(0.040);
  arm.follow_setpoints(true, 1e-3);
  hal::SafetyNodeSample& n = node.sample();
  n.operational = n.estop_ok = n.power_feedback = n.pedal_enable = true;
  n.tool_present = n.tool_sensor_ok = true;
  if (runner.machine().state() == &fsm::Hsm::top) runner.start();
  const int k = tick_until([&] { return in(&ProcedureMachine::standby); }, 5);
  ASSERT_GT(k, 0) << "not in Standby after bring-up";
}

fsm::TickReport ProcedureEnv::tick() {
  now_ns += kPeriodNs;
  if (!freeze_haptic) haptic.sample().stamp_ns = now_ns;
  if (!freeze_arm) arm.sample().stamp_ns = now_ns;
  if (!freeze_node) node.sample().stamp_ns = node.sample().heartbeat_stamp_ns = now_ns;
  return runner.tick(now_ns, tick_duration);
}

bool ProcedureEnv::walk_to(Place p) {
  bring_up();
  auto ok = [&](const fsm::CommandResult& r, const char* what) {
    EXPECT_TRUE(r.accepted) << what << " refused: " << r.message();
    return r.accepted;
  };
  auto run_to = [&](fsm::State s, int max_ticks, const char* what) {
    const bool reached = in(s) || tick_until([&] { return in(s); }, max_ticks) > 0;
    EXPECT_TRUE(reached) << "never reached " << what << "; in " << runner.status().path.data();
    return reached;
  };
  if (!ok(runner.load_plan(3), "load_plan") || !ok(runner.select_plan(1), "select") ||
      !ok(runner.set_registration({entry, false}), "register")) {
    return false;
  }
  if (p == Place::standby) return true;
  if (!ok(runner.step(), "step into the procedure")) return false;
  for (int k = 0; k < 10; ++k) tick();
  if (p == Place::approach) return true;
  if (p == Place::paused_outside) return ok(runner.hold(), "hold");
  if (p == Place::safe_hold) return ok(runner.abort(), "abort");
  if (!run_to(&ProcedureMachine::await_incision, 5000, "AwaitIncision")) return false;
  if (p == Place::await_incision) return true;
  motion.auto_align = !(p == Place::puncture_aligning);
  if (!ok(runner.step(), "step into the puncture")) return false;
  for (int k = 0; k < 10; ++k) tick();
  if (p == Place::puncture_aligning || p == Place::inserting || p == Place::inserting_teleop) return true;
  if (!run_to(&ProcedureMachine::at_calyx, 10000, "AtCalyx")) return false;
  if (p == Place::at_calyx) return true;
  motion.auto_align = p != Place::navigation_aligning;
  if (!ok(runner.step(), "step into navigation")) return false;
  for (int k = 0; k < 10; ++k) tick();
  if (p == Place::navigation_aligning) return true;
  if (!run_to(&ProcedureMachine::teleop, 100, "Teleop")) return false;
  for (int k = 0; k < 10; ++k) tick();
  if (p == Place::teleop) return true;
  if (p == Place::paused_inside) return ok(runner.hold(), "hold");
  if (p == Place::estop) return ok(runner.estop(), "estop");
  if (!ok(runner.step(), "step into retraction")) return false;
  for (int k = 0; k < 10; ++k) tick();
  if (p == Place::withdrawing) return true;
  return run_to(&ProcedureMachine::complete, 10000, "Complete");
}

}  // namespace pcnl::testing
