// A whole procedure on the scripted fake HAL, for the procedure-machine tests and benchmarks:
// the fakes, the safety limits of config/safety.toml, a scripted motion source that does what
// the phase controllers will do (the real constrained IK along the entry axis, teleop wiggles
// through the entry point, a guidance force), and helpers that tick the clock and walk the
// machine to any state by stepping.
#pragma once

#include <cstdint>
#include <optional>

#include "fsm/procedure_runner.hpp"
#include "hal/fake/fake_devices.hpp"
#include "src/config/robot_config.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "src/safety/safety_config.hpp"

namespace pcnl::testing {

/// config/safety.toml, loaded once.
const safety::SafetyLimits& safety_limits();

/// The phase controllers' stand-in: moves the commanded tip along the entry axis at `speed`
/// (approach to the stand-off point, insertion to the calyx, withdrawal), solves the warm
/// constrained IK every tick, reports goal_reached, and aligns after a few ticks. Injection
/// knobs make it produce the demand-side faults.
class ScriptedMotion : public fsm::MotionSource {
 public:
  ScriptedMotion(const config::RobotConfig& cfg, const kin::JointLimits& limits, const kin::Vec3& entry, const kin::Vec3& axis);

  void update(const fsm::MotionInput& in, fsm::MotionDemand& out) noexcept override;

  /// Joints that put the tip `height` [m] above the entry point on its axis.
  kin::Joints pose_above_entry(double height) const;

  double speed = 0.05;         ///< [m/s] tip speed
  double dt = 1e-3;            ///< [s] tick period
  double standoff = 0.020;     ///< [m] stand-off height above the entry point
  double calyx_depth = 0.045;  ///< [m] tip depth below the entry point at the calyx
  bool auto_align = true;      ///< report aligned after align_ticks in an aligning mode
  int align_ticks = 5;
  kin::Vec3 force = kin::Vec3(0.4, 0.0, 0.0);  ///< [N] requested while rendering

  // Demand-side fault injection.
  bool fail_ik = false;
  std::optional<kin::Joints> q_override;
  std::optional<kin::Vec3> tip_override;

 private:
  kin::RcmIk ik_;
  kin::Vec3 entry_, axis_;
  fsm::MotionMode mode_ = fsm::MotionMode::none;
  kin::Vec3 tip_cmd_ = kin::Vec3::Zero();
  kin::Joints q_last_ = kin::Joints::Zero();
  int ticks_in_mode_ = 0;
  kin::Vec3 via_ = kin::Vec3::Zero();
  bool via_reached_ = true;
};

/// Named places a test can walk the machine to.
enum class Place {
  standby,
  approach,
  await_incision,
  puncture_aligning,
  inserting,
  inserting_teleop,
  at_calyx,
  navigation_aligning,
  teleop,
  withdrawing,
  complete,
  paused_outside,
  paused_inside,
  safe_hold,
  estop,
};
const char* to_string(Place p);
inline constexpr Place kAllPlaces[] = {
    Place::standby,       Place::approach,         Place::await_incision, Place::puncture_aligning,
    Place::inserting,     Place::inserting_teleop, Place::at_calyx,       Place::navigation_aligning,
    Place::teleop,        Place::withdrawing,      Place::complete,       Place::paused_outside,
    Place::paused_inside, Place::safe_hold,        Place::estop};

struct ProcedureEnv {
  explicit ProcedureEnv(fsm::PunctureMode mode = fsm::PunctureMode::autonomous);

  /// Configures and activates the fakes with healthy samples, starts the runner and ticks
  /// until Standby.
  void bring_up();
  /// Advances the clock by one period, stamps every device not frozen, runs one tick.
  fsm::TickReport tick();
  /// Ticks until `done()` or max_ticks; returns the ticks taken, or -1.
  template <class F>
  int tick_until(F done, int max_ticks) {
    for (int k = 1; k <= max_ticks; ++k) {
      tick();
      if (done()) return k;
    }
    return -1;
  }
  bool in(fsm::State s) const { return runner.machine().is_in(s); }
  /// Brings up, plans, registers and steps to `p`; false (with a gtest failure) if it cannot.
  bool walk_to(Place p);

  static constexpr std::int64_t kPeriodNs = 1'000'000;
  const config::RobotConfig& cfg;
  kin::JointLimits joint_limits;
  const safety::SafetyLimits& limits;
  kin::Vec3 entry = kin::Vec3(0.200, 0.000, 0.140);  ///< [m] base frame
  kin::Vec3 axis = kin::Vec3(0.0, 0.0, -1.0);        ///< into the body
  hal::fake::FakeHaptic haptic;
  hal::fake::FakeArm arm;
  hal::fake::FakeSafetyNode node;
  ScriptedMotion motion;
  fsm::ProcedureRunner runner;
  std::int64_t now_ns = 1'000'000'000;
  double tick_duration = 100e-6;  ///< [s] reported as the previous tick's duration
  bool freeze_haptic = false, freeze_arm = false, freeze_node = false;
};

}  // namespace pcnl::testing
