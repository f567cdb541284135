// The procedure machine of DESIGN.md on the HSM engine: the states that sequence incision,
// puncture, navigation and retraction, the safe states the interlocks trip into, and the
// guards (with their "why not yet" text) that make every phase advance only by an explicit step.
// The states (ids, names, parents, modes) are listed once, in states.hpp; the outline:
//
//   root
//   ├── Boot ── Connecting                   devices come up (device_up events)
//   ├── Standby                              plan loaded + selected, entry registered; step
//   ├── Setup                                tool calibration, registration, verification
//   │   ├── ToolCalibration ── Collecting → Solved        (calibrate solve; step)
//   │   ├── Registration    ── Touching → Solved          (register solve; step)
//   │   └── Verification    ── Touching → Verified        (register verify; step → Standby)
//   ├── Procedure                            interlocks armed, pedal needed for motion
//   │   ├── Incision   ── Approach → AwaitIncision          (goal_reached; step = incision made)
//   │   ├── Puncture   ── [Aligning →] Inserting → AtCalyx   (teleop puncture aligns first)
//   │   ├── Navigation ── Aligning → Teleop                  (aligned: teleop without a jump)
//   │   └── Retraction ── Withdrawing → Complete             (step from Complete → Standby)
//   ├── Paused                               hold; resume returns to the phase and sub-state
//   └── Fault ── SafeHold · ControlledStop · EStop
//
// Resume uses two levels of shallow history (the phase, then its sub-state); a teleop sub-state
// is re-entered through its Aligning sibling so that teleoperation never re-engages with a jump.
// Trips come as one signal per interlock; each maps to its configured reaction and the machine
// moves to that Fault sub-state (in Fault, only a more severe trip moves it). Leaving Fault
// needs reset, refused while a latched interlock still trips: back to Paused when the fault
// interrupted a procedure (resume or abort from there), otherwise to Standby or Connecting.
// Reset does not need the devices up (after an e-stop the arm must be re-activated, which needs
// power, which needs the reset); resume and step do. Abort retracts once the tool is inside,
// and goes to SafeHold before; a procedure aborted that way never resumes. Abort is accepted
// everywhere in Fault too: with the tool inside it clears the fault (as reset would) and
// retracts along the route under the interlocks, which needs the arm and the node but not the
// Falcon; when it cannot (the cause persists, the arm is down, the pedal) it holds and the
// refusal says exactly why. Its latch reset judges the anatomy as the withdrawal does (only
// contact trips): an anatomy trip within the margin is left along the route, a tool in contact
// is held (no exit moves it). With the tool outside it abandons the procedure: reset then
// returns to Standby.
// A device going down trips its heartbeat interlock's reaction. After any Fault, motion
// re-engages only on a fresh press of the enable pedal (a 0 → 1 edge after the fault).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

#include "fsm/hsm.hpp"
#include "hal/device.hpp"
#include "src/reg/path_tre.hpp"
#include "src/safety/interlocks.hpp"

