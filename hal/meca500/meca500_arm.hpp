// The Meca500 arm backend over its text API (specs/meca500-protocol.md), on any Transport: TCP
// for the real robot (and for the meca500-sim emulator), the in-process model for simulation.
//
//   configure   connect, greeting ([3001]: another client holds the robot → failed), the
//               connect queries, encoder monitoring and monitoring on the control port
//   activate    ActivateRobot, Home, ClearMotion + ResumeMotion if paused, SetVelTimeout
//   deactivate  MoveJointsVel(0…), DeactivateRobot
//   cleanup     close
//   read()      drains the socket; the sample is the newest complete monitoring cycle
//               (encoders [2210]); no cycle for monitoring_timeout → disconnected
//   write()     servo_jp → MoveJointsVel(gain·(q* − q), clamped to the joint speeds) every
//               stream_period; hold → MoveJointsVel(0…); stop → ClearMotion once;
//               move_jp → MoveJoints(goal) + SetCheckpoint(id) once per new id ([3030] → sample);
//               the first command after a stop resumes the robot our ClearMotion paused
//               (ResumeMotion; not while the robot is in error: that is request_fault_reset's)
//   reset_fault ResetError, then ResumeMotion (blocking); request_fault_reset the same, queued
//
// Recovery while the loop runs (meca500_steps.cpp). The connect and activation sequences are
// step tables (send, wait for, timeout) that the blocking configure/activate run to completion
// and maintain() advances one non-blocking look per loop iteration:
//   a lost link moves the device to `error`; maintain() reconnects (connect sequence) with a
//               back-off of reconnect_min doubling to reconnect_max, attempts unlimited, then
//               → inactive; nothing moves (a robot the drop paused stays paused)
//   request_activation (operator) from inactive: ResetError if in error, ActivateRobot and Home
//               only if lost, ClearMotion + ResumeMotion if paused, SetVelTimeout → active
//   panic_stop  MoveJointsVel(0,0,0,0,0,0) and PauseMotion, pre-encoded, one send (signal-safe)
// The old way back (cleanup, configure, activate: blocking) still works.
// Lifecycle calls block with the timeouts below; read(), write() and maintain() never block.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "hal/arm.hpp"
#include "hal/meca500/transport.hpp"
#include "src/meca500/client.hpp"

namespace pcnl::hal::meca500 {

struct Meca500Options {
  double connect_timeout = 10.0;                                   ///< [s] greeting and connect queries
  double activate_timeout = 30.0;                                  ///< [s]
  double home_timeout = 40.0;                                      ///< [s]
  double vel_timeout = 0.05;                                       ///< [s] SetVelTimeout: a lost stream stops the robot
  double stream_period = 0.004;                                    ///< [s] between MoveJointsVel commands
  double gain = 20.0;                                              ///< [1/s] joint velocity = gain × position error
  double monitoring_timeout = 0.25;                                ///< [s] without a monitoring cycle: disconnected
  pcnl::meca500::Joints6 max_speed{150, 150, 180, 300, 300, 500};  ///< [deg/s] R3
  double reconnect_min = 0.1;                                      ///< [s] first back-off after a failed reconnect
  double reconnect_max = 2.0;                                      ///< [s] the back-off doubles up to this
};

class Meca500Arm;
/// One step of a connect or activation sequence (meca500_steps.cpp): skipped unless needed(),
/// start() sends (false: failed, why set), then waits for done(), then check() (false: failed).
struct ArmStep {
  const char* what;  ///< "greeting", "homing": in "no homing within 40 s", "waiting for homing"
  bool (*needed)(const Meca500Arm&);
  bool (*start)(Meca500Arm&);
  bool (*done)(Meca500Arm&);
  bool (*check)(Meca500Arm&);
  double Meca500Options::*timeout;
};

class Meca500Arm final : public Arm {
 public:
  Meca500Arm(std::unique_ptr<Transport> transport, Meca500Options opt = {});

