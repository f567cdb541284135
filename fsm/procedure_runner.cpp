#include "fsm/procedure_runner.hpp"

#include "fsm/fatal_path.hpp"

#include <cmath>
#include <cstdio>

namespace pcnl::fsm {

namespace {
/// Robot power follows the node's enable output within this time; later, no power is a fault.
constexpr std::int64_t kPowerGraceNs = 100'000'000;
/// Below this joint speed [rad/s] a controlled stop has stopped and power may go.
constexpr double kStoppedSpeed = 1e-3;
}  // namespace

ProcedureRunner::ProcedureRunner(RunnerDevices devices, const kin::ChainParams& chain, const kin::JointLimits& joint_limits,
                                 const safety::SafetyLimits& limits, MotionSource& motion)
    : dev_(devices), chain_(chain), joint_limits_(joint_limits), limits_(limits), motion_(motion), machine_(limits.reaction) {}

void ProcedureRunner::start() { machine_.start(); }

void ProcedureRunner::read_devices() noexcept {
  auto usable = [](hal::ReadStatus s) { return s == hal::ReadStatus::ok || s == hal::ReadStatus::no_new_sample; };
  read_ok_[static_cast<int>(hal::DeviceId::haptic)] = usable(dev_.haptic.read(haptic_));
  read_ok_[static_cast<int>(hal::DeviceId::arm)] = usable(dev_.arm.read(arm_)) && arm_.activated && !arm_.in_error;
  read_ok_[static_cast<int>(hal::DeviceId::safety_node)] = usable(dev_.node.read(node_)) && node_.operational;
}

void ProcedureRunner::device_events() noexcept {
  const hal::Device* devices[hal::kDeviceCount] = {&dev_.haptic, &dev_.arm, &dev_.node};
  for (int d = 0; d < hal::kDeviceCount; ++d) {
    const bool up = devices[d]->lifecycle() == hal::Lifecycle::active && read_ok_[d];
    const auto id = static_cast<hal::DeviceId>(d);
    if (up != machine_.device_up(id)) machine_.command(up ? kDeviceUp : kDeviceDown, d);
  }
}

TickReport ProcedureRunner::tick(std::int64_t now_ns, double last_tick_duration) noexcept {
  now_ns_ = now_ns;
  read_devices();
  chain_.forward(arm_.measured_js, 0.0, fk_);

  const MotionMode before = machine_.motion_mode();
  MotionDemand demand{};
  if (moves(before) || before == MotionMode::align) {
    motion_.update(MotionInput{before, before != last_mode_, haptic_, arm_, fk_, entry_point_}, demand);
  }

  // One snapshot, every check the state arms (and every latched one, to see it clear).
  safety::Snapshot& s = snap_;
  s.now_ns = now_ns;
  s.node_stamp_ns = node_.stamp_ns;
  s.estop_ok = node_.estop_ok;
  s.power_expected = enable_request_ && now_ns - enable_since_ns_ > kPowerGraceNs;
  s.power_feedback = node_.power_feedback;
  s.pedal_enable = node_.pedal_enable;
  s.pedal_panic = node_.pedal_panic;
  s.node_fault_latched = node_.fault_latched;
  s.haptic_stamp_ns = haptic_.stamp_ns;
  s.device_position = haptic_.measured_cp;
  s.arm_stamp_ns = arm_.stamp_ns;
  s.q_measured = arm_.measured_js;
  s.qd_measured = arm_.measured_jv;
  s.has_command = has_command_;
  s.q_commanded = q_command_;
  s.has_target = demand.has_target;
  s.q_target = demand.q_target;
  s.tip_target = demand.tip_target;
  s.ik_failed = demand.ik_failed;
  s.tip_measured = fk_.tip;
  s.has_entry = entry_registered_;
  s.entry_point = entry_point_;
  s.withdrawing = before == MotionMode::retract;
  s.rcm_deviation = 0.0;
  if (entry_registered_ && machine_.tool_inside()) {
    const kin::Vec3 r = entry_point_ - fk_.tip;
    s.rcm_deviation = (r - r.dot(fk_.shaft_direction) * fk_.shaft_direction).norm();
  }
  s.guidance_force = demand.force;
  s.last_tick_duration = last_tick_duration;
  // Setup disarms the scenario's anatomy (image-frame regions, not registered yet: §5.1); the
  // safety config's base-frame regions, the workspace box and the limits stay armed.
  const safety::Anatomy* anatomy = machine_.is_in(&ProcedureMachine::setup) ? nullptr : anatomy_;
  eval_ = safety::evaluate(s, limits_, joint_limits_, machine_.checked(), anatomy);

  TickReport report;
  report.tripped = machine_.observe(eval_, node_.pedal_enable && !node_.pedal_panic, now_ns);
  device_events();
  write_outputs(before, demand);
  // The demand that reached its goal has been sent; the next phase starts next tick.
  if (report.tripped == 0 && machine_.motion_mode() == before) {
    if (demand.goal_reached) machine_.command(kGoalReached);
    if (demand.aligned) machine_.command(kAligned);
  }
  report.mode = machine_.motion_mode();
  report.setpoint_sent = sent_setpoint_;
  report.force_sent = sent_force_;
  return report;
}

void ProcedureRunner::write_outputs(MotionMode before, const MotionDemand& demand) noexcept {
  if (fatal_engaged()) return;  // the fatal path (another thread) spoke last to every device
  const MotionMode mode = machine_.motion_mode();
  const bool clear = machine_.latch().latched() == 0;
  const bool steady = mode == before;

  // Arm.
  hal::ArmCommand arm_cmd;
  sent_setpoint_ = false;
  if (moves(mode) && steady && clear && demand.has_target && !demand.ik_failed) {
    arm_cmd.mode = hal::ArmMode::servo_jp;
    arm_cmd.servo_jp = demand.q_target;
    q_command_ = demand.q_target;
    has_command_ = true;
    sent_setpoint_ = true;
  } else if (mode == MotionMode::stop) {
    // The last command stays the reference while the arm decelerates (a runaway diverges from
    // it); once at rest, where it stopped is the reference.
    arm_cmd.mode = hal::ArmMode::stop;
    if (arm_.measured_jv.cwiseAbs().maxCoeff() < kStoppedSpeed) q_command_ = arm_.measured_js;
    has_command_ = true;
  } else {
    arm_cmd.mode = hal::ArmMode::hold;
    // Holding means staying where the arm was when the hold began: that is the command now.
    if (mode != last_mode_ || !has_command_) q_command_ = arm_.measured_js;
    has_command_ = mode != MotionMode::none;
  }
  if (mode != MotionMode::none) dev_.arm.write(arm_cmd);

  // Falcon: a force only while rendering, otherwise zero, every tick.
  hal::HapticCommand force;
  if (renders_force(mode) && steady && clear) {
    force.servo_cf = demand.force;
    const double n = force.servo_cf.norm();
    if (n > limits_.guidance_force_max) force.servo_cf *= limits_.guidance_force_max / n;
  }
  dev_.haptic.write(force);
  sent_force_ = !force.servo_cf.isZero();

  // CAN node: enable request (power) and the reset's fault acknowledge.
  if (machine_.is_in(&ProcedureMachine::estop)) power_cut_ = true;
  if (machine_.is_in(&ProcedureMachine::controlled_stop) && arm_.measured_jv.cwiseAbs().maxCoeff() < kStoppedSpeed) {
    power_cut_ = true;
  }
  if (!machine_.is_in(&ProcedureMachine::fault)) power_cut_ = false;
  const bool want_power = read_ok_[static_cast<int>(hal::DeviceId::safety_node)] && node_.estop_ok && !power_cut_;
  if (want_power && !enable_request_) enable_since_ns_ = now_ns_;
  enable_request_ = want_power;
  dev_.node.write(hal::SafetyNodeCommand{enable_request_, fault_ack_pending_});
  fault_ack_pending_ = false;
  last_mode_ = mode;
}

namespace {
CommandResult result(bool ok, const char* refusal) {
  CommandResult r;
  r.accepted = ok;
  if (!ok && refusal) std::snprintf(r.text.data(), r.text.size(), "%s", refusal);
  return r;
}
}  // namespace

CommandResult ProcedureRunner::command(Signal sig, std::int32_t arg) noexcept {
  const bool ok = machine_.command(sig, arg);
  return result(ok, machine_.refusal());
}

void ProcedureRunner::judge_as_withdrawal() noexcept {
  // The last tick's snapshot judged again as the withdrawal's ticks will judge it (the anatomy:
  // only contact trips), with what the machine checks now: one more bounded evaluation, between
  // ticks, only in Fault with the tool inside (abort's way out), never on the tick.
  if (!machine_.is_in(&ProcedureMachine::fault) || !machine_.tool_inside()) return;
  if (!machine_.latch().latched() || anatomy_ == nullptr) return;
  safety::Snapshot w = snap_;
  w.withdrawing = true;
  machine_.judge_as_withdrawal(safety::evaluate(w, limits_, joint_limits_, machine_.checked(), anatomy_));
}

CommandResult ProcedureRunner::reset() noexcept {
  // Every reset request acknowledges the node's faults: the node clears FAULT_LATCHED only on
  // that edge, and a latched node fault would otherwise refuse the reset forever. The arm is
  // asked to leave its own error or pause (Meca500: ResetError, ResumeMotion): it comes back
  // up a few cycles later, and resume waits for it.
  if (machine_.is_in(&ProcedureMachine::fault)) {
    fault_ack_pending_ = true;
    dev_.arm.request_fault_reset();
  }
  judge_as_withdrawal();  // for the refusal's hint only: reset itself judges as the insertion
  return command(kReset);
}

CommandResult ProcedureRunner::abort() noexcept {
  if (machine_.is_in(&ProcedureMachine::fault) && machine_.tool_inside()) {
    fault_ack_pending_ = true;
    dev_.arm.request_fault_reset();
  }
  judge_as_withdrawal();
  return command(kAbort);
}

CommandResult ProcedureRunner::activate() noexcept {
  hal::Device* devices[hal::kDeviceCount] = {&dev_.haptic, &dev_.arm, &dev_.node};
  CommandResult r;
  std::size_t len = 0;
  bool started = false;
  for (hal::Device* d : devices) {
    if (d->lifecycle() != hal::Lifecycle::inactive) continue;
    if (d == &dev_.arm && machine_.tool_inside() && !arm_.homed) {
      std::snprintf(r.text.data(), r.text.size(),
                    "activate: the arm has lost its homing and homing moves every joint: refused with the tool inside");
      return r;
    }
    const hal::HalStatus st = d->request_activation();
    if (st == hal::HalStatus::ok) started = true;
    len += static_cast<std::size_t>(std::snprintf(r.text.data() + len, r.text.size() - len, "%s%s %s", len ? "; " : "",
                                                  hal::to_string(d->id()),
                                                  st == hal::HalStatus::ok ? "activating" : hal::to_string(st)));
    if (len >= r.text.size()) len = r.text.size() - 1;
  }
  if (started) {
    r.accepted = true;
    return r;  // the text says which
  }
  // Nothing to activate: say what each device is doing.
  len = static_cast<std::size_t>(std::snprintf(r.text.data(), r.text.size(), "activate: no device is waiting to be activated ("));
  for (int i = 0; i < hal::kDeviceCount && len < r.text.size() - 1; ++i) {
    const hal::Device* d = devices[i];
    const char* doing = d->recovery_text();
    len += static_cast<std::size_t>(std::snprintf(r.text.data() + len, r.text.size() - len, "%s%s %s%s%s%s", i ? "; " : "",
                                                  hal::to_string(d->id()), hal::to_string(d->lifecycle()), *doing ? ": " : "",
                                                  doing, i == hal::kDeviceCount - 1 ? ")" : ""));
  }
  return r;
}

CommandResult ProcedureRunner::set_puncture_mode(PunctureMode m) noexcept {
  const bool ok = machine_.set_puncture_mode(m);
  return result(ok, machine_.refusal());
}

CommandResult ProcedureRunner::set_registration(const Registration& reg) noexcept {
  if (!reg.entry_point.allFinite()) return result(false, "register: the entry point is not finite");
  if (machine_.is_in(&ProcedureMachine::setup)) {
    entry_point_ = reg.entry_point;
    entry_registered_ = true;
    return result(true, nullptr);
  }
  const CommandResult r = command(kRegistered, reg.verified ? 0 : 1);
  if (r.accepted) {
    entry_point_ = reg.entry_point;
    entry_registered_ = true;
  }
  return r;
}

RunnerStatus ProcedureRunner::status() const noexcept {
  RunnerStatus st;
  machine_.path_text(st.path.data(), st.path.size());
  const char* why = machine_.why_not_step();
  std::snprintf(st.why_not.data(), st.why_not.size(), "%s", why ? why : "");
  st.mode = machine_.motion_mode();
  st.latched = machine_.latch().latched();
  st.trips = machine_.latch().trip_count();
  return st;
}

}  // namespace pcnl::fsm
