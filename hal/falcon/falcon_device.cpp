#include "hal/falcon/falcon_device.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iterator>
#include <vector>

#include "src/falcon/packet.hpp"

namespace pcnl::hal::falcon {

namespace {
using clock_type = std::chrono::steady_clock;
std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(clock_type::now().time_since_epoch()).count();
}
constexpr double kDeg = M_PI / 180.0;
constexpr int kMaxOwed = 4;  // unanswered writes remembered (more: the link is gone anyway)
}  // namespace

FalconDevice::FalconDevice(std::shared_ptr<FtdiLink> link, FalconOptions opt) : link_(std::move(link)), opt_(std::move(opt)) {
  open_why_.reserve(256);
}

FalconDevice::~FalconDevice() { stop_thread(); }

bool FalconDevice::set_baud(int baud) {
  if (!link_->set_baud(baud)) return false;
  // The line settles, and a stray NUL may arrive, a few ms after a baud change (spec §3.3
  // step 10, §12): wait before the purge that follows. On the link's time, not the wall's.
  link_->wait_us(static_cast<int>(opt_.baud_settle * 1e6));
  return true;
}

bool FalconDevice::purge() {
  reader_.clear();
  owed_ = 0, unsure_ = false;  // the purge empties both FIFOs: what was owed is given up
  return link_->purge();
}

bool FalconDevice::normal_mode() {
  return purge() && link_->set_latency_ms(1) && set_baud(kBaudRun) && link_->set_line_8n1_no_flow() && purge();
}

// Strict request/response without sequence numbers (spec §4.1, §5): what the host holds before
// it writes answers an earlier write. Discards what is left of the last read and, after an
// exchange that did not end with its own reply (owed_), whatever the link holds now; a whole
// packet among it is the owed reply. Unsure (one packet came for two requests): listen for up
// to a reply timeout first; nothing → the owed reply was lost.
void FalconDevice::drain(int listen_us) noexcept {
  std::uint64_t stale = reader_.buffered();
  reader_.clear();
  if (owed_ > 0) {
    pcnl::falcon::PacketReader old;
    int wait = unsure_ ? listen_us : 0;
    for (int r; (r = link_->read(rx_, sizeof rx_, wait)) > 0; wait = 0) {
      stale += static_cast<std::uint64_t>(r);
      old.feed(rx_, static_cast<std::size_t>(r));
      for (pcnl::falcon::Packet p; owed_ > 0 && old.next(p);) --owed_, ++late_;
    }
    if (unsure_) owed_ = 0, unsure_ = false;
  }
  stale_ += stale;
}

bool FalconDevice::exchange(const pcnl::falcon::Command& c, pcnl::falcon::Status& s, int timeout_us) {
  drain(timeout_us);
  const pcnl::falcon::Packet out = pcnl::falcon::encode_command(c);
  if (link_->write(out.data(), out.size()) != 16) return false;
  int taken = 0;  // packets that came in answer to earlier writes (replies come in order)
  const std::uint32_t dropped = reader_.dropped_bytes();
  const auto end = clock_type::now() + std::chrono::microseconds(timeout_us);
  while (clock_type::now() < end) {
    // Never past the exchange's own timeout (external_io probes are 200 µs).
    const auto left = std::chrono::duration_cast<std::chrono::microseconds>(end - clock_type::now()).count();
    const int r = link_->read(rx_, sizeof rx_, static_cast<int>(std::clamp<long>(left, 0, 1000)));
    if (r < 0) return false;
    reader_.feed(rx_, static_cast<std::size_t>(r));
    for (pcnl::falcon::Packet p; reader_.next(p);) {
      if (owed_ > 0) {
        --owed_, ++taken, ++late_, stale_ += 16;
        continue;
      }
      unsure_ = false;
      bad_ += reader_.dropped_bytes() - dropped;
      return pcnl::falcon::decode_status(p, s);
    }
  }
  // No reply in time: this one is owed too. If packets came and all were taken for earlier
  // writes, one of those may have been lost instead: the next exchange listens first to tell.
  owed_ = std::min(owed_ + 1, kMaxOwed);
  unsure_ = taken > 0;
  return false;
}

