// libFuzzer target for the demonstration CSV reader (src/field/demonstration.hpp): any text is
// either read, with one finite point per strictly increasing time, or refused with a
// config::ConfigError naming the file; a demonstration that is read and is short enough to
// resample is resampled (the field builder's next step) into points no further apart than 1.5
// spacings that end exactly on the goal. The resampling is skipped for a path of more than 10^4
// spacings (20 m; time per input): bounding it before allocating is the reader's job (issue 17 point 2), not the fuzz
// target's. `make test` replays test/fuzz/regressions/demonstration_csv/.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "src/config/config_error.hpp"
#include "src/field/demonstration.hpp"

namespace {

using namespace pcnl::field;

constexpr double kSpacing = 0.002;  // [m], the shipped field.toml's order of magnitude

void check_read(const Demonstration& d) {
  if (d.t.size() != d.points.size()) std::abort();
  for (std::size_t i = 0; i < d.t.size(); ++i) {
    if (!std::isfinite(d.t[i]) || !d.points[i].allFinite()) std::abort();
    if (i > 0 && !(d.t[i] > d.t[i - 1])) std::abort();
  }
}

void check_resampled(const Demonstration& d) {
  const double length = arc_length(d.points);
  if (!(length > 0) || length / kSpacing > 1e4) return;
  const Demonstration r = resample(d, kSpacing);
  if (r.points.empty() || r.points.back() != d.points.back()) std::abort();
  for (std::size_t i = 1; i < r.points.size(); ++i) {
    if ((r.points[i] - r.points[i - 1]).norm() > 1.5 * kSpacing * (1 + 1e-6)) std::abort();
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  Demonstration d;
  try {
    d = parse_demonstration(text, "fuzz.csv");
  } catch (const pcnl::config::ConfigError& e) {
    if (std::string(e.what()).rfind("fuzz.csv", 0) != 0) std::abort();
    return 0;
  }
  check_read(d);
  check_resampled(d);
  return 0;
}