namespace pcnl::fsm {

enum ProcedureSignal : Signal {
  kStep = kFirstUserSignal,
  kHold,
  kResume,
  kAbort,
  kEstop,  ///< console e-stop (the hardware chain comes as the estop_chain trip)
  kReset,
  kDeviceUp,        ///< arg = hal::DeviceId
  kDeviceDown,      ///< arg = hal::DeviceId
  kGoalReached,     ///< the phase's motion reached its goal (stand-off, calyx, withdrawn)
  kAligned,         ///< teleop alignment: small error and operator present
  kPlanLoaded,      ///< arg = number of candidate paths
  kPlanSelected,    ///< arg = candidate index
  kRegistered,      ///< entry point and anatomy registered to the base frame (arg 1: a base-frame scenario's skip)
  kSetup,           ///< console `setup`: Standby → Setup
  kCalibrated,      ///< an accepted tool calibration installed (arg 1: from a file: on to Registration)
  kCalReopen,       ///< the calibration no longer holds (poses changed, invalidated): back to Collecting
  kRegSolved,       ///< an accepted registration solve installed
  kRegReopen,       ///< the registration no longer holds (touches changed): back to Touching
  kVerified,        ///< a passing verification installed (arg 1: a verified registration file)
  kTripFirst = 32,  ///< kTripFirst + Interlock: that interlock tripped
};
constexpr Signal trip_signal(safety::Interlock i) { return static_cast<Signal>(kTripFirst + static_cast<int>(i)); }
constexpr bool is_trip(Signal s) { return s >= kTripFirst && s < kTripFirst + safety::kInterlockCount; }

/// What the arm and the Falcon may do in the active state.
enum class MotionMode : std::uint8_t {
  none,           ///< devices not up: no commands
  hold,           ///< arm holds, zero force
  approach,       ///< autonomous move to the stand-off pose on the entry axis
  align,          ///< teleop clutch: arm holds, the Falcon is guided to match the tip
  insert_auto,    ///< autonomous insertion along the selected path (bending compensated)
  insert_teleop,  ///< guided teleop insertion through the entry point
  teleop,         ///< RCM-constrained teleop with the guidance field
  retract,        ///< autonomous withdrawal to the stand-off pose
  setup,          ///< Setup: moves only to the console's goal (jog, goto) at setup speed
  stop,           ///< controlled or emergency stop: clear motion, then power off
};
const char* to_string(MotionMode m) noexcept;
constexpr bool moves(MotionMode m) {
  return m == MotionMode::approach || m == MotionMode::insert_auto || m == MotionMode::insert_teleop || m == MotionMode::teleop ||
         m == MotionMode::retract || m == MotionMode::setup;
}
constexpr bool renders_force(MotionMode m) {
  return m == MotionMode::align || m == MotionMode::insert_teleop || m == MotionMode::teleop;
}

enum class PunctureMode : std::uint8_t { autonomous, teleop };

/// Why the machine is in Fault.
enum class FaultCause : std::uint8_t { none, interlock, console_estop, abort, device_down };

class ProcedureMachine : public Hsm {
 public:
  explicit ProcedureMachine(const std::array<safety::Reaction, safety::kInterlockCount>& reactions);

  // ------------------------------------------------------------------ inputs from the tick
  /// One tick's interlock evaluation and pedal state: latches new trips and dispatches one
  /// trip signal for each, most severe first. Returns the newly latched interlocks.
  safety::InterlockMask observe(const safety::Evaluation& e, bool pedal_enabled, std::int64_t now_ns) noexcept;
  /// The same tick's checks judged as the withdrawal judges them (Snapshot::withdrawing: the
  /// anatomy trips only on contact), for the latch reset of an abort (and the hint of a refused
  /// reset): the withdrawal along the route is the way out of an anatomy trip within the margin.
  /// The caller (ProcedureRunner) evaluates the last tick's snapshot again, between ticks, right
  /// before the command. Until then, and after every observe(), it is the tick's own evaluation
  /// (the insertion's judgement: the stricter one). Only its forbidden_region verdict is used.
  void judge_as_withdrawal(const safety::Evaluation& e) noexcept { withdrawal_ = e; }

  /// Dispatches a console command or another event and reports whether the machine took it.
  /// On refusal, refusal() holds the reason. Never allocates.
  bool command(Signal sig, std::int32_t arg = 0) noexcept;
  const char* refusal() const { return refusal_[0] ? refusal_.data() : nullptr; }

  /// Autonomous or guided-teleop puncture; only in Boot or Standby (false and refusal() otherwise).
  bool set_puncture_mode(PunctureMode m) noexcept;
  PunctureMode puncture_mode() const { return puncture_mode_; }

