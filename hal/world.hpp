// What surrounds the devices: on a simulated box the simulated world (the robot model's
// physics, the CAN node's frames, the operator's hand on the Falcon, fault injection); on a
// real box nothing (a null world whose every action is "not supported on this box"). The loop
// steps the world before each tick, outside the tick (as the real backends' device threads run
// beside it), with the cue of what the console shows the surgeon; it never asks what kind of
// world it has.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "src/kinematics/types.hpp"
#include "src/reg/rigid.hpp"

namespace pcnl::hal {

/// What the console shows a surgeon this tick: the task the procedure expects of the hand, and
/// where the tool tip is. Made by the controller from its motion mode.
struct OperatorCue {
  enum class Task : std::uint8_t {
    idle,           ///< nothing to do with the handle
    centre_handle,  ///< teleop is aligning: bring the handle to its home
    insert,         ///< guided puncture: follow the insertion route
    navigate,       ///< navigation: steer the tip to the stone
  };
  Task task = Task::idle;
  kin::Vec3 tip = kin::Vec3::Zero();  ///< [m] base frame, measured
};

/// The route's reference geometry a surgeon sees on the planning screen (plain points, base
/// frame): the world keeps the spans, not a copy, so the points must stay alive until the next
/// set_reference (fsm::System's LoadedPlan owns them).
struct RouteReference {
  std::span<const kin::Vec3> insertion;   ///< [m] planned tips, stand-off → entry → calyx
  std::span<const kin::Vec3> navigation;  ///< [m] calyx → stone
};

/// What a simulated phantom hides from the controller (specs/registration.md §6), for tests and
/// reports to compare estimates with: where the image lies in the base frame, the real tool on
/// the flange, the calibration divot.
struct PhantomTruth {
  reg::Rigid base_from_image;  ///< the true T_base←image (LPS; the scenario's frame)
  kin::ToolFrame tool;         ///< the true tool in the flange
  kin::Vec3 divot = kin::Vec3::Zero();  ///< [m] base frame
};

enum class WorldStatus : std::uint8_t {
  ok,
  not_supported,  ///< this box has no such part to act on (a real box: every action)
  unknown,        ///< not an action's name
};

class World {
 public:
  virtual ~World() = default;
  /// Before the loop or between ticks (load-plan in Standby): the route the simulated operator
  /// follows from now on. Keeps the spans; never allocates.
  virtual void set_reference(const RouteReference& r) noexcept = 0;
  /// Before each tick: moves every simulated part to the box clock's now. Never blocks,
  /// allocates or throws.
  virtual void step(const OperatorCue& cue) noexcept = 0;
  /// After a blocking bring-up that advanced a device's own time: lines the box clock up.
  virtual void settle() noexcept = 0;
  /// The operator's hands and feet and fault injection, by name: "pedal press|release",
  /// "estop press|release", "clutch press|release", "drop-arm", "restore-arm", "arm-error",
  /// "unplug-haptic", "replug-haptic", "can-silence on|off". Between ticks.
  virtual WorldStatus act(std::string_view action) = 0;
  /// The fatal path's witness: what the simulated devices received last ("falcon: motor 0 0 0;
  /// node: …"), written into out (NUL-terminated); returns its length, 0 on a real box.
  /// Async-signal-safe: reads memory and the simulated node's socket end, formats by hand.
  virtual std::size_t witness(char* out, std::size_t n) noexcept {
    if (n) out[0] = 0;
    return 0;
  }
  /// The simulated operator's touch (setup, between ticks): joints [rad] that seat the real tool
  /// tip on `target` — "divot" (variant = pose k of the pivot set: tilted around the divot;
  /// 100 + k: the same with the needle slid toward the tip, the second point of the two-point
  /// axis method) or a fiducial's name of the scenario (variant 0: along its approach) — as
  /// the arm would report them after the operator put it there (touch and repeatability noise
  /// included). ok; unknown (no such target, or variant out of range); not_supported (no
  /// phantom: a real box, or the IK found no pose in the joint limits).
  virtual WorldStatus touch_pose(std::string_view target, int variant, kin::Joints& q) {
    (void)target, (void)variant, (void)q;
    return WorldStatus::not_supported;
  }
  /// The phantom's truth; false on a box without one.
  virtual bool truth(PhantomTruth& out) const {
    (void)out;
    return false;
  }
};

/// The names act() knows, for messages.
inline constexpr const char* kWorldActions =
    "pedal press|release, estop press|release, clutch press|release, drop-arm, restore-arm, arm-error, unplug-haptic, "
    "replug-haptic, can-silence "
    "on|off";

/// A real box: nothing around the devices to step or act on.
class NullWorld final : public World {
 public:
  void set_reference(const RouteReference&) noexcept override {}
  void step(const OperatorCue&) noexcept override {}
  void settle() noexcept override {}
  WorldStatus act(std::string_view) override { return WorldStatus::not_supported; }
};

}  // namespace pcnl::hal
