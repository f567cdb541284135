// The rigs of the three device interfaces (see contract.hpp): a typed base per interface with
// the hooks its suite needs, and the list of every backend of that interface. The backends
// themselves are built here directly from their parts (not through hal/box's factory), so the
// suites test the drivers, not the wiring.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "hal/arm.hpp"
#include "hal/haptic_device.hpp"
#include "hal/safety_node.hpp"
#include "test/hal/contract.hpp"

namespace pcnl::hal::contract {

/// The rig of one interface: its read() and write() with the interface's sample and command.
template <class Iface, class Sample, class Command>
class TypedRig : public Rig {
 public:
  virtual Iface& dev() = 0;
  Device& device() override { return dev(); }
  ReadStatus read_any() override { return dev().read(sample_); }
  WriteStatus write_neutral() override { return dev().write(Command{}); }
  std::int64_t stamp() const override { return sample_.stamp_ns; }
  const Sample& sample() const { return sample_; }
  /// Ticks at 1 kHz for `seconds` writing `cmd`; the last read's status.
  ReadStatus run(double seconds, const Command& cmd) {
    ReadStatus st = read_any();
    for (double t = 0; t < seconds; t += 0.001) {
      dev().write(cmd);
      pass(0.001);
      st = read_any();
    }
    return st;
  }

 protected:
  Sample sample_{};
};

class HapticRig : public TypedRig<HapticDevice, HapticSample, HapticCommand> {
 public:
  /// The operator holds the handle at `p` [m, device frame] pressing `buttons`.
  virtual HalStatus hold_handle(const kin::Vec3& p, std::uint8_t buttons) = 0;
  /// The force the device renders now [N, device frame].
  virtual HalStatus rendered_force(kin::Vec3& out) = 0;
};

class ArmRig : public TypedRig<Arm, ArmSample, ArmCommand> {
 public:
  /// The robot enters its own error state (a motion error); not a link fault.
  virtual HalStatus robot_error() { return HalStatus::not_supported; }
  /// Seconds within which the arm reaches a small joint setpoint.
  virtual double settle_time() const { return 1.0; }
};

class SafetyNodeRig : public TypedRig<SafetyNode, SafetyNodeSample, SafetyNodeCommand> {
 public:
  /// The operator's inputs at the node: e-stop pressed, enabling pedal in its middle position.
  virtual HalStatus set_inputs(bool estop_pressed, bool pedal_enable) = 0;
  /// Whether the node energises its enable output (only a backend with the node in reach).
  virtual HalStatus node_enable_output(bool& out) {
    (void)out;
    return HalStatus::not_supported;
  }
  /// Whether the node has latched a fault.
  virtual HalStatus node_fault_latched(bool& out) {
    (void)out;
    return HalStatus::not_supported;
  }
};

// The families of backends (rigs_<family>.cpp), gathered into one list per interface.
Backend<HapticRig> fake_haptic();
Backend<ArmRig> fake_arm();
Backend<SafetyNodeRig> fake_safety_node();
std::vector<Backend<HapticRig>> falcon_backends();
std::vector<Backend<ArmRig>> meca500_backends();
std::vector<Backend<SafetyNodeRig>> can_backends();

std::vector<Backend<HapticRig>> haptic_backends();
std::vector<Backend<ArmRig>> arm_backends();
std::vector<Backend<SafetyNodeRig>> safety_node_backends();

/// Every backend of every interface, for the lifecycle suite.
std::vector<Backend<Rig>> all_backends();

}  // namespace pcnl::hal::contract
