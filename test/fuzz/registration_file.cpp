// libFuzzer target for the registration file (src/reg/registration_file.hpp parse_registration):
// any text loads or is refused with a ConfigError naming the file (test/fuzz/config_target.hpp);
// a file that loads writes back to a text that loads to the same hash. Seeds: real files under
// regressions/registration_file/.
#include <cstdlib>

#include "src/reg/registration_file.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(data, size, [](const std::string& text, const std::string& name) {
    const pcnl::reg::RegistrationRecord r = pcnl::reg::parse_registration(text, name);
    if (pcnl::reg::parse_registration(pcnl::reg::registration_text(r), name).hash != r.hash) std::abort();
  });
}
