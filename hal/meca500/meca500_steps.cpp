// The Meca500 connect and activation sequences as step tables, and the two ways they run: to
// completion in the blocking configure/activate (waiting with the transport's wait()), and one
// non-blocking look per loop iteration in maintain() — the reconnect with its back-off and the
// operator's requested activation. One table per sequence, so both ways send the same commands
// and wait for the same replies with the same timeouts (spec §4 connect, §1.4 and §10 reconnect).
#include <algorithm>
#include <cstdio>
#include <iterator>

#include "hal/meca500/meca500_arm.hpp"

namespace pcnl::hal::meca500 {

struct Steps {
  using A = Meca500Arm;
  static bool fail(A& a, const char* why) { return a.fail(why); }

  // ---- connect (spec §4; fw ≥ 9: monitoring on the control port)
  static bool open_start(A& a) {
    a.rx_ = pcnl::meca500::ClientState();
    a.read_cycles_ = 0;
    a.out_len_ = 0;
    a.open_ = a.tx_->begin_open(a.why_);
    return a.open_ != OpenStatus::failed;
  }
  static bool open_done(A& a) {
    if (a.open_ == OpenStatus::pending) a.open_ = a.tx_->poll_open(a.why_);
    return a.open_ != OpenStatus::pending;
  }
  static bool open_ok(A& a) { return a.open_ == OpenStatus::open; }  // else why_ is the transport's
  static bool nothing(A&) { return true; }
  static bool greeting_done(A& a) { return a.rx_.greeting_code() != 0; }
  static bool greeting_ok(A& a) {
    if (a.rx_.greeting_code() == 3001) {
      a.tx_->close();
      return fail(a, "another client is connected to the robot ([3001]); disconnect it (web interface, other program)");
    }
    if (!a.rx_.greeted()) return a.fail("the robot refused the connection with [" + std::to_string(a.rx_.greeting_code()) + "]");
    return true;
  }
  static bool queries_start(A& a) {
    a.base_[0] = a.rx_.seen(2083), a.base_[1] = a.rx_.seen(2082);
    if (a.send("") && a.send("GetRobotSerial") && a.send("GetFwVersionFull")) return true;
    return fail(a, "connection lost while sending the connect queries");
  }
  static bool queries_done(A& a) { return a.rx_.seen(2083) > a.base_[0] && a.rx_.seen(2082) > a.base_[1]; }
  static bool monitoring_start(A& a) {
    a.base_[0] = a.rx_.seen(2007);
    if (a.send("SetRealTimeMonitoring(2210)") && a.send("SetCtrlPortMonitoring(1)")) return true;
    return fail(a, "connection lost");
  }
  static bool monitoring_done(A& a) { return a.rx_.seen(2096) > 0 && a.rx_.seen(2007) > a.base_[0]; }
  static bool cycle_done(A& a) { return a.rx_.cycles() > 0; }

  // ---- activation (spec §6.1; §1.4 and §10 after a reconnect)
  static bool in_error(const A& a) { return a.rx_.flags().error; }
  static bool not_activated(const A& a) { return !a.rx_.flags().activated; }
  static bool not_homed(const A& a) { return !a.rx_.flags().homed; }
  static bool paused(const A& a) { return a.rx_.flags().paused; }
  /// Sends `cmd`, remembering the newest error so that done() sees a refusal.
  static bool command(A& a, const char* cmd) {
    a.base_[0] = static_cast<std::uint32_t>(a.rx_.last_error());
    return a.send(cmd) || fail(a, "connection lost");
  }
  static bool refused(const A& a) { return static_cast<std::uint32_t>(a.rx_.last_error()) != a.base_[0]; }
  static bool failed_with(A& a, const char* what) {
    return a.fail(std::string(what) + " failed ([" + std::to_string(a.rx_.last_error()) + "])");
  }
  static bool reset_start(A& a) { return command(a, "ResetError"); }
  static bool reset_done(A& a) { return !a.rx_.flags().error || refused(a); }
  static bool reset_ok(A& a) { return !a.rx_.flags().error || failed_with(a, "error reset"); }
  static bool activate_start(A& a) { return command(a, "ActivateRobot"); }
  static bool activate_done(A& a) { return a.rx_.flags().activated || refused(a); }
  static bool activate_ok(A& a) { return a.rx_.flags().activated || failed_with(a, "activation"); }
  static bool home_start(A& a) { return command(a, "Home"); }
  static bool home_done(A& a) { return a.rx_.flags().homed || refused(a); }
  static bool home_ok(A& a) { return a.rx_.flags().homed || failed_with(a, "homing"); }
  static bool resume_start(A& a) {
    // After a dropped connection the old queue may survive (uncertain): clear it, then resume.
    return (a.send("ClearMotion") && a.send("ResumeMotion")) || fail(a, "connection lost");
  }
  static bool resume_done(A& a) { return !a.rx_.flags().paused; }
  static bool vel_timeout_start(A& a) {
    a.queued_checkpoint_ = 0;
    char b[64];
    std::snprintf(b, sizeof b, "SetVelTimeout(%.6f)", a.opt_.vel_timeout);
    if (!a.send(b)) return fail(a, "connection lost");
    a.stop_sent_ = false;
    return true;
  }

