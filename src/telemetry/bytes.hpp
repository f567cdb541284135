// Little-endian writing and reading over a byte buffer, for the telemetry log's records and
// events (record.cpp, event.cpp): explicit field by field, so the file has no padding and reads
// the same on every host.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace pcnl::telemetry::bytes {

struct Put {
  std::uint8_t* p;
  template <typename U>
  void u(U v) {
    for (std::size_t i = 0; i < sizeof(U); ++i) *p++ = static_cast<std::uint8_t>(static_cast<std::uint64_t>(v) >> (8 * i));
  }
  void d(double v) {
    std::uint64_t b;
    std::memcpy(&b, &v, 8);
    u(b);
  }
};

struct Get {
  const std::uint8_t* p;
  template <typename U>
  U u() {
    std::uint64_t v = 0;
    for (std::size_t i = 0; i < sizeof(U); ++i) v |= static_cast<std::uint64_t>(*p++) << (8 * i);
    return static_cast<U>(v);
  }
  double d() {
    const std::uint64_t b = u<std::uint64_t>();
    double v;
    std::memcpy(&v, &b, 8);
    return v;
  }
};

}  // namespace pcnl::telemetry::bytes
