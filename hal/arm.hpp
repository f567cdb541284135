// The robot arm (a Meca500): the tick reads measured joints and writes one command — hold,
// a joint position setpoint (servo_jp) or a stop. Real (TCP) and simulated backends come with the
// Meca500 issue; the scripted fake for callers' unit tests is hal/fake/fake_arm.hpp.
#pragma once

#include <cstdint>

#include "hal/device.hpp"
#include "src/kinematics/types.hpp"

namespace pcnl::hal {

struct ArmSample {
  std::int64_t stamp_ns = 0;                      ///< [ns] monotonic clock, when measured
  kin::Joints measured_js = kin::Joints::Zero();  ///< [rad]
  kin::Joints measured_jv = kin::Joints::Zero();  ///< [rad/s]
  bool activated = false;                         ///< motors powered
  bool homed = false;
  bool in_error = false;         ///< the controller reports an error
  bool paused = false;           ///< motion paused (robot-side hold)
  std::uint32_t checkpoint = 0;  ///< the last move_jp checkpoint reached
};

/// What the arm is told each tick. `hold` keeps the current position with power on (stop
/// category 2); `stop` decelerates and clears queued motion (category 1, the caller removes
/// power once stopped); `servo_jp` streams a new setpoint; `move_jp` queues one point-to-point
/// move to `goal` (once per new `checkpoint` id), reported reached through ArmSample::checkpoint.
enum class ArmMode : std::uint8_t { hold, servo_jp, stop, move_jp };

struct ArmCommand {
  ArmMode mode = ArmMode::hold;
  kin::Joints servo_jp = kin::Joints::Zero();  ///< [rad] for servo_jp
  kin::Joints goal = kin::Joints::Zero();      ///< [rad] for move_jp
  std::uint32_t checkpoint = 0;                ///< move_jp: a new id queues a new move
};

class Arm : public Device {
 public:
  DeviceId id() const noexcept final { return DeviceId::arm; }
  /// The newest sample: ok, no_new_sample, disconnected or error. Never blocks.
  virtual ReadStatus read(ArmSample& out) noexcept = 0;
  /// ok, dropped, disconnected or error. Never blocks.
  virtual WriteStatus write(const ArmCommand& cmd) noexcept = 0;
  /// Operator-confirmed recovery from the arm's own error state (Meca500: ResetError, then
  /// ResumeMotion). Blocks; outside the tick. ok, failed, or not_supported.
  virtual HalStatus reset_fault() { return HalStatus::not_supported; }
  /// The operator's reset, without blocking (between ticks): queues what the arm needs to leave
  /// its own error or paused state (Meca500: ResetError when in error, then ResumeMotion when
  /// paused); later samples show the effect. Default: nothing to do.
  virtual void request_fault_reset() noexcept {}
};

}  // namespace pcnl::hal
