#include "hal/telemetry/log_writer.hpp"

#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace pcnl::hal {

TelemetryLog::TelemetryLog() : ring_(std::make_unique<SpscRing<telemetry::TickRecord, kRingSlots>>()) {}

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
  sequence_ = 0;
  written_ = flushed_ = 0;
  flush_interval_ = flush_interval_s;
  stop_ = false;
  writer_ = std::thread([this] { run(); });
  return true;
}

void TelemetryLog::drain() {
  telemetry::TickRecord r;
  std::uint8_t buf[telemetry::kRecordBytes];
  while (ring_->pop(r)) {
    telemetry::encode(r, sequence_++, buf);
    std::fwrite(buf, 1, sizeof buf, file_);
    written_.fetch_add(1, std::memory_order_release);
  }
}

void TelemetryLog::flush() {
  const std::uint64_t w = written_.load(std::memory_order_acquire);
  std::fflush(file_);
  fdatasync(fileno(file_));
  flushed_.store(w, std::memory_order_release);
}

void TelemetryLog::run() {
  std::uint64_t seen = flush_requests_.load(std::memory_order_acquire);
  auto last = std::chrono::steady_clock::now();
  while (!stop_.load(std::memory_order_acquire)) {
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

void TelemetryLog::close() {
  if (!file_) return;
  stop_ = true;
  if (writer_.joinable()) writer_.join();
  std::fclose(file_);
  file_ = nullptr;
}

}  // namespace pcnl::hal
