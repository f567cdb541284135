// The telemetry log on disk: the tick hands one TickRecord per tick to record() and its events
// (a trip, a state change: src/telemetry/event.hpp) to event() — lock-free rings, never
// blocking, never allocating; a full ring drops and counts, and the writer then writes a `lost`
// event saying how many. Threads other than the tick's (the bring-up, the console) post() their
// events through a third ring behind a mutex. A writer thread drains the rings into an
// append-only file, hands each event to the listener (pcnld's journal on stderr), and flushes
// (fflush + fdatasync) whenever the tick asks — on every phase change and fault — and at least
// every `flush_interval`. A controller killed mid-run leaves a log that reads cleanly up to the
// last flush; a torn last record is detected by the reader.
#pragma once

#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "hal/spsc_ring.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::hal {

class TelemetryLog {
 public:
  static constexpr std::size_t kRingSlots = 8192;  ///< 8 s at 1 kHz
  static constexpr std::size_t kEventSlots = 256;  ///< events between two drains (1 ms apart)
  /// Called on the writer thread with every event once it is written (before the flush).
  using Listener = std::function<void(const telemetry::EventRecord&)>;

  TelemetryLog();
  ~TelemetryLog();
  TelemetryLog(const TelemetryLog&) = delete;
  TelemetryLog& operator=(const TelemetryLog&) = delete;

  /// Creates (truncates) `file`, writes the header and starts the writer thread. False with
  /// `error` set when the file cannot be created.
  bool open(const std::string& file, std::int64_t start_ns, std::string& error, double flush_interval_s = 0.5);
  /// Before open(): who hears of each event (none by default).
  void set_listener(Listener l) { listener_ = std::move(l); }
  /// Drains the ring, flushes, joins the writer, closes the file.
  void close();

  // ---- the tick's side: wait-free, no allocation
  bool record(const telemetry::TickRecord& r) noexcept { return ring_->push(r); }
  /// The tick thread's events (one producer: the thread that calls record()).
  bool event(const telemetry::EventRecord& e) noexcept { return events_->push(e); }
  void request_flush() noexcept { flush_requests_.fetch_add(1, std::memory_order_release); }
  /// The fatal path's last record (async-signal-safe, any thread): the writer thread writes
  /// everything the ring still holds, then `r`, and flushes to the disk; if it has not done so
  /// within `budget_ns` (or the caller is the writer thread), `r` is written directly with
  /// write() and fdatasync(). Returns true when the record reached the file.
  bool fatal_record(const telemetry::TickRecord& r, std::int64_t budget_ns) noexcept;

  // ---- any other thread: takes a mutex, never waits for the disk
  bool post(const telemetry::EventRecord& e);

  std::uint64_t dropped() const noexcept { return ring_->dropped(); }
  std::uint64_t events_dropped() const noexcept { return events_->dropped() + posted_->dropped(); }
  std::uint64_t events_written() const noexcept { return events_written_.load(std::memory_order_acquire); }
  std::uint64_t written() const noexcept { return written_.load(std::memory_order_acquire); }
  /// Records known to be on disk (written before the last completed flush).
  std::uint64_t flushed() const noexcept { return flushed_.load(std::memory_order_acquire); }
  bool is_open() const { return file_ != nullptr; }

 private:
  void run();
  void drain();
  void drain_events();
  void write_event(const telemetry::EventRecord& e);
  void flush();

  std::unique_ptr<SpscRing<telemetry::TickRecord, kRingSlots>> ring_;
  using EventRing = SpscRing<telemetry::EventRecord, kEventSlots>;
  std::unique_ptr<EventRing> events_, posted_;
  std::mutex post_mutex_;  ///< post()'s producers, one at a time
  Listener listener_;
  std::uint64_t lost_reported_ = 0;
  std::int64_t last_event_ns_ = 0;  ///< the time a `lost` event carries
  std::atomic<std::uint64_t> events_written_{0};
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
