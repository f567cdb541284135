// printf-style formatting into a std::string, for the messages of loaders and solvers (refusals,
// errors): one helper rather than a local copy in each file. Texts longer than 1023 bytes are cut.
#pragma once

#include <string>

namespace pcnl::config {

std::string format_text(const char* fmt, ...) __attribute__((format(printf, 1, 2)));

}  // namespace pcnl::config
