// The scripted fakes (hal/fake/) as contract backends: the rig scripts them as a caller's test
// would — each millisecond that passes brings one new sample (stamped on the rig's own clock),
// read once as ok and then as no_new_sample — so that the fakes the callers' tests rely on are
// held to the same contract as the drivers. What a fake cannot be (silent on a clock it does
// not have, a robot with its own error state) it declines, and those cases skip.
#include "hal/fake/fake_devices.hpp"
#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

template <class Base, class Fake>
class FakeRig : public Base {
 public:
  Fake& dev() override { return fake_; }
  void pass(double seconds) override {
    now_ns_ += static_cast<std::int64_t>(seconds * 1e9);
    fake_.sample().stamp_ns = now_ns_;
    fresh_ = true;
  }
  ReadStatus read_any() override {
    fake_.set_read_status(fresh_ ? ReadStatus::ok : ReadStatus::no_new_sample);
    fresh_ = false;
    return fake_.read(this->sample_);
  }
  HalStatus inject(Fault f) override {
    if (f == Fault::configure_fails) fake_.fail_next(fake::LifecycleOp::configure, "scripted: the device is absent");
    else if (f == Fault::link_lost) fake_.inject_error("scripted: the link was lost");
    else return HalStatus::not_supported;
    return HalStatus::ok;
  }
  std::string why_not(Fault) const override {
    return "the scripted fake has no clock of its own: a caller's test scripts disconnected reads itself";
  }

 protected:
  Fake fake_;
  std::int64_t now_ns_ = 1'000'000'000;
  bool fresh_ = false;
};

class FakeHapticRig final : public FakeRig<HapticRig, fake::FakeHaptic> {
 public:
  HalStatus hold_handle(const kin::Vec3& p, std::uint8_t buttons) override {
    fake_.sample().measured_cp = p;
    fake_.sample().buttons = buttons;
    fake_.sample().homed = true;
    return HalStatus::ok;
  }
  /// The fake renders nothing itself: what a device would render from the commands the fake
  /// logged, the last one while active, none otherwise.
  HalStatus rendered_force(kin::Vec3& out) override {
    const bool on = fake_.lifecycle() == Lifecycle::active && fake_.writes() > 0;
    out = on ? fake_.command(0).servo_cf : kin::Vec3::Zero();
    return HalStatus::ok;
  }
};

class FakeArmRig final : public FakeRig<ArmRig, fake::FakeArm> {
 public:
  FakeArmRig() {
    fake_.follow_setpoints(true, 1e-3);  // an ideal position servo at the tick rate
    fake_.sample().activated = fake_.sample().homed = true;
  }
};

class FakeSafetyNodeRig final : public FakeRig<SafetyNodeRig, fake::FakeSafetyNode> {
 public:
  FakeSafetyNodeRig() { fake_.sample().operational = fake_.sample().estop_ok = fake_.sample().pedal_enable = true; }
  HalStatus set_inputs(bool estop_pressed, bool pedal_enable) override {
    fake_.sample().estop_ok = !estop_pressed;
    fake_.sample().pedal_enable = pedal_enable;
    return HalStatus::ok;
  }
};

}  // namespace

Backend<HapticRig> fake_haptic() {
  return {"fake", [] { return std::make_unique<FakeHapticRig>(); }};
}
Backend<ArmRig> fake_arm() {
  return {"fake", [] { return std::make_unique<FakeArmRig>(); }};
}
Backend<SafetyNodeRig> fake_safety_node() {
  return {"fake", [] { return std::make_unique<FakeSafetyNodeRig>(); }};
}

}  // namespace pcnl::hal::contract
