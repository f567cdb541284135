// The simulated Meca500: the same robot model as the meca500-sim emulator, in-process, behind
// the same byte pipe, on a virtual clock the test (or the simulated box) advances — so the arm
// backend above it runs exactly its real code, faster than real time. Faults: drop the link
// (it stays down, every open fails, until restore()), enter an error, stick a joint, freeze
// monitoring, refuse the connection (another client). The fatal path's bytes are only recorded
// (panic_bytes()): feeding the robot model allocates, which a signal handler must not.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "hal/meca500/transport.hpp"
#include "src/meca500/codec.hpp"
#include "src/meca500/robot_model.hpp"

namespace pcnl::hal::meca500 {

class SimTransport final : public Transport {
 public:
  explicit SimTransport(pcnl::meca500::RobotConfig cfg = {}, std::int64_t start_ns = 1'000'000'000);

  bool open(std::string& why) override;
  /// Instantaneous: open, or failed while the link is down.
  OpenStatus begin_open(std::string& why) override { return open(why) ? OpenStatus::open : OpenStatus::failed; }
  OpenStatus poll_open(std::string& why) override;
  void close() noexcept override;
  bool is_open() const noexcept override { return open_; }
  long send(const char* p, std::size_t n) noexcept override;
  long recv(char* p, std::size_t n) noexcept override;
  /// Records the bytes (appended, up to 256) for panic_bytes(); the robot model never sees them.
  void panic_send(const char* p, std::size_t n) noexcept override;
  std::int64_t now_ns() const noexcept override { return now_ns_; }
  void wait(std::int64_t ns) override { advance(ns); }
  const char* peer() const noexcept override { return "the simulated robot"; }

  /// Moves the virtual clock (and the robot) forward.
  void advance(std::int64_t ns) noexcept;
  pcnl::meca500::RobotModel& robot() { return robot_; }
  /// What panic_send() was given (the fatal path's last bytes).
  std::string_view panic_bytes() const { return {panic_.data(), panic_len_}; }

  // faults
  void drop() noexcept;                       ///< the link breaks and stays down (recv/send −1, open fails)
  void restore() noexcept { down_ = false; }  ///< the link can be opened again (the robot kept its state)
  bool down() const noexcept { return down_; }
  void inject_error() { robot_.inject_error(now_ns_ / 1000, out_); }  ///< a motion error ([3005])
  void refuse_next_connect() { busy_ = true; }                        ///< as if another client held the robot

 private:
  pcnl::meca500::RobotModel robot_;
  pcnl::meca500::FrameSplitter in_{true};
  std::string out_;
  std::size_t out_pos_ = 0;
  std::int64_t now_ns_;
  bool open_ = false, broken_ = false, busy_ = false, down_ = false;
  std::array<char, 256> panic_{};
  std::size_t panic_len_ = 0;
};

}  // namespace pcnl::hal::meca500