  // ------------------------------------------------------------------ what the tick reads
  MotionMode motion_mode() const noexcept;
  /// The interlocks the active state arms.
  safety::InterlockMask armed() const noexcept;
  /// What the tick must evaluate: the armed ones and every latched one (to see it clear).
  safety::InterlockMask checked() const noexcept { return (armed() | latch_.latched()) & ~silent_heartbeats(); }
  /// Heartbeats of devices that are down: not watched (their loss was a device-down event).
  safety::InterlockMask silent_heartbeats() const noexcept;
  const safety::InterlockLatch& latch() const { return latch_; }
  safety::Reaction fault_reaction() const { return fault_reaction_; }
  FaultCause fault_cause() const { return fault_cause_; }
  bool tool_inside() const { return tool_inside_; }
  bool device_up(hal::DeviceId d) const { return up_[static_cast<int>(d)]; }
  bool all_devices_up() const { return up_[0] && up_[1] && up_[2]; }
  int selected_plan() const { return selected_; }
  /// The candidate the loaded path file holds (select-path's only choice), -1: none.
  int offered_plan() const { return offered_; }
  void offer_plan(int candidate) noexcept { offered_ = candidate; }
  std::uint32_t completed_procedures() const { return completed_; }
  /// Setup's progress as the machine keeps it (the figures are the controller's session).
  bool calibrated() const { return calibrated_; }
  bool registration_solved() const { return reg_solved_; }
  /// A verified registration (or a base-frame scenario's skip) is in force.
  bool registered() const { return registered_; }
  /// After an e-stop or a collision fault: Standby's step needs a fresh `register verify`.
  bool suspect() const { return suspect_ && !registration_skipped_; }
  bool registration_skipped() const { return registration_skipped_; }
  /// Interrupted Setup (Paused or Fault from it): resume returns into its sub-state.
  bool setup_interrupted() const { return setup_interrupted_; }
  /// The predicted TRE (eq. 46) along the loaded path under the registration in force, computed
  /// off the tick when a path or a registration is installed (reg::predicted_tre_along); Standby's
  /// step refuses a verified registration's procedure while it is unknown or above its limit.
  /// Cleared when a new plan is loaded (ProcedureRunner::load_plan). Never allocates.
  void set_path_tre(const reg::PathTre& p) noexcept { path_tre_ = p; }
  const reg::PathTre& path_tre() const { return path_tre_; }

  // ------------------------------------------------------------------ the console
  /// Why `step` would be refused now, or nullptr when it would advance. Written into an
  /// internal buffer, valid until the next call.
  const char* why_not_step() const noexcept;
  /// What `step` does from here, for the person at the console ("" when it does nothing).
  const char* next_step_text() const noexcept;
  /// Whether the tool is on its route (from the stand-off pose to the end of the withdrawal):
  /// where its depth along the entry axis and its deviation from the route mean something.
  bool on_route() const noexcept;
  /// "Procedure/Navigation/Teleop" (the active leaf's path in states.hpp) into out; returns
  /// the length.
  std::size_t path_text(char* out, std::size_t size) const noexcept;

