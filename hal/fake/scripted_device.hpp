// A scripted fake backend, for the unit tests of the code above the HAL (the procedure machine,
// the interlocks, the controller): the test sets the sample every read() returns, or queues a
// script of (status, sample) pairs consumed one per read; it makes lifecycle calls fail on
// demand; and it keeps a log of every command written. Fixed-size storage only, so callers can
// prove that their tick does not allocate.
#pragma once

#include <array>

#include "hal/device.hpp"

namespace pcnl::hal::fake {

enum class LifecycleOp : std::uint8_t { configure, activate, deactivate };

template <class Interface, class Sample, class Command>
class ScriptedDevice : public Interface {
 public:
  static constexpr int kScriptCapacity = 64;
  static constexpr int kLogCapacity = 256;

  // --- what read() returns
  void set_sample(const Sample& s) { sample_ = s; }
  Sample& sample() { return sample_; }
  /// Status of reads when the script is empty (ok by default).
  void set_read_status(ReadStatus st) { read_status_ = st; }
  /// Queues one scripted read; returns false (and queues nothing) when the script is full.
  bool push(ReadStatus st, const Sample& s) {
    if (script_count_ == kScriptCapacity) return false;
    script_[(script_head_ + script_count_) % kScriptCapacity] = {st, s};
    ++script_count_;
    return true;
  }
  int scripted_reads_left() const { return script_count_; }

  // --- lifecycle faults
  /// The next call of `op` fails with `why` (then the device is in `error`).
  void fail_next(LifecycleOp op, const char* why) {
    fail_[static_cast<int>(op)] = true;
    why_ = why;
  }
  /// A fault seen in operation: the device moves to `error` and reads report `error`.
  void inject_error(const char* why) {
    why_ = why;
    this->enter_error();
  }

  // --- what write() saw
  void set_write_status(WriteStatus st) { write_status_ = st; }
  int writes() const { return writes_; }
  /// The k-th most recent command (0 = last); k must be < min(writes(), kLogCapacity).
  const Command& command(int k = 0) const { return log_[(writes_ - 1 - k) % kLogCapacity]; }
  void clear_log() { writes_ = 0; }

  // --- the interface
  const char* last_error() const noexcept override { return why_; }

  ReadStatus read(Sample& out) noexcept override {
    if (this->lifecycle() == Lifecycle::error) return ReadStatus::error;
    if (this->lifecycle() != Lifecycle::active) return ReadStatus::disconnected;
    if (script_count_ > 0) {
      const Step& s = script_[script_head_];
      script_head_ = (script_head_ + 1) % kScriptCapacity;
      --script_count_;
      sample_ = s.sample;
      if (s.status == ReadStatus::ok || s.status == ReadStatus::no_new_sample) out = sample_;
      return s.status;
    }
    if (read_status_ == ReadStatus::ok || read_status_ == ReadStatus::no_new_sample) out = sample_;
    return read_status_;
  }

  WriteStatus write(const Command& cmd) noexcept override {
    if (this->lifecycle() != Lifecycle::active) return WriteStatus::dropped;
    if (write_status_ != WriteStatus::ok) return write_status_;
    log_[writes_ % kLogCapacity] = cmd;
    ++writes_;
    on_written(cmd);
    return WriteStatus::ok;
  }

 protected:
  virtual void on_written(const Command&) noexcept {}

  bool on_configure() override { return !take_failure(LifecycleOp::configure); }
  bool on_activate() override { return !take_failure(LifecycleOp::activate); }
  bool on_deactivate() override { return !take_failure(LifecycleOp::deactivate); }
  void on_cleanup() override {}

 private:
  bool take_failure(LifecycleOp op) {
    const bool f = fail_[static_cast<int>(op)];
    fail_[static_cast<int>(op)] = false;
    if (!f) why_ = "";
    return f;
  }

  struct Step {
    ReadStatus status = ReadStatus::ok;
    Sample sample{};
  };
  Sample sample_{};
  ReadStatus read_status_ = ReadStatus::ok;
  WriteStatus write_status_ = WriteStatus::ok;
  std::array<Step, kScriptCapacity> script_{};
  int script_head_ = 0, script_count_ = 0;
  std::array<Command, kLogCapacity> log_{};
  int writes_ = 0;
  std::array<bool, 3> fail_{};
  const char* why_ = "";
};

}  // namespace pcnl::hal::fake
