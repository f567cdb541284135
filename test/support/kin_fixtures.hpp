// Shared by the kinematics tests and benchmarks: the project's robot config, reproducible random
// joint sets and reachable two-point targets, and the same chain built in Orocos KDL, which
// serves as the independent oracle (used only here, never by the library).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <kdl/chain.hpp>

#include "src/config/robot_config.hpp"
#include "src/kinematics/rcm_ik.hpp"

namespace pcnl::testing {

/// config/meca500.toml, loaded once (tests and benchmarks run from the repository root, or
/// with PCNL_ROOT set to it).
const config::RobotConfig& robot_config();
std::string repo_path(const std::string& relative);
/// The text of a repository file (e.g. a shipped config, to break in tests).
std::string repo_text(const std::string& relative);
/// `text` with the first `from` replaced by `to`; a test failure if `from` is absent.
std::string replaced(std::string text, const std::string& from, const std::string& to);

/// A joint set drawn uniformly inside `limits` and the target it reaches.
struct Sample {
  kin::Joints q;
  kin::TwoPointTarget target;
};

/// n samples; depth uniform in [2 mm, L − 2 mm]. Deterministic for a seed.
std::vector<Sample> random_samples(const kin::Chain& chain, const kin::JointLimits& limits, int n, std::uint64_t seed);

/// The warm-start case of the 1 kHz loop: each sample's tip moved by speed·dt in a random
/// direction with the entry point kept; `q` is the solution of the previous tick.
std::vector<Sample> tracking_steps(const kin::RcmIk& ik, const std::vector<Sample>& from, double speed, double dt,
                                   std::uint64_t seed);

/// The modified-DH chain as KDL segments, ending in a fixed segment at distance `tool_d` along
/// the shaft (L for the tip, L − depth for the constrained point); tool_d < 0 ends at the flange.
KDL::Chain kdl_chain(const kin::ChainParams& p, double tool_d);

}  // namespace pcnl::testing
