// The phase controllers behind the runner's MotionSource: what the arm and the Falcon do in
// each moving mode of the procedure machine, one call per tick.
//
//   approach      joint-space minimum-jerk move from where the arm is to the stand-off pose on
//                 the entry axis (cold IK solved when the route was prepared), at a bounded
//                 peak joint speed; done when the arm has settled there
//   insert_auto   along the prepared route (stand-off → entry → calyx) at the insertion speed:
//                 each tick the two-point IK target is interpolated between route points — the
//                 bending-compensated poses inside the body — and solved warm; done at the calyx
//   align         the arm holds; a spring pulls the Falcon's handle to its home so that the
//                 teleoperation starts centred and without a jump; aligned once it is there and still
//   insert_teleop guided teleoperation: a virtual fixture on the route — the hand sets the progress
//                 along it (the route's compensated IK targets steer), a spring pulls the hand
//                 back onto it; done at the calyx
//   teleop        RCM-constrained teleoperation inside the kidney with the guidance field's force
//   retract       straight back to the calyx, then back along the route to the stand-off pose,
//                 where the RCM is released; done there
//   setup         Setup's motion: holds where the arm is, and moves to a goal the console set
//                 (jog, register goto, a simulated touch) in joint space at setup speed — tip
//                 ≤ [setup] max_tip_speed_mm_s, flange ≤ max_pivot_rate_deg_s along the whole
//                 joint path (minimum jerk). In the Collecting/Touching sub-states (the
//                 controller allows it) the Falcon moves the tool too — see "Setup teleop" below
// Teleoperation: tip = anchor + scale · R · (handle − handle anchor), rate-limited; the clutch
// button decouples (the tip holds, the anchors follow the hand). Outside the body the tip is
// kept on the entry axis; inside, the shaft passes through the registered entry point.
// Setup teleop (specs/registration.md §5.3): the handle engages once it leaves a dead-band of
// kEngage (2 mm) around where it rested (the hand low-passed over 0.1 s: tremor is not motion; it
// rests when within 0.3 mm of where it stopped for 0.3 s, so a slow drift rests too and never
// engages), and lets go once it has rested again and the tool has caught up. The map is measured
// from the resting point, so 10 mm of handle are 2 mm of tip at scale 0.2, dead-band included. Engaged, translate mode moves the tip by [setup] teleop_scale · R · (handle − anchor)
// at ≤ max_tip_speed (trailing by ≤ 1 mm + the dead-band's catch-up; a hand further ahead re-anchors; the orientation is kept:
// no RCM yet);
// pivot mode (the pivot button's press toggles it) holds the tip and swings the shaft: the hand
// moves the shaft kPivotLever behind the tip (its displacement ⟂ the shaft), two-point IK with
// x = [p_tip; p_tip − ℓ·u(handle)], ≤ max_pivot_rate. A console move under way ignores the handle
// (its anchors follow the hand, so nothing jumps at the end); the controller refuses a console
// move while the handle is engaged. An IK failure holds the last reachable pose and re-anchors
// there (the handle cannot push the tool past its reach), so Setup's teleop never trips ik_failure.
// No heap, no exceptions, bounded loops; route and field are set between ticks.
#pragma once

#include "fsm/procedure_runner.hpp"
#include "src/config/box_config.hpp"
#include "src/field/field_lookup.hpp"
#include "src/kinematics/chain.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "src/plan/access.hpp"
#include "src/reg/setup_config.hpp"

