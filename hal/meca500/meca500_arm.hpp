// The Meca500 arm backend over its text API (specs/meca500-protocol.md), on any Transport: TCP
// for the real robot (and for the meca500-sim emulator), the in-process model for simulation.
//
//   configure   connect, greeting ([3001]: another client holds the robot → failed), the
//               connect queries, encoder monitoring and monitoring on the control port
//   activate    ActivateRobot, Home, ResumeMotion if paused, SetVelTimeout
//   deactivate  MoveJointsVel(0…), DeactivateRobot
//   cleanup     close
//   read()      drains the socket; the sample is the newest complete monitoring cycle
//               (encoders [2210]); no cycle for monitoring_timeout → disconnected
//   write()     servo_jp → MoveJointsVel(gain·(q* − q), clamped to the joint speeds) every
//               stream_period; hold → MoveJointsVel(0…); stop → ClearMotion once;
//               move_jp → MoveJoints(goal) + SetCheckpoint(id) once per new id ([3030] → sample)
//   a lost link moves the device to `error`: cleanup, configure, activate reconnect (activate
//   clears a surviving queue and resumes a paused robot)
//   reset_fault ResetError, then ResumeMotion
// Lifecycle calls block with the timeouts below; read() and write() never block.
#pragma once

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
};

class Meca500Arm final : public Arm {
 public:
  Meca500Arm(std::unique_ptr<Transport> transport, Meca500Options opt = {});

  ReadStatus read(ArmSample& out) noexcept override;
  WriteStatus write(const ArmCommand& cmd) noexcept override;
  HalStatus reset_fault() override;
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
  bool send(const std::string& frame) noexcept;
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
};

}  // namespace pcnl::hal::meca500
