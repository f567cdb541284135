// The subcommands of pcnl-ik over one loaded robot config and limit set.
#pragma once

#include <iosfwd>
#include <string>

#include "src/config/robot_config.hpp"
#include "src/kinematics/rcm_ik.hpp"
#include "tools/common/cli.hpp"

namespace pcnl::tools {

class IkTool {
 public:
  IkTool(const config::RobotConfig& cfg, const kin::JointLimits& limits, std::string limits_name, bool json);

  int fk(const cli::Args& args) const;
  int ik(const cli::Args& args) const;
  /// Batch rows take the same units as the options (bare numbers in mm/deg unless --m/--rad).
  int fk_batch(std::istream& in, const cli::Args& args) const;
  int ik_batch(std::istream& in, const cli::Args& args) const;
  int demo(const cli::Args& args) const;

 private:
  void print_fk(const kin::Joints& q, double depth) const;
  void print_ik(const kin::TwoPointTarget& t, const kin::IkResult& r) const;

  const config::RobotConfig& cfg_;
  kin::JointLimits limits_;
  std::string limits_name_;
  bool json_;
  kin::RcmIk ik_;
};

}  // namespace pcnl::tools
