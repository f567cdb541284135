// A JSON text into a fixed buffer for the status and setup replies: appends, never overflows
// (truncates), no heap — callable from the service side of the loop.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstddef>
#include <cstdio>

namespace pcnl::fsm {

struct JsonWriter {
  char* p;
  std::size_t size, len = 0;
  void put(const char* fmt, ...) __attribute__((format(printf, 2, 3))) {
    if (len + 1 >= size) return;
    va_list ap;
    va_start(ap, fmt);
    const int n = std::vsnprintf(p + len, size - len, fmt, ap);
    va_end(ap);
    if (n > 0) len = std::min(size - 1, len + static_cast<std::size_t>(n));
  }
  void str(const char* s) {  // a JSON string
    put("\"");
    for (; *s && len + 8 < size; ++s) {
      const unsigned char c = static_cast<unsigned char>(*s);
      if (c == '"' || c == '\\') put("\\%c", c);
      else if (c < 0x20) put("\\u%04x", c);
      else put("%c", c);
    }
    put("\"");
  }
  void num(double v, const char* fmt = "%.3f") {
    if (std::isfinite(v)) put(fmt, v);
    else put("null");
  }
};

}  // namespace pcnl::fsm