bool FalconDevice::has_firmware() {
  pcnl::falcon::Status s;
  for (int round = 0; round < 10; ++round) {
    if (exchange(pcnl::falcon::Command{}, s, 10000)) return true;
  }
  return false;
}

// Bootloader steps 1–8 (spec §3.3) on a freshly opened link: reset the chip's serial side,
// purge, boot settings, the DTR edge, then `LF C CR` → `LF D , CR` (after a stray NUL or not).
bool FalconDevice::bootloader_handshake() {
  if (!(link_->usb_reset() && purge() && link_->set_latency_ms(16) && set_baud(kBaudBoot) && purge() &&
        link_->set_line_8n1_no_flow() && link_->set_rts(false) && link_->set_dtr(false) && link_->set_dtr(true)))
    return false;
  for (int t = 0; t < 20; ++t) {
    const std::uint8_t hello[3] = {0x0A, 'C', 0x0D};
    link_->write(hello, 3);
    std::uint8_t b[8];
    int got = 0;
    for (int k = 0; k < 20 && got < 5; ++k) {
      const int r = link_->read(b + got, sizeof b - static_cast<std::size_t>(got), 50000);
      if (r <= 0) break;
      got += r;
      const int off = got > 0 && b[0] == 0 ? 1 : 0;
      if (got - off >= 4 && b[off] == 0x0A && b[off + 1] == 'D' && b[off + 2] == ',' && b[off + 3] == 0x0D) return true;
    }
  }
  return false;
}

// Steps 9–12: DTR low, the upload baud (then the pause and a purge), the `A` sync, and the
// image in 62-byte chunks, each echoed byte for byte.
bool FalconDevice::upload(const std::vector<std::uint8_t>& image) {
  const std::uint8_t sync = 'A';
  std::uint8_t back = 0;
  if (!(link_->set_dtr(false) && set_baud(kBaudUpload) && purge()) || link_->write(&sync, 1) != 1 ||
      link_->read(&back, 1, 200000) != 1 || back != 'A')
    return false;
  for (std::size_t at = 0; at < image.size(); at += 62) {
    const std::size_t n = std::min<std::size_t>(62, image.size() - at);
    if (link_->write(image.data() + at, n) != static_cast<int>(n)) return false;
    std::size_t got = 0;
    std::uint8_t echo[64];
    while (got < n) {
      const int r = link_->read(echo + got, n - got, 100000);
      if (r <= 0) return false;
      got += static_cast<std::size_t>(r);
    }
    if (!std::equal(echo, echo + n, image.begin() + static_cast<long>(at))) return false;
  }
  return true;
}

