#include "hal/falcon/sim_falcon.hpp"

#include <chrono>
#include <cmath>
#include <thread>

namespace pcnl::hal::falcon {

using pcnl::falcon::Packet;

namespace {
constexpr int kNulDelayUs = 2000;  // the stray NUL arrives this long after a baud change (spec §12)
}  // namespace

void SimFalcon::log(std::string e) {
  if (events_.size() < 100000) events_.push_back(std::move(e));
}

// The stray NUL of the last baud change reaches the host's buffer once its delay has passed:
// during a wait that long, or else by the host's next read, so a purge that comes too soon
// after the change misses it (deterministic: no wall clock).
void SimFalcon::deliver_due_nul() {
  if (nul_pending_) rx_.push_back(0), nul_pending_ = false;
}

bool SimFalcon::open(std::string& why) {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return why = "no Novint Falcon (simulated: unplugged)", false;
  log("open");
  return true;
}

bool SimFalcon::set_baud(int baud) {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log("baud " + std::to_string(baud));
  baud_ = baud;
  if (mode_ == Mode::boot_armed && baud == kBaudUpload && !dtr_) mode_ = Mode::boot_sync;
  if (mode_ == Mode::uploading && baud == kBaudRun && uploaded_ >= opt_.min_upload) mode_ = Mode::running;
  if (opt_.p_stray_nul > 0 && std::uniform_real_distribution<double>(0, 1)(rng_) < opt_.p_stray_nul) nul_pending_ = true;
  return true;
}

bool SimFalcon::set_dtr(bool high) {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log(high ? "dtr 1" : "dtr 0");
  if (high && !dtr_ && baud_ == kBaudBoot && mode_ != Mode::running) mode_ = Mode::boot_armed, uploaded_ = 0;
  dtr_ = high;
  return true;
}

bool SimFalcon::set_latency_ms(int ms) {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log("latency " + std::to_string(ms));
  return true;
}

bool SimFalcon::set_line_8n1_no_flow() {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log("line");
  return true;
}

bool SimFalcon::set_rts(bool high) {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log(high ? "rts 1" : "rts 0");
  return true;
}

bool SimFalcon::purge() {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log("purge");
  rx_.clear();
  in_.clear();
  held_.clear();
  return true;
}

bool SimFalcon::usb_reset() {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return false;
  log("reset");
  rx_.clear();  // the SIO reset empties the chip's FIFOs
  in_.clear();
  held_.clear();
  return true;
}

void SimFalcon::wait_us(int us) noexcept {
  std::lock_guard<std::mutex> l(m_);
  log("wait " + std::to_string(us));
  if (us >= kNulDelayUs) deliver_due_nul();
}

int SimFalcon::write(const std::uint8_t* p, std::size_t n) noexcept {
  std::lock_guard<std::mutex> l(m_);
  if (unplugged_) return -1;
  if (mode_ != Mode::running) log("write " + std::to_string(n));
  switch (mode_) {
    case Mode::no_firmware: return static_cast<int>(n);  // nothing answers
    case Mode::boot_armed:
      in_.insert(in_.end(), p, p + n);
      if (baud_ == kBaudBoot && in_.size() >= 3 && in_[in_.size() - 3] == 0x0A && in_[in_.size() - 2] == 'C' &&
          in_.back() == 0x0D) {
        if (opt_.p_stray_nul > 0 && std::uniform_real_distribution<double>(0, 1)(rng_) < opt_.p_stray_nul) rx_.push_back(0);
        for (std::uint8_t b : {std::uint8_t{0x0A}, std::uint8_t{'D'}, std::uint8_t{','}, std::uint8_t{0x0D}}) rx_.push_back(b);
        in_.clear();
      }
      return static_cast<int>(n);
    case Mode::boot_sync:
      for (std::size_t i = 0; i < n; ++i) {
        if (p[i] == 'A') {
          rx_.push_back('A');
          mode_ = Mode::uploading;
          uploaded_ = 0;
          for (std::size_t j = i + 1; j < n; ++j) rx_.push_back(p[j]), ++uploaded_;
          break;
        }
      }
      return static_cast<int>(n);
    case Mode::uploading:
      for (std::size_t i = 0; i < n; ++i) rx_.push_back(p[i]);
      uploaded_ += n;
      return static_cast<int>(n);
    case Mode::running:
      in_.insert(in_.end(), p, p + n);
      while (in_.size() >= 16) {
        std::size_t at = 0;
        while (at < in_.size() && in_[at] != '<') ++at;
        in_.erase(in_.begin(), in_.begin() + static_cast<long>(at));
        if (in_.size() < 16) break;
        Packet pk;
        std::copy(in_.begin(), in_.begin() + 16, pk.begin());
        if (pk[15] != '>') {
          in_.erase(in_.begin());
          continue;
        }
        in_.erase(in_.begin(), in_.begin() + 16);
        runtime_packet(pk);
      }
      return static_cast<int>(n);
  }
  return static_cast<int>(n);
}

void SimFalcon::runtime_packet(const Packet& pk) {
  pcnl::falcon::Command c;
  if (!pcnl::falcon::decode_command(pk, c)) return;
  cmd_ = c.motor;
  leds_ = c.leds;
  pcnl::falcon::Vec3 th;
  const bool ok = pcnl::falcon::inverse(grip_, th);
  // Homing: with the bit set, an arm homes once pulled fully out, then pushed in.
  if (!c.homing) homed_ = 0;
  for (int i = 0; i < 3 && ok && c.homing; ++i) {
    const double deg = th[i] * 180.0 / M_PI;
    if (deg > 66.8) was_out_[i] = true;
    if (was_out_[i] && deg < -6.1) homed_ |= static_cast<std::uint8_t>(1u << i);
  }
  pcnl::falcon::Status s;
  for (int i = 0; i < 3; ++i) {
    const int counts = ok ? pcnl::falcon::counts_from_thigh_deg(th[i] * 180.0 / M_PI) : 0;
    // before homing, counts are relative to an arbitrary power-up pose
    s.encoder[i] = static_cast<std::int16_t>((homed_ >> i) & 1 ? counts : counts + 700);
  }
  if (stuck_) s.encoder = frozen_;
  else frozen_ = s.encoder;
  s.homed = homed_;
  s.buttons = buttons_;
  Packet reply = pcnl::falcon::encode_status(s);
  // A reply held back from the previous command comes first, late; this one may be held in turn.
  for (std::uint8_t b : held_) rx_.push_back(b);
  held_.clear();
  std::uniform_real_distribution<double> u(0, 1);
  if (drop_replies_ > 0) {
    --drop_replies_;
    return;
  }
  if (opt_.p_drop > 0 && u(rng_) < opt_.p_drop) return;
  if (opt_.p_corrupt > 0 && u(rng_) < opt_.p_corrupt) reply[1 + rng_() % 14] = '>';
  ++replies_;
  if (delay_replies_ > 0) {
    --delay_replies_;
    held_.assign(reply.begin(), reply.end());
    return;
  }
  for (std::uint8_t b : reply) rx_.push_back(b);
  not_before_ = std::chrono::steady_clock::now() + std::chrono::microseconds(opt_.reply_delay_us);
}

int SimFalcon::read(std::uint8_t* p, std::size_t n, int timeout_us) noexcept {
  const auto end = std::chrono::steady_clock::now() + std::chrono::microseconds(timeout_us);
  while (true) {
    {
      std::lock_guard<std::mutex> l(m_);
      if (unplugged_) return -1;
      deliver_due_nul();
      if (!rx_.empty() && (mode_ != Mode::running || std::chrono::steady_clock::now() >= not_before_)) {
        std::size_t k = 0;
        while (k < n && !rx_.empty()) p[k++] = rx_.front(), rx_.pop_front();
        return static_cast<int>(k);
      }
    }
    if (std::chrono::steady_clock::now() >= end) return 0;
    std::this_thread::sleep_for(std::chrono::microseconds(50));
  }
}

void SimFalcon::set_grip(const pcnl::falcon::Vec3& p) {
  std::lock_guard<std::mutex> l(m_);
  grip_ = p;
}
void SimFalcon::force_homed() {
  std::lock_guard<std::mutex> l(m_);
  homed_ = 7;
}
void SimFalcon::set_buttons(std::uint8_t b) {
  std::lock_guard<std::mutex> l(m_);
  buttons_ = b;
}
void SimFalcon::unplug(bool on) {
  std::lock_guard<std::mutex> l(m_);
  unplugged_ = on;
  if (!on) return;
  if (!opt_.firmware_survives_unplug) mode_ = Mode::no_firmware;
  homed_ = 0, leds_ = 0;
  for (bool& out : was_out_) out = false;
  rx_.clear(), in_.clear(), held_.clear();  // the bytes in flight are gone with the cable
}
void SimFalcon::set_reply_delay_us(int us) {
  std::lock_guard<std::mutex> l(m_);
  opt_.reply_delay_us = us;
}
void SimFalcon::delay_replies(int n) {
  std::lock_guard<std::mutex> l(m_);
  delay_replies_ = n;
}
void SimFalcon::drop_replies(int n) {
  std::lock_guard<std::mutex> l(m_);
  drop_replies_ = n;
}
std::vector<std::string> SimFalcon::events() const {
  std::lock_guard<std::mutex> l(m_);
  return events_;
}
std::uint64_t SimFalcon::replies_sent() const {
  std::lock_guard<std::mutex> l(m_);
  return replies_;
}
void SimFalcon::stick_encoders(bool on) {
  std::lock_guard<std::mutex> l(m_);
  stuck_ = on;
}
pcnl::falcon::Vec3 SimFalcon::rendered_force() const {
  std::lock_guard<std::mutex> l(m_);
  return pcnl::falcon::force_from_commands(grip_, cmd_, opt_.gain);
}
std::array<int, 3> SimFalcon::last_command() const {
  std::lock_guard<std::mutex> l(m_);
  return cmd_;
}
bool SimFalcon::try_last_command(std::array<int, 3>& out) const noexcept {
  std::unique_lock<std::mutex> l(m_, std::try_to_lock);
  if (!l.owns_lock()) return false;
  out = cmd_;
  return true;
}
std::uint8_t SimFalcon::last_leds() const {
  std::lock_guard<std::mutex> l(m_);
  return leds_;
}
bool SimFalcon::awaiting_homing() const {
  std::lock_guard<std::mutex> l(m_);
  return !unplugged_ && mode_ == Mode::running && (leds_ & pcnl::falcon::kLedRed) && homed_ != 7;
}
SimFalcon::Mode SimFalcon::mode() const {
  std::lock_guard<std::mutex> l(m_);
  return mode_;
}
std::size_t SimFalcon::uploaded() const {
  std::lock_guard<std::mutex> l(m_);
  return uploaded_;
}

}  // namespace pcnl::hal::falcon
