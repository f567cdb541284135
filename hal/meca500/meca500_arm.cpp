#include "hal/meca500/meca500_arm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace pcnl::hal::meca500 {

namespace {
constexpr double kDeg = M_PI / 180.0;
std::string z(const char* s) { return std::string(s) + '\0'; }
}  // namespace

Meca500Arm::Meca500Arm(std::unique_ptr<Transport> transport, Meca500Options opt) : tx_(std::move(transport)), opt_(opt) {}

bool Meca500Arm::send(const std::string& frame) noexcept {
  std::size_t off = 0;
  for (int tries = 0; off < frame.size() && tries < 1000; ++tries) {
    const long w = tx_->send(frame.data() + off, frame.size() - off);
    if (w < 0) return false;
    off += static_cast<std::size_t>(w);
  }
  return off == frame.size();
}

void Meca500Arm::pump() noexcept {
  char buf[4096];
  for (int k = 0; k < 64; ++k) {  // bounded: 256 KB per call at most
    const long r = tx_->recv(buf, sizeof buf);
    if (r <= 0) {
      if (r < 0 && tx_->is_open()) tx_->close();
      return;
    }
    rx_.feed(buf, static_cast<std::size_t>(r), tx_->now_ns());
  }
}

template <class Pred>
bool Meca500Arm::wait_for(Pred pred, double timeout_s, const char* what) {
  const std::int64_t end = tx_->now_ns() + static_cast<std::int64_t>(timeout_s * 1e9);
  while (true) {
    pump();
    if (pred()) return true;
    if (!tx_->is_open()) return fail(std::string("connection lost while waiting for ") + what);
    if (tx_->now_ns() >= end) return fail(std::string("no ") + what + " within " + std::to_string(timeout_s) + " s");
    tx_->wait(1'000'000);
  }
}

bool Meca500Arm::on_configure() {
  rx_ = pcnl::meca500::ClientState();
  read_cycles_ = 0;
  out_len_ = 0;
  std::string why;
  if (!tx_->open(why)) return fail(why);
  if (!wait_for([&] { return rx_.greeting_code() != 0; }, opt_.connect_timeout, "greeting")) return false;
  if (rx_.greeting_code() == 3001) {
    tx_->close();
    return fail("another client is connected to the robot ([3001]); disconnect it (web interface, other program)");
  }
  if (!rx_.greeted()) return fail("the robot refused the connection with [" + std::to_string(rx_.greeting_code()) + "]");
  const auto n2083 = rx_.seen(2083), n2082 = rx_.seen(2082);
  if (!send(std::string(1, '\0')) || !send(z("GetRobotSerial")) || !send(z("GetFwVersionFull"))) {
    return fail("connection lost while sending the connect queries");
  }
  if (!wait_for([&] { return rx_.seen(2083) > n2083 && rx_.seen(2082) > n2082; }, opt_.connect_timeout,
                "serial and firmware version")) {
    return false;
  }
  const auto n2007 = rx_.seen(2007);
  if (!send(z("SetRealTimeMonitoring(2210)")) || !send(z("SetCtrlPortMonitoring(1)"))) return fail("connection lost");
  if (!wait_for([&] { return rx_.seen(2096) > 0 && rx_.seen(2007) > n2007; }, opt_.connect_timeout,
                "monitoring on the control port")) {
    return false;
  }
  return wait_for([&] { return rx_.cycles() > 0; }, opt_.connect_timeout, "a first monitoring cycle");
}

