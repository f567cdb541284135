#include "hal/falcon/falcon_device.hpp"

#include <time.h>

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
}  // namespace

FalconDevice::FalconDevice(std::shared_ptr<FtdiLink> link, FalconOptions opt) : link_(std::move(link)), opt_(std::move(opt)) {}

FalconDevice::~FalconDevice() { stop_thread(); }

bool FalconDevice::normal_mode() {
  return link_->purge() && link_->set_latency_ms(1) && link_->set_baud(kBaudRun) && link_->set_line_8n1_no_flow() &&
         link_->purge();
}

bool FalconDevice::exchange(const pcnl::falcon::Command& c, pcnl::falcon::Status& s, int timeout_us) {
  const pcnl::falcon::Packet out = pcnl::falcon::encode_command(c);
  if (link_->write(out.data(), out.size()) != 16) return false;
  pcnl::falcon::PacketReader reader;
  const auto end = clock_type::now() + std::chrono::microseconds(timeout_us);
  while (clock_type::now() < end) {
    const int r = link_->read(rx_, sizeof rx_, 1000);
    if (r < 0) return false;
    reader.feed(rx_, static_cast<std::size_t>(r));
    pcnl::falcon::Packet p;
    if (reader.next(p) && pcnl::falcon::decode_status(p, s)) return true;
  }
  return false;
}

bool FalconDevice::has_firmware() {
  pcnl::falcon::Status s;
  for (int round = 0; round < 10; ++round) {
    if (exchange(pcnl::falcon::Command{}, s, 10000)) return true;
  }
  return false;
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
    link_->close();
    if (!link_->open(ignored)) continue;
    bool ok = link_->purge() && link_->set_latency_ms(16) && link_->set_baud(kBaudBoot) && link_->set_line_8n1_no_flow() &&
              link_->set_rts(false) && link_->set_dtr(false) && link_->set_dtr(true);
    // Handshake: LF C CR → LF D , CR, possibly after a stray NUL; a few tries.
    bool hand = false;
    for (int t = 0; ok && t < 20 && !hand; ++t) {
      const std::uint8_t hello[3] = {0x0A, 'C', 0x0D};
      link_->write(hello, 3);
      std::uint8_t b[8];
      int got = 0;
      for (int k = 0; k < 20 && got < 5; ++k) {
        const int r = link_->read(b + got, sizeof b - static_cast<std::size_t>(got), 50000);
        if (r <= 0) break;
        got += r;
        const int off = got > 0 && b[0] == 0 ? 1 : 0;
        if (got - off >= 4 && b[off] == 0x0A && b[off + 1] == 'D' && b[off + 2] == ',' && b[off + 3] == 0x0D) hand = true;
      }
    }
    if (!hand) continue;
    ok = link_->set_dtr(false) && link_->set_baud(kBaudUpload) && link_->purge();
    const std::uint8_t sync = 'A';
    std::uint8_t back = 0;
    if (!ok || link_->write(&sync, 1) != 1 || link_->read(&back, 1, 200000) != 1 || back != 'A') continue;
    bool echoed = true;
    for (std::size_t at = 0; at < image.size() && echoed; at += 62) {
      const std::size_t n = std::min<std::size_t>(62, image.size() - at);
      if (link_->write(image.data() + at, n) != static_cast<int>(n)) echoed = false;
      std::size_t got = 0;
      std::uint8_t echo[64];
      while (echoed && got < n) {
        const int r = link_->read(echo + got, n - got, 100000);
        if (r <= 0) echoed = false;
        else got += static_cast<std::size_t>(r);
      }
      for (std::size_t i = 0; echoed && i < n; ++i) echoed = echo[i] == image[at + i];
    }
    if (!echoed) continue;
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
  if (!link_->open(why_)) return false;
  if (!normal_mode()) return why_ = "the FTDI bridge refused its settings (USB error)", false;
  if (has_firmware()) return true;
  return load_firmware();
}

bool FalconDevice::on_activate() {
  fault_ = false;
  fault_reason_ = 0;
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
  io_ = std::thread([this] { loop(); });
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
  return true;
}

void FalconDevice::on_cleanup() {
  stop_thread();
  link_->close();
}

void FalconDevice::stop_thread() {
  run_ = false;
  if (io_.joinable()) io_.join();
  pcnl::falcon::Status s;
  exchange(pcnl::falcon::Command{}, s, 5000);  // zero torque on the way out
}

std::int64_t FalconDevice::now() const noexcept { return opt_.clock ? opt_.clock->now_ns() : now_ns(); }

void FalconDevice::loop() {
  Loop l;
  l.last_valid = now();
  while (run_ && cycle(l)) {}
  pcnl::falcon::Status s;
  exchange(pcnl::falcon::Command{}, s, 5000);  // zero torque
}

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
      fault_reason_ = 1;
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
      fault_reason_ = 2;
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
  st.fault = false;
  state_.publish();
  return true;
}

ReadStatus FalconDevice::read(HapticSample& out) noexcept {
  if (lifecycle() == Lifecycle::unconfigured) return ReadStatus::disconnected;
  const bool fresh = state_.take(last_);
  out = last_.sample;
  if (fault_) {
    // The I/O has stopped on a link fault: the device is in error until cleanup (hal/device.hpp).
    if (lifecycle() == Lifecycle::active) enter_error();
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

FalconCounters FalconDevice::counters() const { return {loops_.load(), resends_.load(), bad_.load(), fk_fail_.load()}; }

}  // namespace pcnl::hal::falcon
