// libFuzzer target for the box file (config/box.toml, config/sim.toml: devices, files, sim options): any text loads or is refused with a ConfigError naming the file
// (test/fuzz/config_target.hpp). `make fuzz` runs it from the shipped file as seed; `make test`
// replays test/fuzz/regressions/box_config/ (test/fuzz-replay).
#include "src/config/box_config.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(
      data, size, [](const std::string& text, const std::string& name) { (void)pcnl::config::parse_box_config(text, name); });
}