namespace pcnl::fsm {

/// What the controllers computed this tick, for the telemetry, the console and the operator.
struct PhaseLive {
  kin::Vec3 tip = kin::Vec3::Zero();      ///< [m] estimated tool tip: FK + the model's deflection
  kin::Vec3 planned = kin::Vec3::Zero();  ///< [m] where the tip should be now
  double path_deviation = 0.0;            ///< [m] tip to the reference path
  double depth = 0.0;                     ///< [m] tip beyond the entry point, along the axis
  kin::Vec3 force = kin::Vec3::Zero();    ///< [N] device frame, requested
  kin::Vec3 aim = kin::Vec3::Zero();      ///< [m] where the task wants the tip (the operator's goal)
  bool clutch = false, guidance = false, autonomous = false, at_stone = false, aligning = false;
  bool teleop = false;                          ///< the operator drives the tip now
  bool pivot = false;                           ///< Setup: pivot mode (the tip holds, the shaft swings)
  kin::IkStatus ik = kin::IkStatus::converged;  ///< this tick's solve (when one ran)
  bool solved = false;                          ///< an IK solve ran this tick
};

class PhaseControllers final : public MotionSource {
 public:
  PhaseControllers(const kin::ChainParams& chain, const kin::JointLimits& limits, const kin::IkParams& ik,
                   const config::TeleopConfig& teleop, const config::PhaseConfig& phases, double period);

  /// Between ticks. The route and field must outlive their use; null: none.
  void set_route(const plan::AccessRoute* route) noexcept { route_ = route; }
  void set_field(const field::FieldLookup* field) noexcept { field_ = field; }
  /// [N] every force the controllers ask for stays under this (below the interlock's clamp).
  void set_force_limit(double n) noexcept { force_limit_ = n; }
  const plan::AccessRoute* route() const { return route_; }
  bool has_field() const { return field_ != nullptr; }

  void update(const MotionInput& in, MotionDemand& out) noexcept override;
  /// Setup, between ticks: from joints `from` (where the arm is) to `to` at setup speed; the
  /// move starts at the next setup tick. With `lift`, as a person re-seats a tip: withdrawn
  /// kSetupLift along the shaft first, then to `to`'s stand-off on its own axis, then in along
  /// it (each leg in joint space; a leg whose IK fails is left out). Returns the duration [s].
  double set_setup_goal(const kin::Joints& from, const kin::Joints& to, bool lift = false) noexcept;
  /// Whether a setup move is under way (its goal not reached yet).
  bool setup_moving() const { return setup_pending_ || setup_leg_ < setup_legs_ || setup_t_ < setup_duration_; }
  /// Between ticks: Setup's scale, speeds and pivot button ([setup] of registration.toml).
  void set_setup_config(const reg::SetupConfig& c) noexcept { setup_cfg_ = c; }
  const reg::SetupConfig& setup_config() const { return setup_cfg_; }
  /// Between ticks (the controller, before every tick): whether the handle may drive the tool in
  /// Setup now (its Collecting/Touching sub-states); otherwise the handle is ignored.
  void allow_setup_teleop(bool allowed) noexcept { setup_teleop_allowed_ = allowed; }
  /// The handle commands motion now: engaged and not yet at rest (recording waits: §5.3).
  bool setup_teleop_engaged() const { return tele_engaged_; }
  bool pivot_mode() const { return pivot_; }
  /// Pivot-mode toggles so far (the controller logs each one as an event).
  std::uint32_t pivot_toggles() const { return pivot_toggles_; }
  /// The tool frame in use (a calibration installed), between ticks.
  void set_chain(const kin::ChainParams& chain) noexcept;
  const kin::RcmIk& ik() const { return ik_; }
  /// Outside the moving modes: keeps the live figures current (tip, depth, deviation).
  void observe(const kin::Vec3& tip, const kin::Vec3& entry) noexcept;
  const PhaseLive& live() const { return live_; }

