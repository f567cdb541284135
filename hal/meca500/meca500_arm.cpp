#include "hal/meca500/meca500_arm.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace pcnl::hal::meca500 {

namespace {
constexpr double kDeg = M_PI / 180.0;
}  // namespace

Meca500Arm::Meca500Arm(std::unique_ptr<Transport> transport, Meca500Options opt) : tx_(std::move(transport)), opt_(opt) {
  why_.reserve(256);  // read() sets its texts without allocating
}

bool Meca500Arm::send(const char* frame) noexcept {
  const std::size_t n = std::strlen(frame) + 1;
  std::size_t off = 0;
  for (int tries = 0; off < n && tries < 1000; ++tries) {
    const long w = tx_->send(frame + off, n - off);
    if (w < 0) return false;
    off += static_cast<std::size_t>(w);
  }
  return off == n;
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

bool Meca500Arm::on_deactivate() {
  send("MoveJointsVel(0,0,0,0,0,0)");
  if (!send("DeactivateRobot")) return fail("connection lost");
  return wait_for([&] { return !rx_.flags().activated; }, opt_.activate_timeout, "deactivation");
}

void Meca500Arm::on_cleanup() {
  tx_->close();
  recovery_ = Recovery::idle;  // cancels a reconnect or an activation in progress
  link_lost_ = false;
}

WriteStatus Meca500Arm::pause_motion() noexcept {
  return tx_->is_open() ? queue_frame("PauseMotion", sizeof "PauseMotion") : WriteStatus::disconnected;
}

WriteStatus Meca500Arm::resume_motion() noexcept {
  return tx_->is_open() ? queue_frame("ResumeMotion", sizeof "ResumeMotion") : WriteStatus::disconnected;
}

HalStatus Meca500Arm::reset_fault() {
  if (!tx_->is_open()) return why_ = "not connected", HalStatus::failed;
  if (rx_.flags().error) {
    if (!send("ResetError")) return why_ = "connection lost", HalStatus::failed;
    if (!wait_for([&] { return !rx_.flags().error; }, opt_.connect_timeout, "error reset")) return HalStatus::failed;
  }
  if (rx_.flags().paused) {
    if (!send("ResumeMotion")) return why_ = "connection lost", HalStatus::failed;
    if (!wait_for([&] { return !rx_.flags().paused; }, opt_.connect_timeout, "resume")) return HalStatus::failed;
  }
  return HalStatus::ok;
}

ReadStatus Meca500Arm::read(ArmSample& out) noexcept {
  if (lifecycle() == Lifecycle::unconfigured || link_lost_) return ReadStatus::disconnected;  // maintain() owns the link
  pump();
  if (!tx_->is_open()) {
    // A lost link is a fault of the device: maintain() reconnects (or cleanup, configure).
    if (lifecycle() == Lifecycle::inactive || lifecycle() == Lifecycle::active) link_lost();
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
  if (stop_sent_) {
    // Our ClearMotion paused the robot: undo it first. A robot in error stays as it is (its
    // ResumeMotion would be refused with [1011]): that takes request_fault_reset.
    stop_sent_ = false;
    if (!rx_.flags().error) {
      const WriteStatus r = queue_frame("ResumeMotion", sizeof "ResumeMotion");
      if (r != WriteStatus::ok) return r;
    }
  }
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
  if (out_len_ > 0) {  // behind the unsent rest, so that the stream stays in order and framed
    if (out_len_ + len > out_.size()) return WriteStatus::dropped;
    std::memcpy(out_.data() + out_len_, f, len);
    out_len_ += len;
    return WriteStatus::ok;
  }
  const long s = tx_->send(f, len);
  if (s < 0) return WriteStatus::disconnected;
  const std::size_t rest = len - static_cast<std::size_t>(s);
  if (rest > 0) {  // keep the remainder so that the stream stays framed
    std::memcpy(out_.data(), f + s, std::min(rest, out_.size()));
    out_len_ = std::min(rest, out_.size());
  }
  return WriteStatus::ok;
}

void Meca500Arm::request_fault_reset() noexcept {
  if (lifecycle() == Lifecycle::unconfigured || link_lost_ || !tx_->is_open()) return;
  const bool error = rx_.flags().error;
  if (error) queue_frame("ResetError", sizeof "ResetError");
  if (error || rx_.flags().paused) queue_frame("ResumeMotion", sizeof "ResumeMotion");  // pm stays 1 after ResetError
}

void Meca500Arm::panic_stop() noexcept {
  static constexpr char kPanic[] = "MoveJointsVel(0,0,0,0,0,0)\0PauseMotion";  // sizeof: both NULs
  if (out_len_ > 0) tx_->panic_send("", 1);                                    // ends a half-sent frame, so that ours parse
  tx_->panic_send(kPanic, sizeof kPanic);
}

}  // namespace pcnl::hal::meca500
