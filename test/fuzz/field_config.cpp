// libFuzzer target for the field config (config/field.toml: gains, resolution, clamp): any text loads or is refused with a ConfigError naming the file
// (test/fuzz/config_target.hpp). `make fuzz` runs it from the shipped file as seed; `make test`
// replays test/fuzz/regressions/field_config/ (test/fuzz-replay).
#include "src/field/field_config.hpp"
#include "test/fuzz/config_target.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  return pcnl::fuzz::fuzz_config(
      data, size, [](const std::string& text, const std::string& name) { (void)pcnl::field::parse_field_config(text, name); });
}
