// The one error type of config loading: where (file, dotted key, line, column) and what
// ("expected …, found …"). what() is the full message, ready to print:
//   config/meca500.toml:14:13: dh.a_mm: expected an array of 6 numbers, found an array of 5
#pragma once

#include <stdexcept>
#include <string>

namespace pcnl::config {

class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string file, std::string key, int line, int column, const std::string& what);
  const std::string& file() const { return file_; }
  const std::string& key() const { return key_; }  ///< dotted; empty for whole-file errors
  int line() const { return line_; }               ///< 1-based; 0 when unknown
  int column() const { return column_; }
  const std::string& detail() const { return detail_; }  ///< the message without the location

 private:
  std::string file_, key_, detail_;
  int line_, column_;
};

}  // namespace pcnl::config