  ReadStatus read(ArmSample& out) noexcept override;
  WriteStatus write(const ArmCommand& cmd) noexcept override;
  HalStatus reset_fault() override;
  /// Queues ResetError (if the robot reports an error) and ResumeMotion; never blocks.
  void request_fault_reset() noexcept override;
  /// Reconnects a lost link, advances a requested activation (see the top). Never blocks.
  void maintain() noexcept override;
  /// From inactive: starts the activation steps that maintain() runs; ok or invalid_state.
  HalStatus request_activation() noexcept override;
  /// "reconnecting to 127.0.0.1:10000: attempt 3, next in 0.8 s", "activating: waiting for
  /// homing", after a reconnect what activation will do; "" otherwise. Valid until the next call.
  const char* recovery_text() const noexcept override;
  /// Sends MoveJointsVel(0,0,0,0,0,0) and PauseMotion (pre-encoded) in one panic_send.
  void panic_stop() noexcept override;
  /// PauseMotion / ResumeMotion (robot-side pause with the queue kept). Never block.
  WriteStatus pause_motion() noexcept;
  WriteStatus resume_motion() noexcept;
  const char* last_error() const noexcept override { return why_.c_str(); }

  Transport& transport() { return *tx_; }
  const pcnl::meca500::ClientState& state() const { return rx_; }

 protected:
  bool on_configure() override;
  bool on_activate() override;
  bool on_deactivate() override;
  void on_cleanup() override;

 private:
  friend struct Steps;  // the step tables (meca500_steps.cpp)
  enum class Recovery : std::uint8_t { idle, backoff, connecting, reconnected, activating };
  enum class Progress : std::uint8_t { pending, done, failed };
  /// Starts a sequence at its first step.
  void begin(const ArmStep* steps, int n) noexcept;
  /// One non-blocking look: pumps, then runs steps as far as they are done.
  Progress advance() noexcept;
  /// begin() and advance() until done or failed, letting time pass with tx_->wait.
  bool run(const ArmStep* steps, int n);
  void link_lost() noexcept;
  void retry_later() noexcept;
  /// Sends a NUL-terminated command with its NUL (retrying a short send a bounded number of times).
  bool send(const char* frame) noexcept;
  void pump() noexcept;  // drain the transport into rx_
  /// Waits until pred() or the timeout, pumping; false with why_ set on timeout or error.
  template <class Pred>
  bool wait_for(Pred pred, double timeout_s, const char* what);
  bool fail(const std::string& why) {
    why_ = why;
    return false;
  }

  std::unique_ptr<Transport> tx_;
  Meca500Options opt_;
  pcnl::meca500::ClientState rx_;
  std::string why_;
  std::uint64_t read_cycles_ = 0;
  kin::Joints last_q_ = kin::Joints::Zero();
  std::int64_t last_robot_us_ = 0, last_send_ns_ = 0;
  bool stop_sent_ = false;
  std::uint32_t queued_checkpoint_ = 0;
  int sync_ = 0;
  WriteStatus queue_frame(const char* f, std::size_t len) noexcept;
  std::array<char, 256> cmd_{};
  std::array<char, 512> out_{};  ///< the unsent rest of a frame
  std::size_t out_len_ = 0;

  // the running sequence and the recovery
  const ArmStep* seq_ = nullptr;
  int seq_n_ = 0, step_ = 0;
  bool step_started_ = false;
  std::int64_t step_deadline_ns_ = 0;
  std::uint32_t base_[3] = {0, 0, 0};  ///< reply counts (or the last error) when a step started
  OpenStatus open_ = OpenStatus::failed;
  Recovery recovery_ = Recovery::idle;
  bool link_lost_ = false;  ///< the error is a dropped link: maintain() reconnects
  int attempt_ = 0;
  double backoff_s_ = 0;
  std::int64_t next_try_ns_ = 0;
  mutable std::array<char, 192> text_{};
};

}  // namespace pcnl::hal::meca500