  static constexpr ArmStep kConnect[] = {
      {"connection", nullptr, open_start, open_done, open_ok, &Meca500Options::connect_timeout},
      {"greeting", nullptr, nothing, greeting_done, greeting_ok, &Meca500Options::connect_timeout},
      {"serial and firmware version", nullptr, queries_start, queries_done, nullptr, &Meca500Options::connect_timeout},
      {"monitoring on the control port", nullptr, monitoring_start, monitoring_done, nullptr, &Meca500Options::connect_timeout},
      {"a first monitoring cycle", nullptr, nothing, cycle_done, nullptr, &Meca500Options::connect_timeout},
  };
  static constexpr ArmStep kActivate[] = {
      {"error reset", in_error, reset_start, reset_done, reset_ok, &Meca500Options::connect_timeout},
      {"activation", not_activated, activate_start, activate_done, activate_ok, &Meca500Options::activate_timeout},
      {"homing", not_homed, home_start, home_done, home_ok, &Meca500Options::home_timeout},
      {"resume", paused, resume_start, resume_done, nullptr, &Meca500Options::connect_timeout},
      {"the velocity timeout", nullptr, vel_timeout_start, nothing, nullptr, &Meca500Options::connect_timeout},
  };
  static constexpr int kConnectSteps = static_cast<int>(std::size(kConnect));
  static constexpr int kActivateSteps = static_cast<int>(std::size(kActivate));
};

// ---- running a sequence

void Meca500Arm::begin(const ArmStep* steps, int n) noexcept {
  seq_ = steps, seq_n_ = n, step_ = 0;
  step_started_ = false;
}

Meca500Arm::Progress Meca500Arm::advance() noexcept {
  if (tx_->is_open()) pump();
  const std::int64_t now = tx_->now_ns();
  while (step_ < seq_n_) {
    const ArmStep& s = seq_[step_];
    if (!step_started_) {
      if (s.needed && !s.needed(*this)) {
        ++step_;
        continue;
      }
      if (!s.start(*this)) return Progress::failed;
      step_started_ = true;
      step_deadline_ns_ = now + static_cast<std::int64_t>(opt_.*s.timeout * 1e9);
    }
    if (!s.done(*this)) {
      if (!tx_->is_open() && open_ != OpenStatus::pending) {
        return fail(std::string("connection lost while waiting for ") + s.what), Progress::failed;
      }
      if (now < step_deadline_ns_) return Progress::pending;
      return fail(std::string("no ") + s.what + " within " + std::to_string(opt_.*s.timeout) + " s"), Progress::failed;
    }
    step_started_ = false;
    if (s.check && !s.check(*this)) return Progress::failed;
    ++step_;
  }
  return Progress::done;
}

bool Meca500Arm::run(const ArmStep* steps, int n) {
  begin(steps, n);
  for (Progress p = advance();; p = advance()) {
    if (p != Progress::pending) return p == Progress::done;
    tx_->wait(1'000'000);
  }
}

bool Meca500Arm::on_configure() {
  recovery_ = Recovery::idle;
  link_lost_ = false;
  return run(Steps::kConnect, Steps::kConnectSteps);
}

bool Meca500Arm::on_activate() {
  recovery_ = Recovery::idle;  // a blocking activation replaces a requested one
  if (rx_.flags().error) return fail("the robot is in error: reset it (reset_fault) first");
  return run(Steps::kActivate, Steps::kActivateSteps);
}

// ---- recovery while the loop runs

void Meca500Arm::link_lost() noexcept {
  enter_error();
  link_lost_ = true;
  why_ = "the connection to the robot was lost";  // fits the reserved capacity: no allocation
  recovery_ = Recovery::backoff;
  attempt_ = 0;
  backoff_s_ = 0;
  next_try_ns_ = tx_->now_ns();  // the first attempt at once
}

void Meca500Arm::retry_later() noexcept {
  tx_->close();
  recovery_ = Recovery::backoff;
  backoff_s_ = backoff_s_ == 0 ? opt_.reconnect_min : std::min(2 * backoff_s_, opt_.reconnect_max);
  next_try_ns_ = tx_->now_ns() + static_cast<std::int64_t>(backoff_s_ * 1e9);
}

void Meca500Arm::maintain() noexcept {
  switch (recovery_) {
    case Recovery::idle:
    case Recovery::reconnected: {
      const Lifecycle lc = lifecycle();
      if ((lc == Lifecycle::inactive || lc == Lifecycle::active) && !tx_->is_open()) link_lost();
      return;
    }
    case Recovery::backoff:
      if (tx_->now_ns() < next_try_ns_) return;
      ++attempt_;
      recovery_ = Recovery::connecting;
      begin(Steps::kConnect, Steps::kConnectSteps);
      [[fallthrough]];
    case Recovery::connecting: {
      const Progress p = advance();
      if (p == Progress::pending) return;
      if (p == Progress::failed) return retry_later();
      // Back, and nothing moves: a robot the drop paused stays paused until the operator
      // requests the activation (recovery_text() and the sample say so).
      link_lost_ = false;
      recovery_ = Recovery::reconnected;
      recovered(Lifecycle::inactive);
      return;
    }
    case Recovery::activating: {
      const Progress p = advance();
      if (p == Progress::pending) return;
      recovery_ = Recovery::idle;
      if (p == Progress::done) return recovered(Lifecycle::active);
      if (!tx_->is_open()) return link_lost();
      enter_error();  // a refused step (why_ says which): the operator decides
      return;
    }
  }
}

HalStatus Meca500Arm::request_activation() noexcept {
  if (lifecycle() != Lifecycle::inactive) return HalStatus::invalid_state;
  if (recovery_ == Recovery::activating) return HalStatus::ok;  // already on its way
  recovery_ = Recovery::activating;
  begin(Steps::kActivate, Steps::kActivateSteps);
  return HalStatus::ok;
}

const char* Meca500Arm::recovery_text() const noexcept {
  const char* what = step_ < seq_n_ ? seq_[step_].what : "";
  const double next_s = std::max(0.0, static_cast<double>(next_try_ns_ - tx_->now_ns()) * 1e-9);
  const auto& f = rx_.flags();
  switch (recovery_) {
    case Recovery::idle: return "";
    case Recovery::backoff:
      std::snprintf(text_.data(), text_.size(), "reconnecting to %s: attempt %d, next in %.1f s", tx_->peer(), attempt_ + 1,
                    next_s);
      break;
    case Recovery::connecting:
      std::snprintf(text_.data(), text_.size(), "reconnecting to %s: attempt %d, waiting for %s", tx_->peer(), attempt_, what);
      break;
    case Recovery::reconnected:
      if (lifecycle() != Lifecycle::inactive) return "";
      std::snprintf(text_.data(), text_.size(),
                    "reconnected to %s: robot %s, %s, %s%s; nothing moves until activation is requested", tx_->peer(),
                    f.activated ? "activated" : "not activated", f.homed ? "homed" : "not homed",
                    f.paused ? "motion paused" : "not paused", f.error ? ", in error" : "");
      break;
    case Recovery::activating: std::snprintf(text_.data(), text_.size(), "activating: waiting for %s", what); break;
  }
  return text_.data();
}

}  // namespace pcnl::hal::meca500
