// One control tick around the procedure machine, on the HAL interfaces only: read the devices,
// take one snapshot, run the interlocks, feed trips and device events to the machine, and write
// the outputs the resulting state allows — the tick of DESIGN.md without the phase controllers,
// which plug in as a MotionSource. Also the library's phase-stepping API (step, hold, resume,
// abort, reset, status) that the console and tests drive.
//
// Output rules, checked after every event of the tick:
//   - a servo setpoint goes out only in a moving mode, with no interlock latched, when the
//     mode did not change during this tick and the motion source gave a usable target;
//   - a guidance force goes out only in a force-rendering mode under the same conditions,
//     clamped to the configured norm; otherwise the Falcon gets zero force every tick;
//   - Fault's ControlledStop and EStop send `stop`; EStop drops the node's enable request at
//     once, ControlledStop once the arm has stopped, and power stays off until reset;
//     everything else sends `hold`. Power is requested (also while connecting, so that the arm
//     can activate) whenever the node is up with the e-stop chain closed.
//   - while stopping, the last command stays the divergence reference until the arm is at
//     rest; then the position it stopped at is.
// No heap, no exceptions, no blocking: tick() is safe on the real-time thread. Not thread-safe:
// the stepping API is called from the thread that ticks, between ticks (the daemon queues
// console commands into its loop).
#pragma once

#include <array>
#include <cstdint>

#include "fsm/procedure.hpp"
#include "hal/arm.hpp"
#include "hal/haptic_device.hpp"
#include "hal/safety_node.hpp"
#include "src/kinematics/chain.hpp"
#include "src/safety/interlocks.hpp"

namespace pcnl::fsm {

struct MotionInput {
  MotionMode mode;
  bool entered;  ///< first tick of this mode since its state was (re)entered
  const hal::HapticSample& haptic;
  const hal::ArmSample& arm;
  const kin::ChainState& fk;     ///< forward kinematics of the measured joints
  const kin::Vec3& entry_point;  ///< [m] base frame, as registered
};

/// What a phase controller asks for in one tick.
struct MotionDemand {
  bool has_target = false;
  kin::Joints q_target = kin::Joints::Zero();  ///< [rad] setpoint to stream
  kin::Vec3 tip_target = kin::Vec3::Zero();    ///< [m] base frame, where q_target puts the tip
  bool ik_failed = false;                      ///< no usable IK solution for this tick's target
  kin::Vec3 force = kin::Vec3::Zero();         ///< [N] device frame, before the clamp
  bool goal_reached = false;                   ///< the phase's motion is done
  bool aligned = false;                        ///< teleop clutch may engage
};

/// The phase controllers (teleop, autonomous steering, retraction) behind one call per tick.
class MotionSource {
 public:
  virtual ~MotionSource() = default;
  /// Called every tick in a moving or aligning mode; must not block, allocate or throw.
  virtual void update(const MotionInput& in, MotionDemand& out) noexcept = 0;
};

struct RunnerDevices {
  hal::HapticDevice& haptic;
  hal::Arm& arm;
  hal::SafetyNode& node;
};

struct TickReport {
  MotionMode mode = MotionMode::none;  ///< after this tick's events
  safety::InterlockMask tripped = 0;   ///< newly latched this tick
  bool setpoint_sent = false;
  bool force_sent = false;  ///< a non-zero force was written
};

struct CommandResult {
  bool accepted = false;
  std::array<char, 512> text{};  ///< the refusal, or ""
  const char* message() const { return text.data(); }
};

/// What the runner needs of a registration (specs/registration.md §5.1): the skin entry point in
/// the base frame, and whether a verified registration put it there (false: a base-frame
/// scenario on a simulated box, or with [setup] allow_base_frame_scenario, used as it is).
/// Whose hashes match the loaded plan is the caller's check (fsm::System, reg::check_chain).
struct Registration {
  kin::Vec3 entry_point = kin::Vec3::Zero();  ///< [m] base frame
  bool verified = false;
};

struct RunnerStatus {
  std::array<char, 96> path{};      ///< "Procedure/Navigation/Teleop"
  std::array<char, 256> why_not{};  ///< why step is refused now ("" when it would advance)
  MotionMode mode = MotionMode::none;
  safety::InterlockMask latched = 0;
  std::uint32_t trips = 0;
};

class ProcedureRunner {
 public:
  ProcedureRunner(RunnerDevices devices, const kin::ChainParams& chain, const kin::JointLimits& joint_limits,
                  const safety::SafetyLimits& limits, MotionSource& motion);

  /// Enters Boot/Connecting. Call once, before the first tick.
  void start();

  /// One control tick at monotonic time now_ns; `last_tick_duration` [s] is how long the
  /// previous tick took (for the overrun interlock).
  TickReport tick(std::int64_t now_ns, double last_tick_duration) noexcept;

