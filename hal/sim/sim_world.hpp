// The simulated world around a simulated box's devices, built by the HAL factory (hal/box.hpp)
// when any device is simulated:
//
//   arm "sim"          the Meca500 robot model in-process behind SimTransport (the arm driver's
//                      real code, the robot's bytes), on the box clock
//   haptic "sim"       the byte-level SimFalcon behind the real Falcon driver, stepped by the
//                      world (no I/O thread), with a simulated operator's hand on its grip,
//                      steered by the operator's aim (hal/sim/operator_aim.hpp)
//   safety_node "sim"  the simulated CAN node (src/can/sim_node) on the far end of a socketpair
//                      carrying `struct can_frame` images, behind the real SocketCAN backend
//
// step() runs before each tick, outside it, like the device threads of the real backends.
// Fault injection for tests and the console's simulation (act()): drop the arm's link, unplug
// (and replug) the Falcon, silence the node's heartbeat, press the e-stop, the pedal or the clutch.
//
// The phantom (hal/sim/phantom.hpp, [sim.phantom]): at construction the world loads the box's
// robot config (DH, the named joint limits, IK settings, the configured tool frame as the
// design) and scenario (its fiducials, image frame) and draws the truth from the seed; the
// fiducials lie where the true T_base←image puts them, the divot where [sim.phantom] says.
// touch_pose() answers the simulated operator's touches; truth() tells a test or a report.
#pragma once

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "hal/arm.hpp"
#include "hal/haptic_device.hpp"
#include "hal/safety_node.hpp"
#include "hal/sim/operator_aim.hpp"
#include "hal/sim/phantom.hpp"
#include "hal/sim/virtual_time.hpp"
#include "hal/world.hpp"
#include "src/can/frame.hpp"
#include "src/config/box_config.hpp"
#include "src/plan/scenario.hpp"

namespace pcnl::can {
class SimNode;
}
namespace pcnl::hal::meca500 {
class SimTransport;
}
namespace pcnl::hal::falcon {
class SimFalcon;
class FalconDevice;
class OperatorHand;
}  // namespace pcnl::hal::falcon
namespace pcnl::hal::can {
class SocketCanBus;
}

namespace pcnl::hal::sim {

class SimWorld final : public World {
 public:
  /// clock: the box clock; virtual_clock: the same clock when the box runs on virtual time
  /// (null on real time). cfg must outlive the world.
  SimWorld(const config::BoxConfig& cfg, Clock& clock, VirtualClock* virtual_clock);
  ~SimWorld() override;
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  void set_reference(const RouteReference& r) noexcept override { aim_.set_reference(r); }
  /// Advances every simulated part to the box clock's now: the robot model, the CAN node's
  /// frames both ways, the operator's aim and hand and the Falcon's I/O cycle. Not the tick.
  void step(const OperatorCue& cue) noexcept override;
  /// After a blocking bring-up advanced a simulated device's own clock: the box clock catches up.
  void settle() noexcept override;
  WorldStatus act(std::string_view action) override;
  /// The Falcon's last motor command and the last RPDO1 and host heartbeat the node was sent.
  std::size_t witness(char* out, std::size_t n) noexcept override;
  /// "divot" (variant k in [0, kPivotPoses): pose k of the pivot cone; kAxisVariant + k: the same
  /// with the needle slid kAxisAdvance toward the tip, the two-point axis set) or a fiducial's
  /// name (variant 0). not_supported when the phantom could not be set up (phantom_error()) or
  /// the IK found no pose; unknown for another name or variant.
  WorldStatus touch_pose(std::string_view target, int variant, kin::Joints& q) override;
  bool truth(PhantomTruth& out) const override;
  /// Why the phantom is missing ("" when it is there): the robot or scenario file would not load.
  const std::string& phantom_error() const { return phantom_error_; }
  /// The scenario's fiducials the phantom carries (image frame).
  const std::vector<plan::Fiducial>& fiducials() const { return fiducials_; }
  static constexpr int kPivotPoses = 8;
  static constexpr int kAxisVariant = 100;
  /// [rad] how far inside the joint limits the simulated operator keeps every touch (5 deg).
  static constexpr double kOperatorClearance = 5.0 * 3.14159265358979323846 / 180.0;

  // ---- fault injection and the operator's hands and feet (act() by name)
  void drop_arm_link();     ///< the link breaks and stays down (the driver's reconnects fail)
  void restore_arm_link();  ///< the link can be made again: the driver's next attempt connects
  void arm_error();         ///< the robot reports a motion error ([3005]): es = 1, pm = 1
  /// The Falcon's USB cable out; replug puts it back (its firmware ran on, its homing is lost):
  /// the driver reconnects by itself and homes when the operator asks (`activate`), and the
  /// simulated hand then does the homing gesture.
  void unplug_haptic();
  void replug_haptic();
  void silence_node_heartbeat(bool on);
  void press_estop(bool pressed);
  void press_pedal(bool pressed);
  void press_clutch(bool pressed);
  bool clutch_pressed() const { return clutch_; }
  /// The handle position the simulated hand holds [m, device frame].
  kin::Vec3 hand() const;

  // The factory wires these.
  std::unique_ptr<Arm> make_arm();
  std::unique_ptr<HapticDevice> make_haptic();
  std::unique_ptr<SafetyNode> make_node();

 private:
  void gesture_step();
  void homing_gesture();
  void step_operator(const OperatorView& view, double dt) noexcept;
  void set_up_phantom();

  const config::BoxConfig& cfg_;
  Clock& clock_;
  VirtualClock* virtual_ = nullptr;
  OperatorAim aim_;
  meca500::SimTransport* arm_ = nullptr;  // owned by the arm device
  std::shared_ptr<falcon::SimFalcon> falcon_;
  falcon::FalconDevice* falcon_dev_ = nullptr;  // owned by the box
  std::unique_ptr<falcon::OperatorHand> hand_;
  kin::Vec3 hand_ref_ = kin::Vec3::Zero();
  int gesture_ = 0;
  OperatorView::Task last_task_ = OperatorView::Task::idle;
  bool clutch_ = false, auto_clutch_ = false;
  std::int64_t clutch_since_ = 0;
  std::unique_ptr<pcnl::can::SimNode> node_;
  std::unique_ptr<can::SocketCanBus> node_bus_;
  std::vector<pcnl::can::Frame> frames_;
  std::int64_t last_ns_ = 0;
  // The phantom.
  bool phantom_ = false;
  std::string phantom_error_;
  PhantomTruth truth_;
  OracleRobot oracle_;
  std::vector<plan::Fiducial> fiducials_;
  std::mt19937_64 touch_rng_;
};

}  // namespace pcnl::hal::sim
