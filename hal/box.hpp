// The one HAL factory: builds the box's three devices from its config, each with its real
// backend (libftdi1 Falcon, Meca500 over TCP, SocketCAN node) or its simulated one, and, when
// anything is simulated, the simulated world around them:
//
//   arm "sim"          the Meca500 robot model in-process behind SimTransport (the arm driver's
//                      real code, the robot's bytes), on the box clock
//   arm "tcp"          TcpTransport to host:port — the robot, or meca500-sim on loopback
//   haptic "sim"       the byte-level SimFalcon behind the real Falcon driver, stepped by the
//                      world (no I/O thread), with a simulated operator's hand on its grip
//   safety_node "sim"  the simulated CAN node (src/can/sim_node) on the far end of a socketpair
//                      carrying `struct can_frame` images, behind the real SocketCAN backend
//
// The world is stepped by the loop before each tick (SimWorld::step), outside the tick, like
// the device threads of the real backends. Fault injection for tests and the console's
// simulation: drop the arm's link, unplug the Falcon, silence the node's heartbeat, press the
// e-stop, release the pedal. Nothing outside hal/ asks which backend it has.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "hal/arm.hpp"
#include "hal/clock.hpp"
#include "hal/haptic_device.hpp"
#include "hal/safety_node.hpp"
#include "src/can/frame.hpp"
#include "src/config/box_config.hpp"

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

namespace pcnl::hal {

/// A clock the box owns: CLOCK_MONOTONIC, or virtual time the loop advances.
class BoxClock final : public Clock {
 public:
  explicit BoxClock(bool virtual_time, std::int64_t start_ns = 1'000'000'000);
  std::int64_t now_ns() const noexcept override;
  /// Virtual time only: moves to t (never backwards).
  void set(std::int64_t t) noexcept {
    if (t > now_) now_ = t;
  }
  bool is_virtual() const { return virtual_; }

 private:
  bool virtual_;
  std::int64_t now_;
};

/// What the simulated surgeon is doing, told by the loop each tick from what a surgeon would
/// see on the console: the mode, where the tool tip is, and where the task wants it.
struct OperatorView {
  enum class Task : std::uint8_t { idle, centre_handle, follow };
  Task task = Task::idle;
  kin::Vec3 tip = kin::Vec3::Zero();     ///< [m] base frame, measured
  kin::Vec3 aim = kin::Vec3::Zero();     ///< [m] base frame, where the operator steers the tip now
};

class SimWorld {
 public:
  SimWorld(const config::BoxConfig& cfg, BoxClock& clock);
  ~SimWorld();
  SimWorld(const SimWorld&) = delete;
  SimWorld& operator=(const SimWorld&) = delete;

  /// Advances every simulated part to the box clock's now: the robot model, the CAN node's
  /// frames both ways, the operator's hand and the Falcon's I/O cycle. Not the tick.
  void step(const OperatorView& view) noexcept;
  /// After a blocking bring-up advanced a simulated device's own clock: move the box clock up.
  void sync_clock() noexcept;

  // ---- fault injection and the operator's hands and feet
  void drop_arm_link();
  void unplug_haptic();
  void silence_node_heartbeat(bool on);
  void press_estop(bool pressed);
  void press_pedal(bool pressed);
  void press_clutch(bool pressed);
  bool clutch_pressed() const { return clutch_; }
  /// The handle position the simulated hand holds [m, device frame].
  kin::Vec3 hand() const;

  bool has_arm() const { return arm_ != nullptr; }
  bool has_haptic() const { return falcon_ != nullptr; }
  bool has_node() const { return node_ != nullptr; }

  // The factory wires these.
  std::unique_ptr<Arm> make_arm();
  std::unique_ptr<HapticDevice> make_haptic();
  std::unique_ptr<SafetyNode> make_node();

 private:
  void homing_gesture();
  void step_operator(const OperatorView& view, double dt) noexcept;

  const config::BoxConfig& cfg_;
  BoxClock& clock_;
  meca500::SimTransport* arm_ = nullptr;              // owned by the arm device
  std::shared_ptr<falcon::SimFalcon> falcon_;
  falcon::FalconDevice* falcon_dev_ = nullptr;        // owned by the box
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
};

struct Box {
  std::unique_ptr<BoxClock> clock;
  std::unique_ptr<SimWorld> sim;  ///< null when every device is real
  std::unique_ptr<HapticDevice> haptic;
  std::unique_ptr<Arm> arm;
  std::unique_ptr<SafetyNode> node;
  std::vector<std::string> backends;  ///< one line per device: "arm: Meca500 over TCP 127.0.0.1:10000"
};

/// Builds the devices (unconfigured) from `cfg`, which must outlive the box.
Box make_box(const config::BoxConfig& cfg);

}  // namespace pcnl::hal
