// libFuzzer target for the tool calibration file (src/reg/calibration_file.hpp
// parse_calibration): any text loads or is refused with a ConfigError naming the file
// (test/fuzz/config_target.hpp); a file that loads writes back to a text that loads to the same
// hash. Seeds: real files under regressions/calibration_file/.
#include <cstdlib>

#include "src/reg/calibration_file.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(data, size, [](const std::string& text, const std::string& name) {
    const pcnl::reg::CalibrationRecord r = pcnl::reg::parse_calibration(text, name);
    if (pcnl::reg::parse_calibration(pcnl::reg::calibration_text(r), name).hash != r.hash) std::abort();
  });
}
