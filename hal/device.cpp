#include "hal/device.hpp"

namespace pcnl::hal {

HalStatus Device::configure() {
  if (state_ != Lifecycle::unconfigured) return HalStatus::invalid_state;
  if (!on_configure()) {
    state_ = Lifecycle::error;
    return HalStatus::failed;
  }
  state_ = Lifecycle::inactive;
  return HalStatus::ok;
}

HalStatus Device::activate() {
  if (state_ != Lifecycle::inactive) return HalStatus::invalid_state;
  if (!on_activate()) {
    state_ = Lifecycle::error;
    return HalStatus::failed;
  }
  state_ = Lifecycle::active;
  return HalStatus::ok;
}

HalStatus Device::deactivate() {
  if (state_ != Lifecycle::active) return HalStatus::invalid_state;
  if (!on_deactivate()) {
    state_ = Lifecycle::error;
    return HalStatus::failed;
  }
  state_ = Lifecycle::inactive;
  return HalStatus::ok;
}

HalStatus Device::cleanup() {
  if (state_ != Lifecycle::inactive && state_ != Lifecycle::error) return HalStatus::invalid_state;
  on_cleanup();
  state_ = Lifecycle::unconfigured;
  return HalStatus::ok;
}

const char* to_string(Lifecycle s) noexcept {
  switch (s) {
    case Lifecycle::unconfigured: return "unconfigured";
    case Lifecycle::inactive: return "inactive";
    case Lifecycle::active: return "active";
    case Lifecycle::error: return "error";
  }
  return "?";
}

const char* to_string(HalStatus s) noexcept {
  switch (s) {
    case HalStatus::ok: return "ok";
    case HalStatus::failed: return "failed";
    case HalStatus::invalid_state: return "invalid_state";
    case HalStatus::not_supported: return "not_supported";
  }
  return "?";
}

const char* to_string(ReadStatus s) noexcept {
  switch (s) {
    case ReadStatus::ok: return "ok";
    case ReadStatus::no_new_sample: return "no_new_sample";
    case ReadStatus::disconnected: return "disconnected";
    case ReadStatus::error: return "error";
  }
  return "?";
}

const char* to_string(WriteStatus s) noexcept {
  switch (s) {
    case WriteStatus::ok: return "ok";
    case WriteStatus::dropped: return "dropped";
    case WriteStatus::disconnected: return "disconnected";
    case WriteStatus::error: return "error";
  }
  return "?";
}

const char* to_string(DeviceId d) noexcept {
  switch (d) {
    case DeviceId::haptic: return "haptic";
    case DeviceId::arm: return "arm";
    case DeviceId::safety_node: return "safety_node";
  }
  return "?";
}

}  // namespace pcnl::hal