  // ---------------------------------------------------------------- the stepping API
  CommandResult step() noexcept { return command(kStep); }
  CommandResult hold() noexcept { return command(kHold); }
  CommandResult resume() noexcept { return command(kResume); }
  /// In Fault with the tool inside, abort clears the fault as reset does (node acknowledge, the
  /// arm's own error reset) before it retracts; its latch reset judges the anatomy as the
  /// withdrawal does (only contact trips: the last tick's snapshot evaluated again, bounded).
  CommandResult abort() noexcept;
  CommandResult estop() noexcept { return command(kEstop); }
  /// Accepted only when no latched interlock still trips; then acknowledges the node's faults.
  CommandResult reset() noexcept;
  /// The operator's `activate`: every device that has reconnected (inactive) starts its
  /// re-activation, which maintain() advances between ticks (Meca500: activate and home only
  /// if it lost them). Refused when none is inactive (the reply says what each is doing), and
  /// with the tool inside when the arm has lost its homing (homing moves every joint).
  CommandResult activate() noexcept;
  /// `candidates` in the plan; `offered`: the one the loaded path file holds (-1: any).
  /// A new plan: the predicted TRE along the old one no longer applies (set_path_tre again).
  CommandResult load_plan(int candidates, int offered = -1) noexcept {
    machine_.offer_plan(offered);
    const CommandResult r = command(kPlanLoaded, candidates);
    if (r.accepted) machine_.set_path_tre(reg::PathTre{});
    return r;
  }
  CommandResult select_plan(int index) noexcept { return command(kPlanSelected, index); }
  /// The predicted TRE along the loaded path under the registration in force (computed off the
  /// tick by whoever installed either: fsm::System), for Standby's step guard. Between ticks.
  void set_path_tre(const reg::PathTre& p) noexcept { machine_.set_path_tre(p); }
  /// The registration in force: its entry point [m, base frame] from now on; in Boot or Standby
  /// it posts kRegistered (a verified one, or a base-frame skip). In Setup it only stores the
  /// entry: the step from Verified posts the registration.
  CommandResult set_registration(const Registration& r) noexcept;
  /// The tool frame in use (a calibration installed), between ticks: FK from the next tick on.
  void set_chain(const kin::ChainParams& chain) noexcept { chain_ = kin::Chain(chain); }
  const kin::Chain& chain() const { return chain_; }
  /// The scenario's structures guarded at run time (src/safety/anatomy.hpp); null: none. The
  /// anatomy must outlive the runner; set it before the first tick.
  void set_anatomy(const safety::Anatomy* anatomy) noexcept { anatomy_ = anatomy; }
  /// Any other signal of the machine (Setup's kSetup, kCalibrated, …), as a console command.
  CommandResult command_signal(Signal sig, std::int32_t arg = 0) noexcept { return command(sig, arg); }
  /// Only in Boot or Standby.
  CommandResult set_puncture_mode(PunctureMode m) noexcept;
  RunnerStatus status() const noexcept;

  const ProcedureMachine& machine() const { return machine_; }
  const safety::Snapshot& snapshot() const { return snap_; }
  const safety::Evaluation& evaluation() const { return eval_; }

 private:
  CommandResult command(Signal sig, std::int32_t arg = 0) noexcept;
  void read_devices() noexcept;
  void device_events() noexcept;
  void write_outputs(MotionMode before, const MotionDemand& demand) noexcept;
  /// Before abort and reset in Fault with the tool inside: ProcedureMachine::judge_as_withdrawal.
  void judge_as_withdrawal() noexcept;

  RunnerDevices dev_;
  kin::Chain chain_;
  kin::JointLimits joint_limits_;
  const safety::SafetyLimits& limits_;
  MotionSource& motion_;
  ProcedureMachine machine_;

  hal::HapticSample haptic_{};
  hal::ArmSample arm_{};
  hal::SafetyNodeSample node_{};
  std::array<bool, hal::kDeviceCount> read_ok_{};
  kin::ChainState fk_{};
  kin::Vec3 entry_point_ = kin::Vec3::Zero();
  bool entry_registered_ = false;
  const safety::Anatomy* anatomy_ = nullptr;

  safety::Snapshot snap_{};
  safety::Evaluation eval_{};
  std::int64_t now_ns_ = 0;
  bool has_command_ = false;
  kin::Joints q_command_ = kin::Joints::Zero();  ///< last setpoint sent, or the held position
  MotionMode last_mode_ = MotionMode::none;
  bool enable_request_ = false;
  std::int64_t enable_since_ns_ = 0;
  bool fault_ack_pending_ = false;
  bool power_cut_ = false;  ///< dropped by a stop; stays off until the Fault is left
  bool sent_setpoint_ = false;
  bool sent_force_ = false;
};

}  // namespace pcnl::fsm
