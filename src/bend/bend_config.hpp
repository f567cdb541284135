// config/bending.toml: the tools, the tissue layers and the compensation parameters, in SI.
#pragma once

#include <string>
#include <vector>

#include "src/bend/beam.hpp"
#include "src/bend/compensation.hpp"

namespace pcnl::bend {

struct NamedTool {
  std::string key;  ///< "needle", "nephroscope"
  ToolParams tool;
};

struct BendConfig {
  std::string file;
  int elements = 40;
  std::vector<NamedTool> tools;
  TissueParams tissue;
  CompParams compensation;
  const ToolParams* find_tool(const std::string& key) const;  ///< nullptr if absent
  std::string tool_keys() const;                              ///< "needle, nephroscope"
};

/// Throws config::ConfigError (file:line:col: key: message).
BendConfig load_bend_config(const std::string& path);
BendConfig parse_bend_config(const std::string& text, const std::string& name);

}  // namespace pcnl::bend
