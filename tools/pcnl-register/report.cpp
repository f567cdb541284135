#include "tools/pcnl-register/report.hpp"

#include <charconv>
#include <cstdio>
#include <ctime>

#include "tools/common/plot.hpp"

namespace pcnl::register_tool {

Json& Json::raw(const std::string& key, const std::string& json) {
  body_ += (body_.empty() ? "" : ",") + quote(key) + ":" + json;
  return *this;
}

std::string Json::array(const std::vector<double>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + cli::num(v[i]);
  return s + "]";
}

std::string Json::list(const std::vector<std::string>& items) {
  std::string s = "[";
  for (std::size_t i = 0; i < items.size(); ++i) s += (i ? "," : "") + items[i];
  return s + "]";
}

long whole_option(const cli::Args& a, const char* name, long fallback, long lo, long hi) {
  const auto v = a.value(name);
  if (!v) return fallback;
  long n = 0;
  const auto r = std::from_chars(v->data(), v->data() + v->size(), n);
  if (v->empty() || r.ec != std::errc() || r.ptr != v->data() + v->size()) {
    throw cli::UsageError(std::string("--") + name + ": expected a whole number, found '" + *v + "'");
  }
  if (n < lo || n > hi) {
    throw cli::UsageError(std::string("--") + name + ": expected a value in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                          "], found " + *v);
  }
  return n;
}

std::string mm(double m, int decimals) {
  char b[48];
  std::snprintf(b, sizeof b, "%.*f", decimals, m * 1e3);
  return b;
}

std::string mm3(double x, double y, double z, int decimals) {
  return "(" + mm(x, decimals) + ", " + mm(y, decimals) + ", " + mm(z, decimals) + ")";
}

std::string utc_time(double unix_s) {
  const auto t = static_cast<std::time_t>(unix_s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

std::string utc_now() { return utc_time(static_cast<double>(std::time(nullptr))); }

std::string plot_dir(const cli::Args& a) {
  const auto d = a.value("plot");
  if (!d) return "";
  if (d->empty()) throw cli::UsageError("--plot: expected a directory, found ''");
  cli::make_directories(*d);
  return *d;
}

}  // namespace pcnl::register_tool