bool FalconDevice::load_firmware() {
  if (opt_.firmware_path.empty()) {
    why_ =
        "the Falcon has no firmware loaded and no image is configured: set falcon.firmware_path to your copy of "
        "Novint's firmware (it is not shipped with pcnl)";
    return false;
  }
  std::ifstream in(opt_.firmware_path, std::ios::binary);
  if (!in) return why_ = "cannot read the Falcon firmware image '" + opt_.firmware_path + "'", false;
  const std::vector<std::uint8_t> image((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (image.empty()) return why_ = "the Falcon firmware image '" + opt_.firmware_path + "' is empty", false;
  for (int attempt = 1; attempt <= opt_.load_attempts; ++attempt) {
    std::string ignored;
    link_->close();  // close and reopen between attempts (spec §3.3, §12)
    if (!link_->open(ignored) || !bootloader_handshake() || !upload(image)) continue;
    if (normal_mode() && has_firmware()) {
      loaded_firmware_ = true;
      return true;
    }
  }
  why_ = "loading the Falcon firmware failed after " + std::to_string(opt_.load_attempts) +
         " attempts (replug it, prefer a direct USB port over a hub)";
  return false;
}

bool FalconDevice::on_configure() {
  loaded_firmware_ = false;
  fault_ = false;  // the fault of the last run was left with cleanup
  fault_reason_ = kNone;
  if (!link_->open(why_)) return false;
  if (!normal_mode()) return why_ = "the FTDI bridge refused its settings (USB error)", false;
  if (has_firmware()) return true;
  return load_firmware();
}

bool FalconDevice::on_activate() {
  if (io_.joinable()) stop_thread();  // a thread parked after a reconnect: a blocking activation replaces it
  rec_ = Recovery::idle;
  fault_ = false;
  fault_reason_ = kNone;
  forget_sample();  // homed means homed by this activation, not a sample left from the last
  run_ = true;
  if (opt_.external_io) {
    ext_ = Loop{};
    ext_.last_valid = now();
    const int cycles = static_cast<int>(opt_.homing_timeout * 1000);
    for (int k = 0; k < cycles && !fault_; ++k) {
      service();
      HapticSample s;
      read(s);
      if (last_.sample.homed) return true;
      if (opt_.homing_wait) opt_.homing_wait();
    }
    run_ = false;
    if (!fault_) why_ = "the Falcon did not home: pull the grip all the way out, then push it straight all the way in";
    return false;
  }
  alive_ = true;
  io_ = std::thread([this] { thread_main(); });
  const auto end = clock_type::now() + std::chrono::duration<double>(opt_.homing_timeout);
  while (clock_type::now() < end) {
    HapticSample s;
    read(s);
    if (last_.sample.homed) return true;
    if (fault_) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  stop_thread();
  if (!fault_) why_ = "the Falcon did not home: pull the grip all the way out, then push it straight all the way in";
  return false;
}

bool FalconDevice::on_deactivate() {
  stop_thread();
  rec_ = Recovery::idle;
  return true;
}

void FalconDevice::on_cleanup() {
  stop_thread();
  rec_ = Recovery::idle;  // cancels a reconnect or an activation in progress
  link_->close();
}

void FalconDevice::stop_thread() {
  alive_ = false;
  run_ = false;
  if (io_.joinable()) io_.join();
  pcnl::falcon::Status s;
  exchange(pcnl::falcon::Command{}, s, 5000);  // zero torque on the way out
}

void FalconDevice::forget_sample() noexcept {
  // take() hands out the last slot again when nothing newer came: publish an empty one and take
  // it (the writer's side too: no I/O runs now, the device thread is parked or absent).
  state_.write_slot() = State{};
  state_.publish();
  state_.take(last_);
  io_homed_ = false;
}

std::int64_t FalconDevice::now() const noexcept { return opt_.clock ? opt_.clock->now_ns() : now_ns(); }

void FalconDevice::service() noexcept {
  if (!opt_.external_io || !run_ || fault_) return;
  if (!cycle(ext_)) {
    pcnl::falcon::Status s;
    exchange(pcnl::falcon::Command{}, s, 5000);  // zero torque
  }
}

bool FalconDevice::cycle(Loop& l) {
  force_.take(l.force);
  const bool panic = panic_.load(std::memory_order_acquire);
  if (panic) l.force.setZero();  // the fatal path: zero torque, whatever the loop wrote
  pcnl::falcon::Command c;
  c.homing = true;
  c.leds = l.homed_before ? pcnl::falcon::kLedGreen : pcnl::falcon::kLedRed;
  if (l.homed_before && l.have_p) {
    std::array<int, 3> m;
    if (pcnl::falcon::motor_commands(l.p, l.force, opt_.force, m)) c.motor = m;
  }
  const std::int64_t link_timeout = static_cast<std::int64_t>(opt_.link_timeout * 1e9);
  pcnl::falcon::Status s;
  bool got = false;
  // Threaded: resend every reply_timeout until the link timeout. External (stepped by a
  // simulated world): one short attempt per cycle, so that the caller's loop never stalls.
  const int max_tries = opt_.external_io ? 1 : 20;
  const int timeout_us = opt_.external_io ? 200 : static_cast<int>(opt_.reply_timeout * 1e6);
  for (int tries = 0; tries < max_tries && run_ && !got; ++tries) {
    got = exchange(c, s, timeout_us);
    if (!got) ++resends_;
    if (now() - l.last_valid > link_timeout) break;
  }
  const std::int64_t t = now();
  if (!got) {
    if (t - l.last_valid > link_timeout) {
      fault_reason_ = kLinkFault;
      fault_ = true;
      return false;
    }
    return true;
  }
  l.last_valid = t;
  ++loops_;
  if (panic) panic_sent_.store(true, std::memory_order_release);
  const bool homed = s.all_homed();
  if (homed != l.homed_before) l.have_p = false;  // the encoders jump at homing: no warm start
  l.homed_before = homed;
  pcnl::falcon::Vec3 th;
  for (int i = 0; i < 3; ++i) th[i] = pcnl::falcon::thigh_deg_from_counts(s.encoder[i]) * kDeg;
  const pcnl::falcon::FkResult fk = pcnl::falcon::forward(th, l.have_p ? l.p : pcnl::falcon::Vec3(0, 0, 0.125));
  if (fk.ok) l.p = fk.p, l.have_p = true;
  else ++fk_fail_;
  // Encoders frozen while a real force is rendered: a stuck device (spec §12).
  if (s.encoder == l.last_enc && l.force.norm() > opt_.stuck_force && homed) {
    if (l.stuck_since < 0) l.stuck_since = t;
    if (t - l.stuck_since > static_cast<std::int64_t>(opt_.stuck_timeout * 1e9)) {
      fault_reason_ = kStuck;
      fault_ = true;
      return false;
    }
  } else {
    l.stuck_since = -1;
  }
  l.last_enc = s.encoder;
  State& st = state_.write_slot();
  st.sample.stamp_ns = t;
  st.sample.measured_cp = kin::Vec3(l.p.x(), l.p.y(), l.p.z());
  st.sample.buttons = s.buttons;
  st.sample.homed = homed && l.have_p;
  io_homed_.store(st.sample.homed, std::memory_order_release);
  st.fault = false;
  state_.publish();
  return true;
}

ReadStatus FalconDevice::read(HapticSample& out) noexcept {
  if (lifecycle() == Lifecycle::unconfigured) return ReadStatus::disconnected;
  const bool fresh = state_.take(last_);
  out = last_.sample;
  if (fault_) {
    // The I/O has stopped on a fault: the device is in error until maintain() reconnects (a
    // link fault) or cleanup (hal/device.hpp). Inactive with a fault: a requested activation's.
    if (lifecycle() == Lifecycle::active || (lifecycle() == Lifecycle::inactive && rec_ == Recovery::homing)) enter_error();
    return ReadStatus::disconnected;
  }
  if (!run_) return ReadStatus::no_new_sample;
  return fresh ? ReadStatus::ok : ReadStatus::no_new_sample;
}

WriteStatus FalconDevice::write(const HapticCommand& cmd) noexcept {
  if (fault_) return WriteStatus::disconnected;
  if (!run_) return WriteStatus::dropped;
  force_.write_slot() = cmd.servo_cf.allFinite() ? cmd.servo_cf : kin::Vec3::Zero();
  force_.publish();
  return WriteStatus::ok;
}

void FalconDevice::panic_stop() noexcept {
  if (panic_.exchange(true, std::memory_order_acq_rel)) return;
  if (!opt_.external_io && run_.load()) {
    for (int k = 0; k < 50 && !panic_sent_.load(std::memory_order_acquire); ++k) {
      const timespec pause{0, 100'000};
      nanosleep(&pause, nullptr);
    }
    if (panic_sent_.load(std::memory_order_acquire)) return;
  }
  const pcnl::falcon::Packet out = pcnl::falcon::encode_command(pcnl::falcon::Command{});  // zero torque
  link_->write(out.data(), out.size());
}

FalconCounters FalconDevice::counters() const {
  return {loops_.load(),
          resends_.load(),
          bad_.load(),
          fk_fail_.load(),
          stale_.load(),
          late_.load(),
          static_cast<std::uint64_t>(attempt_.load())};
}

}  // namespace pcnl::hal::falcon
