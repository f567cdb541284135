// The haptic master (a Novint Falcon): the tick reads the handle position and buttons and writes
// the guidance force. Real (libftdi1) and simulated backends come with the Falcon issue; the
// scripted fake for callers' unit tests is hal/fake/fake_haptic.hpp.
#pragma once

#include <cstdint>

#include "hal/device.hpp"
#include "src/kinematics/types.hpp"

namespace pcnl::hal {

struct HapticSample {
  std::int64_t stamp_ns = 0;                  ///< [ns] monotonic clock, when the device reported it
  kin::Vec3 measured_cp = kin::Vec3::Zero();  ///< [m] handle position, device frame
  std::uint8_t buttons = 0;                   ///< bit i = button i pressed
  bool homed = false;                         ///< encoders referenced
};

struct HapticCommand {
  kin::Vec3 servo_cf = kin::Vec3::Zero();  ///< [N] force, device frame
};

class HapticDevice : public Device {
 public:
  DeviceId id() const noexcept final { return DeviceId::haptic; }
  /// The newest sample: ok, no_new_sample, disconnected or error. Never blocks.
  virtual ReadStatus read(HapticSample& out) noexcept = 0;
  /// Queues the force for the device: ok, dropped, disconnected or error. Never blocks.
  virtual WriteStatus write(const HapticCommand& cmd) noexcept = 0;
};

}  // namespace pcnl::hal