 private:
  void approach(const MotionInput& in, MotionDemand& out) noexcept;
  void setup_motion(const MotionInput& in, MotionDemand& out) noexcept;
  /// Setup teleop, one tick: the handle's engagement, the mode's target, the warm IK.
  void setup_teleop(const MotionInput& in, bool pivot_press) noexcept;
  /// The handle at rest: the anchors follow it (a move under way, teleop not allowed).
  void setup_handle_rests() noexcept;
  /// One setup leg's duration at setup speed [s] (tip speed, turn rate, joint speed).
  double setup_leg_duration(const kin::Joints& from, const kin::Joints& to) noexcept;
  /// `q` with its tip withdrawn `back` [m] along its shaft (warm IK from q); false: no solution.
  bool withdrawn(const kin::Joints& q, double back, kin::Joints& out) const noexcept;
  void follow_route(const MotionInput& in, MotionDemand& out, bool forward) noexcept;
  void align(const MotionInput& in, MotionDemand& out) noexcept;
  void teleoperate(const MotionInput& in, MotionDemand& out) noexcept;
  void guided_insertion(const MotionInput& in, MotionDemand& out) noexcept;
  void solve(const kin::TwoPointTarget& t, const kin::Vec3& planned, MotionDemand& out) noexcept;
  kin::TwoPointTarget route_target(double s, kin::Vec3& tip, kin::Vec3& deflection) noexcept;
  kin::TwoPointTarget teleop_target(const kin::Vec3& tip, const kin::Vec3& entry) const noexcept;
  double deviation(const kin::Vec3& p) noexcept;
  /// The route point whose IK target tip is nearest the arm's rigid tip.
  std::size_t nearest_target(const kin::Vec3& rigid_tip) const noexcept;
  void handle_velocity(const hal::HapticSample& h) noexcept;

  kin::Chain chain_;
  kin::RcmIk ik_;
  config::TeleopConfig map_;
  config::PhaseConfig ph_;
  double dt_;
  const plan::AccessRoute* route_ = nullptr;
  const field::FieldLookup* field_ = nullptr;
  double force_limit_ = 2.5;
  PhaseLive live_{};

  kin::Joints q_last_ = kin::Joints::Zero();
  kin::ChainState fk_{};
  // approach
  kin::Joints q_from_ = kin::Joints::Zero();
  double t_ = 0.0, duration_ = 0.0;
  // setup moves
  static constexpr int kMaxSetupLegs = 3;
  kin::Joints setup_from_ = kin::Joints::Zero(), setup_goal_ = kin::Joints::Zero();
  std::array<kin::Joints, kMaxSetupLegs> setup_next_{};  ///< the legs' ends, in order
  std::array<double, kMaxSetupLegs> setup_next_duration_{};
  int setup_next_legs_ = 0;
  std::array<kin::Joints, kMaxSetupLegs> setup_leg_end_{};
  std::array<double, kMaxSetupLegs> setup_leg_duration_{};
  int setup_legs_ = 0, setup_leg_ = 0;  ///< legs of the move under way, the next one to start
  double setup_t_ = 0.0, setup_duration_ = 0.0;
  bool setup_pending_ = false;
  // setup teleop
  reg::SetupConfig setup_cfg_{};
  bool setup_teleop_allowed_ = false, tele_engaged_ = false, pivot_ = false, pivot_held_ = false;
  std::uint32_t pivot_toggles_ = 0;
  kin::Vec3 hand_f_ = kin::Vec3::Zero();    ///< [m] device frame, the hand low-passed
  kin::Vec3 rest_ = kin::Vec3::Zero();      ///< [m] device frame, where the hand rests
  kin::Vec3 idle_ref_ = kin::Vec3::Zero();  ///< [m] device frame, the hand when it last moved
  kin::Vec3 u_cmd_ = kin::Vec3::UnitZ(), u_anchor_ = kin::Vec3::UnitZ();  ///< shaft direction, base
  int idle_ticks_ = 0;
  // route following
  double s_ = 0.0;
  std::size_t cursor_ = 0;
  bool via_done_ = true;
  kin::Vec3 via_ = kin::Vec3::Zero();
  std::size_t via_index_ = 0;  ///< the route point the withdrawal comes back to first
  // teleoperation
  kin::Vec3 dev_anchor_ = kin::Vec3::Zero(), tip_anchor_ = kin::Vec3::Zero(), tip_cmd_ = kin::Vec3::Zero();
  kin::Vec3 last_tip_ = kin::Vec3::Zero(), tip_velocity_ = kin::Vec3::Zero();
  bool was_clutched_ = false;
  // the handle
  kin::Vec3 last_handle_ = kin::Vec3::Zero(), handle_velocity_ = kin::Vec3::Zero();
  bool have_handle_ = false;
  int still_ticks_ = 0;
  std::size_t nearest_ = 0;
  kin::Vec3 offset_ = kin::Vec3::Zero();  ///< estimated − rigid tip at the last moving tick
};

}  // namespace pcnl::fsm
