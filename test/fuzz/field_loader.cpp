// libFuzzer target for the field-file loader: any byte string either parses into a consistent
// grid or is refused with FieldFileError — never a crash, a hang, an out-of-bounds read or a
// half-filled result. `make fuzz` builds it with clang (-fsanitize=fuzzer,address,undefined)
// and runs it from a seed built by pcnl-field; `make test` runs a deterministic mutation
// version of the same property (test/unit/test_field.cpp, RandomDamageIsAlwaysRefusedCleanly).
#include <cstddef>
#include <cstdint>
#include <cstdlib>

#include "src/field/field_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const pcnl::field::FieldGrid f = pcnl::field::parse_field(data, size, "fuzz");
    if (f.data.size() != static_cast<std::size_t>(f.grid.nodes()) * 4) std::abort();
  } catch (const pcnl::field::FieldFileError&) {}
  return 0;
}
