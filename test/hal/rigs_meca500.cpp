// The Meca500 driver (hal/meca500/meca500_arm) as arm contract backends, over both its
// transports, with the rigs its own suite uses (meca500_rigs.hpp): the robot model in-process
// through SimTransport on virtual time, and TcpTransport to the meca500-sim emulator on
// loopback (real time, so its cases take real fractions of a second).
#include "test/hal/contract_rigs.hpp"
#include "test/hal/meca500_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

class Meca500Rig final : public ArmRig {
 public:
  explicit Meca500Rig(std::unique_ptr<meca500::rigs::Rig> r) : rig_(std::move(r)) {
    if (rig_->ready()) arm_ = rig_->make_arm();
  }
  std::string broken() override {
    return arm_ ? "" : "the meca500-sim emulator did not start (make build/release/bin/meca500-sim)";
  }
  meca500::Meca500Arm& dev() override { return *arm_; }
  void pass(double seconds) override { rig_->pass(seconds); }
  HalStatus inject(Fault f) override {
    rig_->fault(f == Fault::configure_fails ? "busy" : f == Fault::link_lost ? "drop" : "freeze on");
    return HalStatus::ok;
  }
  void heal() override {
    rig_->fault("freeze off");
    rig_->fault("restore");  // a dropped link comes back
    if (auto* tcp = dynamic_cast<meca500::rigs::TcpRig*>(rig_.get())) {
      tcp->release();
      tcp->pass(0.05);  // the emulator sees the other client go
    }
  }
  double silence_timeout() const override { return meca500::Meca500Options{}.monitoring_timeout; }
  bool manual_clock() const override { return dynamic_cast<meca500::rigs::SimRig*>(rig_.get()) != nullptr; }
  HalStatus robot_error() override {
    rig_->fault("error");
    return HalStatus::ok;
  }

 private:
  std::unique_ptr<meca500::rigs::Rig> rig_;
  std::unique_ptr<meca500::Meca500Arm> arm_;
};

}  // namespace

std::vector<Backend<ArmRig>> meca500_backends() {
  return {{"meca500_sim", [] { return std::make_unique<Meca500Rig>(std::make_unique<meca500::rigs::SimRig>()); }},
          {"meca500_tcp", [] { return std::make_unique<Meca500Rig>(std::make_unique<meca500::rigs::TcpRig>()); }}};
}

}  // namespace pcnl::hal::contract
