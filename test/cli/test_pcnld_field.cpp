// pcnld's checks of a guidance field at load (config/field.toml [load]): the shipped flow — a
// demonstration recorded on the simulated box, built by pcnl-field — loads; a field that does not
// cover the navigation route with the margin, or whose forces along it are far beyond the
// device clamp (built in the wrong units), is refused naming the field file and the route/clamp.
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "src/field/field_file.hpp"
#include "test/support/plan_fixture.hpp"
#include "test/support/process.hpp"

namespace {

using pcnl::testing::run_tool;
using pcnl::testing::ToolRun;

bool has(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

class PcnldField : public ::testing::Test {
 protected:
  // The make run flow, steps 2 and 3: an expert's demonstration on virtual time, then the field.
  static void SetUpTestSuite() {
    const pcnl::testing::PlanFixture& p = pcnl::testing::small_plan("pcnld-field");
    dir_ = p.dir;
    path_ = p.path;
    std::ofstream(dir_ + "/demo.script") << "wait Standby 10\nselect-path " << p.candidate
                                         << "\nstep\nwait AwaitIncision 30\nstep\nwait AtCalyx 30\nstep\n"
                                            "wait Teleop 20\nrecord start\nsleep 6\nrecord stop\n";
    std::ofstream(dir_ + "/standby.script") << "wait Standby 10\nstatus\n";
    record_ = run_tool("pcnld", "--config config/sim.toml --virtual-time --operator expert --seed 7 --path " + path_ +
                                    " --socket '' --log " + dir_ + "/demo.log --demo-dir " + dir_ + "/demos --script " + dir_ +
                                    "/demo.script");
    build_ = run_tool("pcnl-field", "build --demos " + dir_ + "/demos/demo-001.csv --out " + dir_ + "/field.bin");
  }
  static ToolRun load(const std::string& field) {
    return run_tool("pcnld", "--config config/sim.toml --virtual-time --path " + path_ + " --field " + field +
                                 " --socket '' --log " + dir_ + "/load.log --script " + dir_ + "/standby.script");
  }
  static std::string dir_, path_;
  static ToolRun record_, build_;
};
std::string PcnldField::dir_, PcnldField::path_;
ToolRun PcnldField::record_, PcnldField::build_;

TEST_F(PcnldField, TheShippedFlowsFieldCoversTheRouteAndLoads) {
  ASSERT_EQ(record_.status, 0) << record_.out;
  ASSERT_EQ(build_.status, 0) << build_.out;
  const ToolRun r = load(dir_ + "/field.bin");
  EXPECT_EQ(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, "guidance field " + dir_ + "/field.bin: covers the navigation route of path #")) << r.out;
}

TEST_F(PcnldField, AFieldBesideTheRouteIsRefusedNamingTheFieldAndTheRoute) {
  // GIVEN the shipped field moved 30 mm along y (its grid no longer holds the route)
  ASSERT_EQ(build_.status, 0) << build_.out;
  pcnl::field::FieldGrid f = pcnl::field::load_field(dir_ + "/field.bin");
  f.grid.origin.y() += 0.03;
  const std::string moved = dir_ + "/moved.bin";
  pcnl::field::save_field(f, moved);
  // WHEN pcnld loads it THEN it refuses to start and names the field, the route and the margin
  const ToolRun r = load(moved);
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, moved + ": does not cover the navigation route of path #")) << r.out;
  EXPECT_TRUE(has(r.out, path_)) << r.out;
  EXPECT_TRUE(has(r.out, "with the 5.0 mm margin (config/field.toml [load] route_margin_mm)")) << r.out;
}

TEST_F(PcnldField, AFieldWithForcesFarBeyondTheClampIsRefusedAsAUnitsMistake) {
  // GIVEN the shipped field with its forces ×1000 (what a millimetre-built field reads)
  ASSERT_EQ(build_.status, 0) << build_.out;
  pcnl::field::FieldGrid f = pcnl::field::load_field(dir_ + "/field.bin");
  for (float& v : f.data) v *= 1000.0f;
  const std::string strong = dir_ + "/strong.bin";
  pcnl::field::save_field(f, strong);
  const ToolRun r = load(strong);
  EXPECT_NE(r.status, 0) << r.out;
  EXPECT_TRUE(has(r.out, strong + ": expected forces along the navigation route")) << r.out;
  EXPECT_TRUE(has(r.out, "at most 9.0 N (config/field.toml [load] force_factor 3 × the clamp guidance_max_n 3 N of")) << r.out;
  EXPECT_TRUE(has(r.out, "safety.toml")) << r.out;
  EXPECT_TRUE(has(r.out, "wrong units")) << r.out;
}

}  // namespace
