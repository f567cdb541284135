// The telemetry log on disk: the tick hands one TickRecord per tick to record() (a lock-free
// ring, never blocking, never allocating); a writer thread drains the ring into an append-only
// file and flushes it (fflush + fdatasync) whenever the tick asks — on every phase change and
// fault — and at least every `flush_interval`. A controller killed mid-run leaves a log that
// reads cleanly up to the last flush; a torn last record is detected by the reader.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <thread>

#include "hal/spsc_ring.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::hal {

class TelemetryLog {
 public:
  static constexpr std::size_t kRingSlots = 8192;  ///< 8 s at 1 kHz

  TelemetryLog();
  ~TelemetryLog();
  TelemetryLog(const TelemetryLog&) = delete;
  TelemetryLog& operator=(const TelemetryLog&) = delete;

  /// Creates (truncates) `file`, writes the header and starts the writer thread. False with
  /// `error` set when the file cannot be created.
  bool open(const std::string& file, std::int64_t start_ns, std::string& error, double flush_interval_s = 0.5);
  /// Drains the ring, flushes, joins the writer, closes the file.
  void close();

  // ---- the tick's side: wait-free, no allocation
  bool record(const telemetry::TickRecord& r) noexcept { return ring_->push(r); }
  void request_flush() noexcept { flush_requests_.fetch_add(1, std::memory_order_release); }
  /// The fatal path's last record (async-signal-safe, any thread): the writer thread writes
  /// everything the ring still holds, then `r`, and flushes to the disk; if it has not done so
  /// within `budget_ns` (or the caller is the writer thread), `r` is written directly with
  /// write() and fdatasync(). Returns true when the record reached the file.
  bool fatal_record(const telemetry::TickRecord& r, std::int64_t budget_ns) noexcept;

  std::uint64_t dropped() const noexcept { return ring_->dropped(); }
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_acquire); }
  /// Records known to be on disk (written before the last completed flush).
  std::uint64_t flushed() const noexcept { return flushed_.load(std::memory_order_acquire); }
  bool is_open() const { return file_ != nullptr; }

 private:
  void run();
  void drain();
  void flush();

  std::unique_ptr<SpscRing<telemetry::TickRecord, kRingSlots>> ring_;
  std::FILE* file_ = nullptr;
  std::thread writer_;
  std::atomic<bool> stop_{false};
  // The fatal path's hand-over: the record, then pending (release); the writer answers done.
  telemetry::TickRecord fatal_{};
  std::atomic<bool> fatal_pending_{false}, fatal_done_{false};
  std::atomic<long> writer_tid_{0};
  int fd_ = -1;
  std::atomic<std::uint64_t> flush_requests_{0}, written_{0}, flushed_{0};
  std::uint32_t sequence_ = 0;
  double flush_interval_ = 0.5;
};

}  // namespace pcnl::hal
