// `load-plan FILE` on the simulated box (fsm::System::prepare_plan, then install_plan between
// ticks): in Standby a path file replaces the route and is offered for selection, the switch
// allocates nothing, and the procedure then runs along the new route; outside Standby it is
// refused and nothing changes; a tampered, foreign or missing file is refused by the re-check
// before anything changes.
#include <filesystem>
#include <functional>
#include <string>

#include <gtest/gtest.h>

#include "src/config/config_error.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/plan_fixture.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

/// The phantom planned to its middle calyx (the rig follows a path to the lower pole stone).
struct OtherPath {
  std::string file;
  int candidate = -1;
};

OtherPath other_path(const testing::SimRig& rig) {
  OtherPath o;
  o.file = (rig.dir / "other-path.toml").string();
  o.candidate = testing::write_phantom_path_file(o.file, 0, 2);
  return o;
}

std::string what_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(LoadPlan, InStandbyAPathFileReplacesTheRouteAllocatesNothingAndIsFollowed) {
  // GIVEN the box in Standby following the in-process plan's candidate 7
  testing::SimRig rig("load_plan_standby");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  const plan::AccessRoute* before = rig.sys->route();
  const OtherPath o = other_path(rig);
  // WHEN another candidate's path file is prepared off the loop and installed between ticks
  std::unique_ptr<LoadedPlan> p = rig.sys->prepare_plan(o.file);
  ASSERT_TRUE(p && p->route);
  EXPECT_EQ(p->candidate, o.candidate);
  EXPECT_NE(p->hash, 0u) << "the file's hash for the log";
  Reply reply{};
  std::uint64_t allocations = 0;
  {
    const testing::ThreadAllocationScope scope;
    rig.sys->install_plan(p, reply);
    allocations = scope.count();
  }
  // THEN it says so, allocated nothing, and the old plan came back to be freed off the loop
  EXPECT_EQ(std::string(reply.data()).rfind("ok load-plan: path #" + std::to_string(o.candidate), 0), 0u) << reply.data();
  EXPECT_NE(std::string(reply.data()).find(o.file), std::string::npos) << reply.data();
  EXPECT_EQ(allocations, 0u) << "install_plan runs between ticks on the loop thread";
  ASSERT_TRUE(p);
  EXPECT_EQ(p->candidate, testing::SimRig::kCandidate) << "the plan replaced";
  EXPECT_NE(rig.sys->route(), before);
  ASSERT_NE(rig.sys->plan(), nullptr);
  EXPECT_EQ(rig.sys->plan()->file, o.file);
  // AND the new candidate is the one to select; the old one is refused with the new number
  EXPECT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("refused: select-path", 0), 0u);
  char st[2048];
  rig.ctrl->status_json(st, sizeof st);
  EXPECT_NE(std::string(st).find("select-path " + std::to_string(o.candidate)), std::string::npos) << st;
  ASSERT_EQ(rig.command(control::CommandKind::select_path, o.candidate).rfind("ok", 0), 0u);
  // AND the puncture follows the new route, not the old one (which lies millimetres away)
  const plan::AccessRoute* now_route = rig.sys->route();
  const plan::AccessRoute* old_route = p->route.get();
  ASSERT_NE(now_route, nullptr);
  ASSERT_NE(old_route, nullptr);
  const std::vector<plan::RoutePoint>& now = now_route->route;
  const std::vector<plan::RoutePoint>& old = old_route->route;
  auto distance_to = [](const std::vector<plan::RoutePoint>& r, const kin::Vec3& x) {
    double d = 1e300;
    for (const plan::RoutePoint& q : r) d = std::min(d, (q.tip - x).norm());
    return d;
  };
  double apart = 0;
  for (const plan::RoutePoint& q : now) apart = std::max(apart, distance_to(old, q.tip));
  ASSERT_GT(apart, 5e-3) << "the two routes must differ for this test to tell them apart";
  ASSERT_EQ(rig.command(control::CommandKind::step), "ok step: Procedure/Incision/Approach");
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
  double off_new = 0, off_old = 0;
  for (int k = 0; k < 30000 && rig.state().find("AtCalyx") == std::string::npos; ++k) {
    rig.tick();
    if (rig.ctrl->live().depth <= 0) continue;  // inside the body, along the route
    off_new = std::max(off_new, distance_to(now, rig.ctrl->live().tip));
    off_old = std::max(off_old, distance_to(old, rig.ctrl->live().tip));
  }
  EXPECT_NE(rig.state().find("AtCalyx"), std::string::npos) << rig.state();
  EXPECT_LT(off_new, 1e-3) << "the tip stays on the loaded route";
  EXPECT_GT(off_old, 4e-3) << "and leaves the replaced one";
}

TEST(LoadPlan, OutsideStandbyItIsRefusedAndNothingChanges) {
  // GIVEN the box on its way to the incision
  testing::SimRig rig("load_plan_busy");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(rig.command(control::CommandKind::step), "ok step: Procedure/Incision/Approach");
  const plan::AccessRoute* before = rig.sys->route();
  const OtherPath o = other_path(rig);
  std::unique_ptr<LoadedPlan> p = rig.sys->prepare_plan(o.file);
  // WHEN the prepared plan is to be installed
  Reply reply{};
  rig.sys->install_plan(p, reply);
  // THEN it is refused with the state, and the route, the selection and the plan are untouched
  EXPECT_STREQ(reply.data(), "refused: load-plan: only in Standby, and the procedure is in Procedure/Incision/Approach");
  EXPECT_EQ(rig.sys->route(), before);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->candidate, o.candidate) << "the refused plan stays with the caller";
  EXPECT_EQ(rig.ctrl->runner().machine().selected_plan(), testing::SimRig::kCandidate);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
}

TEST(LoadPlan, ATamperedForeignOrMissingFileIsRefusedByTheRecheck) {
  // GIVEN the box in Standby and three bad files
  testing::SimRig rig("load_plan_bad");
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  const OtherPath o = other_path(rig);
  const std::string moved = testing::moved_toward_rod(o.file, (rig.dir / "moved.toml").string());
  const std::string foreign =
      testing::with_value(o.file, "scenario_hash", "\"0123456789abcdef\"", (rig.dir / "foreign.toml").string());
  const std::string missing = (rig.dir / "nowhere.toml").string();
  // WHEN each is prepared THEN each is refused with a message naming the file
  for (const std::string& f : {moved, foreign, missing}) {
    const std::string why = what_of([&] { (void)rig.sys->prepare_plan(f); });
    EXPECT_NE(why.find(f), std::string::npos) << why;
  }
  EXPECT_NE(what_of([&] { (void)rig.sys->prepare_plan(moved); }).find("closest approach"), std::string::npos);
  // AND the box still follows its own plan
  EXPECT_EQ(rig.sys->plan()->candidate, testing::SimRig::kCandidate);
  EXPECT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
}

}  // namespace
}  // namespace pcnl::fsm
