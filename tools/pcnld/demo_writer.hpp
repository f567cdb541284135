// pcnld's demonstrations: the tool-tip samples the tick records between `record start` and
// `record stop`, one CSV file per recording (demo-001.csv, …) in the field's demonstration
// format, written off the loop by the console's service thread.
#pragma once

#include <cstdint>
#include <cstdio>
#include <string>

#include "fsm/controller.hpp"

namespace pcnl::pcnld {

class DemoWriter {
 public:
  DemoWriter(fsm::Controller& c, std::string dir) : c_(c), dir_(std::move(dir)) {}
  ~DemoWriter() { close(); }
  DemoWriter(const DemoWriter&) = delete;
  DemoWriter& operator=(const DemoWriter&) = delete;
  /// Writes what the tick recorded since the last call; closes the file at `record stop`.
  /// One consumer at a time. Throws std::runtime_error when the file cannot be written.
  void drain();
  void close();

 private:
  void open_next();

  fsm::Controller& c_;
  std::string dir_, file_;
  std::FILE* out_ = nullptr;
  std::uint32_t epoch_ = 0;
  int n_ = 0;
  std::size_t samples_ = 0;
  std::int64_t first_t_ = -1, last_t_ = -1;
};

}  // namespace pcnl::pcnld
