// The Falcon driver (hal/falcon/falcon_device) as contract backends: on the byte-level
// simulated Falcon, both as the box runs it on hardware (its own I/O thread, wall clock) and as
// the simulated box steps it (external I/O on a manual clock: the 100 ms link timeout without
// waiting 100 ms); and on a real Falcon over libftdi1 when one is plugged in.
#include <chrono>
#include <fstream>
#include <thread>

#include "hal/clock.hpp"
#include "hal/falcon/falcon_device.hpp"
#include "hal/falcon/libftdi_link.hpp"
#include "hal/falcon/sim_falcon.hpp"
#include "test/hal/contract_rigs.hpp"

namespace pcnl::hal::contract {
namespace {

using falcon::FalconDevice;
using falcon::FalconOptions;
using falcon::SimFalcon;

/// Any bytes do as firmware for the simulated Falcon (Novint's image is never needed).
std::string stand_in_image() {
  const std::string path = ::testing::TempDir() + "/contract-stand-in-firmware.bin";
  std::ofstream out(path, std::ios::binary);
  for (int i = 0; i < 1500; ++i) out.put(static_cast<char>((i * 73 + 11) & 0xFF));
  return path;
}

class SimFalconRig final : public HapticRig {
 public:
  explicit SimFalconRig(bool stepped) : stepped_(stepped) {
    sim_ = std::make_shared<SimFalcon>(SimFalcon::Options{.firmware_loaded = true});
    FalconOptions o;
    o.firmware_path = stand_in_image();  // a replugged Falcon has lost its firmware
    if (stepped_) {
      o.clock = &clock_;
      o.external_io = true;
      o.homing_wait = [this] { clock_.advance(1'000'000); };
    }
    dev_ = std::make_unique<FalconDevice>(sim_, o);
  }
  FalconDevice& dev() override { return *dev_; }
  void pass(double seconds) override {
    if (!stepped_) {
      std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
      return;
    }
    for (double t = 0; t < seconds; t += 0.001) {
      clock_.advance(1'000'000);
      dev_->service();
    }
  }
  void before_activate() override { sim_->force_homed(); }  // the user's pull-out, push-in
  HalStatus inject(Fault f) override {
    if (f == Fault::silent) sim_->set_reply_delay_us(300'000);  // replies come, too late
    else sim_->unplug(true);
    return HalStatus::ok;
  }
  void heal() override {
    sim_->unplug(false);
    sim_->set_reply_delay_us(0);
  }
  double silence_timeout() const override { return 0.100; }  // FalconOptions::link_timeout
  bool manual_clock() const override { return stepped_; }
  HalStatus hold_handle(const kin::Vec3& p, std::uint8_t buttons) override {
    sim_->set_grip(pcnl::falcon::Vec3(p.x(), p.y(), p.z()));
    sim_->set_buttons(buttons);
    return HalStatus::ok;
  }
  HalStatus rendered_force(kin::Vec3& out) override {
    const pcnl::falcon::Vec3 f = sim_->rendered_force();
    out = kin::Vec3(f.x(), f.y(), f.z());
    return HalStatus::ok;
  }

 private:
  bool stepped_;
  ManualClock clock_;
  std::shared_ptr<SimFalcon> sim_;
  std::unique_ptr<FalconDevice> dev_;
};

/// A real Falcon: runs only when one is on USB; homing then needs a person at the grip.
class UsbFalconRig final : public HapticRig {
 public:
  UsbFalconRig() : link_(std::make_shared<falcon::LibFtdiLink>()), dev_(link_) {}
  std::string missing() override {
    std::string why;
    if (!link_->open(why)) return why;  // names the device it looked for and what to check
    link_->close();
    return "";
  }
  FalconDevice& dev() override { return dev_; }
  void pass(double seconds) override { std::this_thread::sleep_for(std::chrono::duration<double>(seconds)); }
  bool manual_clock() const override { return false; }
  HalStatus hold_handle(const kin::Vec3&, std::uint8_t) override { return HalStatus::not_supported; }
  HalStatus rendered_force(kin::Vec3&) override { return HalStatus::not_supported; }

 private:
  std::shared_ptr<falcon::LibFtdiLink> link_;
  FalconDevice dev_;
};

}  // namespace

std::vector<Backend<HapticRig>> falcon_backends() {
  return {{"sim_falcon_thread", [] { return std::make_unique<SimFalconRig>(false); }},
          {"sim_falcon_stepped", [] { return std::make_unique<SimFalconRig>(true); }},
          {"falcon_usb", [] { return std::make_unique<UsbFalconRig>(); }}};
}

}  // namespace pcnl::hal::contract
