#include "tools/pcnld/demo_writer.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "src/field/demonstration.hpp"

namespace pcnl::pcnld {

void DemoWriter::drain() {
  const std::uint32_t epoch = c_.recording_epoch();
  fsm::DemoSample s;
  while (c_.demo_ring().pop(s)) {
    if (!out_) open_next();
    if (s.t_ns <= last_t_) continue;  // the format needs strictly increasing time
    if (first_t_ < 0) first_t_ = s.t_ns;
    last_t_ = s.t_ns;
    std::fprintf(out_, "%.6f,%.7f,%.7f,%.7f\n", static_cast<double>(s.t_ns - first_t_) * 1e-9, s.tip.x(), s.tip.y(), s.tip.z());
    ++samples_;
  }
  if (epoch != epoch_) {
    epoch_ = epoch;
    if (epoch % 2 == 0 && out_) close();
  }
}

void DemoWriter::close() {
  if (!out_) return;
  std::fclose(out_);
  out_ = nullptr;
  std::fprintf(stderr, "pcnld: demonstration %s: %zu samples\n", file_.c_str(), samples_);
}

void DemoWriter::open_next() {
  std::filesystem::create_directories(dir_);
  ++n_;
  char name[64];
  std::snprintf(name, sizeof name, "demo-%03d.csv", n_);
  file_ = (std::filesystem::path(dir_) / name).string();
  out_ = std::fopen(file_.c_str(), "w");
  if (!out_) throw std::runtime_error("cannot write the demonstration " + file_ + ": " + std::strerror(errno));
  std::fprintf(out_, "# pcnld demonstration: the tool tip in the robot base frame\n%s\n", field::kDemoHeader);
  samples_ = 0, first_t_ = -1, last_t_ = -1;
}

}  // namespace pcnl::pcnld
