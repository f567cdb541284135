// The arm's config file (config/meca500.toml): the modified-DH table with the tool columns
// (thesis Table 2.1), named joint-limit sets (Table 2.2: `default` and `modified`) and the
// constrained-IK parameters. Loaded into SI structs and validated at load; see ConfigError for
// the message format.
#pragma once

#include <string>
#include <vector>

#include "src/config/config_error.hpp"
#include "src/kinematics/rcm_ik.hpp"

namespace pcnl::config {

struct NamedLimits {
  std::string name;
  kin::JointLimits limits;
};

struct RobotConfig {
  std::string file;   ///< where it was loaded from
  std::string model;  ///< e.g. "Meca500 R3"
  kin::ChainParams chain;
  std::vector<NamedLimits> limit_sets;  ///< in file order; "default" is always present
  kin::IkParams ik;

  /// nullptr when no set has that name.
  const kin::JointLimits* find_limits(const std::string& name) const;
  std::string limit_names() const;  ///< "default, modified"
};

/// Throws ConfigError (file, key, line: expected …, found …) on any problem.
RobotConfig load_robot_config(const std::string& path);
RobotConfig parse_robot_config(const std::string& text, const std::string& name);

}  // namespace pcnl::config