bool Meca500Arm::on_activate() {
  if (rx_.flags().error) return fail("the robot is in error: reset it (reset_fault) first");
  const int err0 = rx_.last_error();
  if (!rx_.flags().activated) {
    if (!send(z("ActivateRobot"))) return fail("connection lost");
    if (!wait_for([&] { return rx_.flags().activated || rx_.last_error() != err0; }, opt_.activate_timeout, "activation"))
      return false;
    if (!rx_.flags().activated) return fail("activation failed ([" + std::to_string(rx_.last_error()) + "])");
  }
  if (!rx_.flags().homed) {
    if (!send(z("Home"))) return fail("connection lost");
    if (!wait_for([&] { return rx_.flags().homed || rx_.last_error() != err0; }, opt_.home_timeout, "homing")) return false;
    if (!rx_.flags().homed) return fail("homing failed ([" + std::to_string(rx_.last_error()) + "])");
  }
  if (rx_.flags().paused) {
    // After a dropped connection the old queue may survive (uncertain): clear it, then resume.
    if (!send(z("ClearMotion")) || !send(z("ResumeMotion"))) return fail("connection lost");
    if (!wait_for([&] { return !rx_.flags().paused; }, opt_.connect_timeout, "resume")) return false;
  }
  queued_checkpoint_ = 0;
  char b[64];
  std::snprintf(b, sizeof b, "SetVelTimeout(%.6f)", opt_.vel_timeout);
  if (!send(z(b))) return fail("connection lost");
  stop_sent_ = false;
  return true;
}

bool Meca500Arm::on_deactivate() {
  send(z("MoveJointsVel(0,0,0,0,0,0)"));
  if (!send(z("DeactivateRobot"))) return fail("connection lost");
  return wait_for([&] { return !rx_.flags().activated; }, opt_.activate_timeout, "deactivation");
}

void Meca500Arm::on_cleanup() { tx_->close(); }

WriteStatus Meca500Arm::pause_motion() noexcept {
  return tx_->is_open() ? queue_frame("PauseMotion", sizeof "PauseMotion") : WriteStatus::disconnected;
}

WriteStatus Meca500Arm::resume_motion() noexcept {
  return tx_->is_open() ? queue_frame("ResumeMotion", sizeof "ResumeMotion") : WriteStatus::disconnected;
}

HalStatus Meca500Arm::reset_fault() {
  if (!tx_->is_open()) return why_ = "not connected", HalStatus::failed;
  if (rx_.flags().error) {
    if (!send(z("ResetError"))) return why_ = "connection lost", HalStatus::failed;
    if (!wait_for([&] { return !rx_.flags().error; }, opt_.connect_timeout, "error reset")) return HalStatus::failed;
  }
  if (rx_.flags().paused) {
    if (!send(z("ResumeMotion"))) return why_ = "connection lost", HalStatus::failed;
    if (!wait_for([&] { return !rx_.flags().paused; }, opt_.connect_timeout, "resume")) return HalStatus::failed;
  }
  return HalStatus::ok;
}

ReadStatus Meca500Arm::read(ArmSample& out) noexcept {
  if (lifecycle() == Lifecycle::unconfigured) return ReadStatus::disconnected;
  pump();
  if (!tx_->is_open()) {
    // A lost link is a fault of the device: cleanup, configure and activate reconnect.
    if (lifecycle() != Lifecycle::error) enter_error();
    why_ = "the connection to the robot was lost";
    return ReadStatus::disconnected;
  }
  const std::int64_t now = tx_->now_ns();
  if (rx_.cycles() == 0 || now - rx_.cycle_stamp_ns() > static_cast<std::int64_t>(opt_.monitoring_timeout * 1e9)) {
    why_ = "no monitoring cycle from the robot within the monitoring timeout";  // same text again: no allocation
    return ReadStatus::disconnected;                                            // the stream stopped: the device is down
  }
  const bool fresh = rx_.cycles() != read_cycles_;
  kin::Joints q;
  for (int i = 0; i < 6; ++i) q[i] = rx_.joints()[i] * kDeg;
  if (fresh && read_cycles_ > 0 && rx_.robot_time_us() > last_robot_us_) {
    out.measured_jv = (q - last_q_) / (static_cast<double>(rx_.robot_time_us() - last_robot_us_) * 1e-6);
  } else if (fresh) {
    out.measured_jv.setZero();
  }
  if (fresh) {
    last_q_ = q;
    last_robot_us_ = rx_.robot_time_us();
    read_cycles_ = rx_.cycles();
  }
  out.measured_js = q;
  out.stamp_ns = rx_.cycle_stamp_ns();
  out.activated = rx_.flags().activated;
  out.homed = rx_.flags().homed;
  out.in_error = rx_.flags().error;
  out.paused = rx_.flags().paused;
  out.checkpoint = static_cast<std::uint32_t>(rx_.last_checkpoint());
  if (rx_.flags().error) return ReadStatus::error;
  return fresh ? ReadStatus::ok : ReadStatus::no_new_sample;
}