  // ------------------------------------------------------------------ the states (states.hpp lists them)
  static Ret root(Hsm& h, const Event& e);
  static Ret boot(Hsm& h, const Event& e);
  static Ret connecting(Hsm& h, const Event& e);
  static Ret standby(Hsm& h, const Event& e);
  static Ret procedure(Hsm& h, const Event& e);
  static Ret incision(Hsm& h, const Event& e);
  static Ret approach(Hsm& h, const Event& e);
  static Ret await_incision(Hsm& h, const Event& e);
  static Ret puncture(Hsm& h, const Event& e);
  static Ret puncture_aligning(Hsm& h, const Event& e);
  static Ret inserting(Hsm& h, const Event& e);
  static Ret at_calyx(Hsm& h, const Event& e);
  static Ret navigation(Hsm& h, const Event& e);
  static Ret navigation_aligning(Hsm& h, const Event& e);
  static Ret teleop(Hsm& h, const Event& e);
  static Ret retraction(Hsm& h, const Event& e);
  static Ret withdrawing(Hsm& h, const Event& e);
  static Ret complete(Hsm& h, const Event& e);
  static Ret paused(Hsm& h, const Event& e);
  static Ret fault(Hsm& h, const Event& e);
  static Ret safe_hold(Hsm& h, const Event& e);
  static Ret controlled_stop(Hsm& h, const Event& e);
  static Ret estop(Hsm& h, const Event& e);
  static Ret setup(Hsm& h, const Event& e);
  static Ret tool_calibration(Hsm& h, const Event& e);
  static Ret cal_collecting(Hsm& h, const Event& e);
  static Ret cal_solved(Hsm& h, const Event& e);
  static Ret registration(Hsm& h, const Event& e);
  static Ret reg_touching(Hsm& h, const Event& e);
  static Ret reg_solved(Hsm& h, const Event& e);
  static Ret verification(Hsm& h, const Event& e);
  static Ret ver_touching(Hsm& h, const Event& e);
  static Ret verified(Hsm& h, const Event& e);

 private:
  static ProcedureMachine& me(Hsm& h) { return static_cast<ProcedureMachine&>(h); }
  static Ret initial(Hsm& h, const Event& e);
  Ret refuse(const char* why);
  Ret refuse_fmt(const char* fmt, const char* arg);
  Ret to_fault(FaultCause cause, safety::Reaction r);
  Ret on_trip(const Event& e);
  State fault_state(safety::Reaction r) const;
  State resume_target() const;
  State setup_resume_target() const;
  /// Where `setup` enters: the first step not done yet.
  State setup_entry() const;
  void note_suspect(safety::Reaction r, int interlock);
  const char* blocker_for_motion(State target) const;
  /// Why an abort cannot retract now (the arm or the node down, the pedal), or nullptr.
  const char* blocker_for_retraction() const;
  Ret abort_from_fault();
  /// After a refused latch reset: refuses with `fmt` ("… the cause persists: %s") and the first
  /// interlock of `still` (those that still trip), described.
  Ret refuse_persisting(safety::InterlockMask still, const char* fmt, const safety::Evaluation& judged);
  /// current_ with the forbidden_region verdict of withdrawal_ (contact only for the anatomy).
  safety::Evaluation as_withdrawal() const noexcept;
  void note_device(const Event& e);
  Ret on_device_down(const Event& e);
  safety::Reaction device_reaction(std::int32_t device) const;
  /// "haptic, arm" (the devices that are down) into buf.
  const char* missing_devices(char* buf, std::size_t n) const;

  std::array<safety::Reaction, safety::kInterlockCount> reactions_;
  safety::InterlockLatch latch_;
  safety::Evaluation current_{};
  safety::Evaluation withdrawal_{};  ///< judge_as_withdrawal()
  bool pedal_ = false;
  bool pedal_needs_press_ = false;  ///< set on entering Fault, cleared by a 0 → 1 pedal edge
  bool aborted_ = false;
  std::array<bool, hal::kDeviceCount> up_{};
  int plan_candidates_ = 0;
  int selected_ = -1;
  int offered_ = -1;
  bool registered_ = false;
  bool calibrated_ = false, reg_solved_ = false, suspect_ = false;
  bool registration_skipped_ = false;  ///< registered_ by a base-frame scenario's skip, not a verification
  bool setup_interrupted_ = false;
  bool tool_inside_ = false;
  bool fault_interrupted_procedure_ = false;
  PunctureMode puncture_mode_ = PunctureMode::autonomous;
  FaultCause fault_cause_ = FaultCause::none;
  safety::Reaction fault_reaction_ = safety::Reaction::none;
  std::uint32_t completed_ = 0;
  reg::PathTre path_tre_{};
  bool refused_ = false;
  std::array<char, 512> refusal_{};
  mutable std::array<char, 256> why_{};
};

}  // namespace pcnl::fsm
