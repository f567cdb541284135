// The Falcon's recovery while the loop runs (falcon_device.hpp, "Recovery"): the device's own
// thread (the I/O loop; after a link fault, the reconnect attempts), and on the loop thread
// maintain(), request_activation() and recovery_text(), which never block. With external_io
// there is no device thread: maintain() makes one bounded reconnect step per call.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>

#include "hal/falcon/falcon_device.hpp"

namespace pcnl::hal::falcon {

namespace {
constexpr int kProbeRounds = 10;  // the firmware check: as configure's has_firmware()
constexpr int kProbeUs = 200;     // external_io: one probe per maintain() call, bounded
void nap() { std::this_thread::sleep_for(std::chrono::milliseconds(1)); }
}  // namespace

void FalconDevice::thread_main() {
  while (alive_) {
    Loop l;
    l.last_valid = now();
    while (run_ && cycle(l)) {}
    pcnl::falcon::Status s;
    exchange(pcnl::falcon::Command{}, s, 5000);          // zero torque
    if (!fault_ || fault_reason_ != kLinkFault) return;  // stopped, or stuck: no reconnect
    run_ = false;
    if (!reconnect_on_thread()) return;  // stopped meanwhile
    while (alive_ && !run_) nap();       // parked until request_activation
  }
}

bool FalconDevice::reopen() {
  link_->close();
  return link_->open(open_why_) && normal_mode();
}

void FalconDevice::retry_later(int reason) noexcept {
  fault_reason_ = reason;
  backoff_s_ = backoff_s_ == 0 ? opt_.reconnect_min : std::min(2 * backoff_s_, opt_.reconnect_max);
  next_try_ns_ = now() + static_cast<std::int64_t>(backoff_s_ * 1e9);
  rec_ = Recovery::backoff;
}

void FalconDevice::reconnected() noexcept {
  fault_reason_ = kNone;
  io_homed_ = false;
  fault_ = false;
  rec_ = Recovery::reconnected;  // last: maintain() acts on it
}

bool FalconDevice::reconnect_on_thread() {
  while (alive_ && rec_.load() != Recovery::backoff) nap();  // until maintain() asks
  while (alive_) {
    if (now() < next_try_ns_.load()) {
      nap();
      continue;
    }
    ++attempt_;
    rec_ = Recovery::checking;
    const bool link = reopen();
    if (link && has_firmware()) return reconnected(), true;  // up to 10 × 10 ms: on this thread only
    retry_later(link ? kNoFirmware : kLinkFault);
  }
  return false;
}

void FalconDevice::reconnect_step() noexcept {
  if (rec_ == Recovery::backoff) {
    if (now() < next_try_ns_.load()) return;
    ++attempt_;
    if (!reopen()) return retry_later(kLinkFault);
    probes_ = 0;
    rec_ = Recovery::checking;
  }
  pcnl::falcon::Status s;
  if (exchange(pcnl::falcon::Command{}, s, kProbeUs)) return reconnected();
  if (++probes_ >= kProbeRounds) retry_later(kNoFirmware);  // answers nothing: no firmware runs
}

void FalconDevice::maintain() noexcept {
  const Lifecycle lc = lifecycle();
  if (fault_ && (lc == Lifecycle::active || (lc == Lifecycle::inactive && rec_ == Recovery::homing)))
    enter_error();  // as read() would
  const Recovery r = rec_.load();
  if (r == Recovery::idle || r == Recovery::homing) {
    if (lifecycle() == Lifecycle::error && fault_ && fault_reason_ == kLinkFault) {
      // A link fault: the first attempt at once. Threaded, the device thread takes it from here.
      run_ = false;
      attempt_ = 0, probes_ = 0;
      backoff_s_ = 0;
      next_try_ns_ = now();
      rec_ = Recovery::backoff;
      if (opt_.external_io) reconnect_step();
    } else if (r == Recovery::homing && io_homed_) {
      rec_ = Recovery::idle;
      recovered(Lifecycle::active);
    }
  } else if ((r == Recovery::backoff || r == Recovery::checking) && opt_.external_io) {
    reconnect_step();
  }
  if (rec_ == Recovery::reconnected && lifecycle() == Lifecycle::error) recovered(Lifecycle::inactive);
}

HalStatus FalconDevice::request_activation() noexcept {
  if (lifecycle() != Lifecycle::inactive) return HalStatus::invalid_state;
  if (rec_ == Recovery::homing) return HalStatus::ok;  // already on its way
  fault_ = false;
  fault_reason_ = kNone;
  forget_sample();  // the device thread is parked or absent: nothing publishes
  rec_ = Recovery::homing;
  if (opt_.external_io) {  // the owner's service() runs the cycles, the LED red until homed
    ext_ = Loop{};
    ext_.last_valid = now();
    run_ = true;
    return HalStatus::ok;
  }
  if (io_.joinable()) {  // the device thread parked after its reconnect: it starts the I/O
    run_ = true;
    return HalStatus::ok;
  }
  alive_ = true, run_ = true;  // configured (or deactivated) without a thread: start one
  try {
    io_ = std::thread([this] { thread_main(); });
  } catch (...) {
    alive_ = false, run_ = false;
    rec_ = Recovery::idle;
    return HalStatus::failed;
  }
  return HalStatus::ok;
}

const char* FalconDevice::recovery_text() const noexcept {
  const double next_s = std::max(0.0, static_cast<double>(next_try_ns_.load() - now()) * 1e-9);
  switch (rec_.load()) {
    case Recovery::idle: return "";
    case Recovery::backoff:
      if (fault_reason_ == kNoFirmware) {
        std::snprintf(text_.data(), text_.size(),
                      "reconnected, but the Falcon has lost its firmware (it lost power): cleanup, then configure "
                      "loads your image (pcnld does at start-up); checking again: attempt %d, next in %.1f s",
                      attempt_.load() + 1, next_s);
      } else {
        std::snprintf(text_.data(), text_.size(), "reconnecting: attempt %d, next in %.1f s", attempt_.load() + 1, next_s);
      }
      return text_.data();
    case Recovery::checking:
      std::snprintf(text_.data(), text_.size(), "reconnecting: attempt %d, checking the firmware", attempt_.load());
      return text_.data();
    case Recovery::reconnected:
      return lifecycle() == Lifecycle::inactive ? "reconnected: activate starts the homing (nothing moves until then)" : "";
    case Recovery::homing: return "homing: pull the grip all the way out, then push it straight in";
  }
  return "";
}

}  // namespace pcnl::hal::falcon
