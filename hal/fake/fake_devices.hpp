// Scripted fakes of the three device interfaces (see scripted_device.hpp). FakeArm can follow
// its setpoints like an ideal position servo, which is what most callers' tests want.
#pragma once

#include "hal/arm.hpp"
#include "hal/fake/scripted_device.hpp"
#include "hal/haptic_device.hpp"
#include "hal/safety_node.hpp"

namespace pcnl::hal::fake {

using FakeHaptic = ScriptedDevice<HapticDevice, HapticSample, HapticCommand>;
using FakeSafetyNode = ScriptedDevice<SafetyNode, SafetyNodeSample, SafetyNodeCommand>;

class FakeArm : public ScriptedDevice<Arm, ArmSample, ArmCommand> {
 public:
  /// When following, a servo_jp write moves measured_js to the setpoint and sets measured_jv
  /// to the step over `period` [s]; a move_jp with a new checkpoint id jumps to its goal and
  /// reports the id (the same id again is ignored, as a real arm queues it once); hold and stop
  /// set measured_jv to zero.
  void follow_setpoints(bool on, double period = 1e-3) {
    follow_ = on;
    period_ = period;
  }

 protected:
  void on_written(const ArmCommand& cmd) noexcept override {
    if (!follow_) return;
    ArmSample& s = sample();
    if (cmd.mode == ArmMode::servo_jp) {
      s.measured_jv = (cmd.servo_jp - s.measured_js) / period_;
      s.measured_js = cmd.servo_jp;
    } else if (cmd.mode == ArmMode::move_jp) {
      s.measured_jv.setZero();
      if (cmd.checkpoint == s.checkpoint) return;  // queued once per new id (hal/arm.hpp)
      s.measured_js = cmd.goal;
      s.checkpoint = cmd.checkpoint;
    } else {
      s.measured_jv.setZero();
    }
  }

 private:
  bool follow_ = false;
  double period_ = 1e-3;
};

}  // namespace pcnl::hal::fake