WriteStatus Meca500Arm::write(const ArmCommand& cmd) noexcept {
  if (lifecycle() != Lifecycle::active) return WriteStatus::dropped;
  if (!tx_->is_open()) return WriteStatus::disconnected;
  const std::int64_t now = tx_->now_ns();
  // Finish a frame the socket only half took before starting another.
  if (out_len_ > 0) {
    const long s = tx_->send(out_.data(), out_len_);
    if (s < 0) return WriteStatus::disconnected;
    std::memmove(out_.data(), out_.data() + s, out_len_ - static_cast<std::size_t>(s));
    out_len_ -= static_cast<std::size_t>(s);
    if (out_len_ > 0) return WriteStatus::dropped;
  }
  if (cmd.mode == ArmMode::stop) {
    if (stop_sent_) return WriteStatus::ok;
    stop_sent_ = true;
    return queue_frame("ClearMotion", sizeof "ClearMotion");
  }
  stop_sent_ = false;
  if (cmd.mode == ArmMode::move_jp) {
    if (cmd.checkpoint == queued_checkpoint_) return WriteStatus::ok;            // already queued
    if (cmd.checkpoint < 1 || cmd.checkpoint > 8000) return WriteStatus::error;  // user ids 1–8000
    const int n = std::snprintf(cmd_.data(), cmd_.size(), "MoveJoints(%.6f,%.6f,%.6f,%.6f,%.6f,%.6f)%cSetCheckpoint(%u)",
                                cmd.goal[0] / kDeg, cmd.goal[1] / kDeg, cmd.goal[2] / kDeg, cmd.goal[3] / kDeg,
                                cmd.goal[4] / kDeg, cmd.goal[5] / kDeg, '\0', cmd.checkpoint);
    queued_checkpoint_ = cmd.checkpoint;
    return queue_frame(cmd_.data(), static_cast<std::size_t>(n) + 1);
  }
  if (now - last_send_ns_ < static_cast<std::int64_t>(opt_.stream_period * 1e9)) return WriteStatus::ok;
  double w[6] = {0, 0, 0, 0, 0, 0};
  if (cmd.mode == ArmMode::servo_jp) {
    for (int i = 0; i < 6; ++i) {
      const double err = (cmd.servo_jp[i] - last_q_[i]) / kDeg;  // [deg]
      w[i] = std::clamp(opt_.gain * err, -opt_.max_speed[i], opt_.max_speed[i]);
      if (!std::isfinite(w[i])) w[i] = 0;
    }
  }
  const int n =
      std::snprintf(cmd_.data(), cmd_.size(), "MoveJointsVel(%.6f,%.6f,%.6f,%.6f,%.6f,%.6f)", w[0], w[1], w[2], w[3], w[4], w[5]);
  last_send_ns_ = now;
  return queue_frame(cmd_.data(), static_cast<std::size_t>(n) + 1);  // with the NUL
}

WriteStatus Meca500Arm::queue_frame(const char* f, std::size_t len) noexcept {
  const long s = tx_->send(f, len);
  if (s < 0) return WriteStatus::disconnected;
  const std::size_t rest = len - static_cast<std::size_t>(s);
  if (rest > 0) {  // keep the remainder so that the stream stays framed
    std::memcpy(out_.data(), f + s, std::min(rest, out_.size()));
    out_len_ = std::min(rest, out_.size());
  }
  return WriteStatus::ok;
}

}  // namespace pcnl::hal::meca500
