#include "test/support/kin_fixtures.hpp"

#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

#include <gtest/gtest.h>

#include <kdl/frames.hpp>
#include <kdl/segment.hpp>

namespace pcnl::testing {

std::string repo_path(const std::string& relative) {
  if (const char* root = std::getenv("PCNL_ROOT")) return std::string(root) + "/" + relative;
  return relative;
}

std::string repo_text(const std::string& relative) {
  std::ifstream in(repo_path(relative));
  EXPECT_TRUE(in.good()) << repo_path(relative);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

const config::RobotConfig& robot_config() {
  static const config::RobotConfig cfg = config::load_robot_config(repo_path("config/meca500.toml"));
  return cfg;
}

std::vector<Sample> random_samples(const kin::Chain& chain, const kin::JointLimits& limits, int n, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const double L = chain.tool_length();
  std::vector<Sample> out;
  out.reserve(n);
  kin::ChainState s;
  for (int k = 0; k < n; ++k) {
    Sample smp;
    for (int i = 0; i < kin::kJoints; ++i) {
      smp.q[i] = limits.lower[i] + unit(rng) * (limits.upper[i] - limits.lower[i]);
    }
    const double depth = 0.002 + unit(rng) * (L - 0.004);
    chain.forward(smp.q, depth, s);
    smp.target = {s.tip, s.shaft_point, depth};
    out.push_back(smp);
  }
  return out;
}

std::vector<Sample> tracking_steps(const kin::RcmIk& ik, const std::vector<Sample>& from, double speed, double dt,
                                   std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::vector<Sample> out;
  out.reserve(from.size());
  for (const Sample& f : from) {
    kin::Vec3 dir(gauss(rng), gauss(rng), gauss(rng));
    dir.normalize();
    const kin::Vec3 tip = f.target.tip + speed * dt * dir;
    auto t = kin::TwoPointTarget::through_entry(tip, f.target.shaft_point);
    if (t.depth > ik.chain().tool_length()) continue;
    out.push_back({f.q, t});
  }
  return out;
}

KDL::Chain kdl_chain(const kin::ChainParams& p, double tool_d) {
  using KDL::Frame;
  using KDL::Rotation;
  using KDL::Vector;
  KDL::Chain chain;
  // T(i) = RotX(α(i−1))·TransX(a(i−1)) · RotZ(q_i)·RotZ(offset_i)·TransZ(d_i): each KDL joint
  // segment carries its own offset and d, then the next link's fixed twist and length.
  auto twist = [](double alpha, double a) { return Frame(Rotation::RotX(alpha)) * Frame(Vector(a, 0.0, 0.0)); };
  chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), twist(p.joints[0].alpha, p.joints[0].a)));
  for (int i = 0; i < kin::kJoints; ++i) {
    Frame tip = Frame(Rotation::RotZ(p.joints[i].theta_offset)) * Frame(Vector(0.0, 0.0, p.joints[i].d));
    if (i + 1 < kin::kJoints) tip = tip * twist(p.joints[i + 1].alpha, p.joints[i + 1].a);
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ), tip));
  }
  if (tool_d >= 0.0) {
    chain.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::None), twist(p.tool.alpha, p.tool.a) * Frame(Vector(0.0, 0.0, tool_d))));
  }
  return chain;
}

}  // namespace pcnl::testing
