#include "hal/telemetry/log_writer.hpp"

#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace pcnl::hal {

TelemetryLog::TelemetryLog()
    : ring_(std::make_unique<SpscRing<telemetry::TickRecord, kRingSlots>>()),
      events_(std::make_unique<EventRing>()),
      posted_(std::make_unique<EventRing>()) {}

TelemetryLog::~TelemetryLog() { close(); }

bool TelemetryLog::open(const std::string& file, std::int64_t start_ns, std::string& error, double flush_interval_s) {
  close();
  file_ = std::fopen(file.c_str(), "wb");
  if (!file_) {
    error = file + ": cannot create the log (" + std::strerror(errno) + ")";
    return false;
  }
  std::uint8_t header[telemetry::kHeaderBytes];
  telemetry::encode_header(start_ns, header);
  std::fwrite(header, 1, sizeof header, file_);
  std::fflush(file_);
  fd_ = fileno(file_);
  fatal_pending_ = false, fatal_done_ = false;
  sequence_ = 0;
  written_ = flushed_ = 0;
  events_written_ = 0;
  flush_interval_ = flush_interval_s;
  stop_ = false;
  writer_ = std::thread([this] { run(); });
  return true;
}

bool TelemetryLog::post(const telemetry::EventRecord& e) {
  const std::lock_guard<std::mutex> lock(post_mutex_);
  return posted_->push(e);
}

void TelemetryLog::write_event(const telemetry::EventRecord& e) {
  std::uint8_t buf[telemetry::kEventBytes];
  telemetry::encode(e, sequence_++, buf);
  std::fwrite(buf, 1, sizeof buf, file_);
  events_written_.fetch_add(1, std::memory_order_release);
  last_event_ns_ = e.t_ns;
  if (listener_) listener_(e);
}

void TelemetryLog::drain_events() {
  telemetry::EventRecord e;
  while (posted_->pop(e)) write_event(e);
  while (events_->pop(e)) write_event(e);
  const std::uint64_t lost = events_dropped();
  if (lost != lost_reported_) {  // the reader learns that events are missing here, and how many
    telemetry::EventRecord l;
    l.t_ns = last_event_ns_;
    l.kind = telemetry::EventKind::lost;
    l.value = static_cast<double>(lost - lost_reported_);
    l.say("%llu events lost: the event ring was full", static_cast<unsigned long long>(lost - lost_reported_));
    lost_reported_ = lost;
    write_event(l);
  }
}

void TelemetryLog::drain() {
  telemetry::TickRecord r;
  std::uint8_t buf[telemetry::kRecordBytes];
  while (ring_->pop(r)) {
    telemetry::encode(r, sequence_++, buf);
    std::fwrite(buf, 1, sizeof buf, file_);
    written_.fetch_add(1, std::memory_order_release);
  }
  drain_events();
}

void TelemetryLog::flush() {
  const std::uint64_t w = written_.load(std::memory_order_acquire);
  std::fflush(file_);
  fdatasync(fileno(file_));
  flushed_.store(w, std::memory_order_release);
}

void TelemetryLog::run() {
  writer_tid_.store(static_cast<long>(syscall(SYS_gettid)), std::memory_order_release);
  std::uint64_t seen = flush_requests_.load(std::memory_order_acquire);
  auto last = std::chrono::steady_clock::now();
  while (!stop_.load(std::memory_order_acquire)) {
    if (fatal_pending_.load(std::memory_order_acquire)) {  // the fatal path: all we hold, its record, to the disk
      drain();
      std::uint8_t buf[telemetry::kRecordBytes];
      telemetry::encode(fatal_, sequence_++, buf);
      std::fwrite(buf, 1, sizeof buf, file_);
      written_.fetch_add(1, std::memory_order_release);
      flush();
      fatal_done_.store(true, std::memory_order_release);
      while (!stop_.load(std::memory_order_acquire)) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      return;
    }
    // The request first, then the drain: every record pushed before the request is flushed.
    const std::uint64_t req = flush_requests_.load(std::memory_order_acquire);
    drain();
    const auto now = std::chrono::steady_clock::now();
    if (req != seen || std::chrono::duration<double>(now - last).count() >= flush_interval_) {
      seen = req;
      last = now;
      flush();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  drain();
  flush();
}

bool TelemetryLog::fatal_record(const telemetry::TickRecord& r, std::int64_t budget_ns) noexcept {
  if (fd_ < 0 || fatal_pending_.load(std::memory_order_acquire)) return false;
  auto now = [] {
    timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return std::int64_t{ts.tv_sec} * 1'000'000'000 + ts.tv_nsec;
  };
  fatal_ = r;
  const bool on_writer = static_cast<long>(syscall(SYS_gettid)) == writer_tid_.load(std::memory_order_acquire);
  if (!on_writer && writer_.joinable()) {
    fatal_pending_.store(true, std::memory_order_release);
    const std::int64_t end = now() + budget_ns;
    while (now() < end) {
      if (fatal_done_.load(std::memory_order_acquire)) return true;
      const timespec pause{0, 100'000};
      nanosleep(&pause, nullptr);
    }
  }
  // The writer is the thread that failed, or it is stuck: the record goes straight to the file,
  // after whatever the writer's stdio buffer held is lost (a reader stops at the torn record).
  std::uint8_t buf[telemetry::kRecordBytes];
  telemetry::encode(r, sequence_, buf);
  const bool ok = ::write(fd_, buf, sizeof buf) == static_cast<ssize_t>(sizeof buf);
  fdatasync(fd_);
  return ok;
}

void TelemetryLog::close() {
  if (!file_) return;
  stop_ = true;
  if (writer_.joinable()) writer_.join();
  std::fclose(file_);
  file_ = nullptr;
  fd_ = -1;
}

}  // namespace pcnl::hal
