// The box's time and world as the HAL factory makes them, and the simulated operator's aim:
// virtual time advances one period per pacer wait without sleeping; the world acts by name
// ("not supported" on a real box's null world); the aim follows the reference from the point
// nearest the tip at the operator's pace.
#include <chrono>

#include <gtest/gtest.h>

#include "hal/box.hpp"
#include "hal/sim/operator_aim.hpp"
#include "hal/sim/sim_world.hpp"
#include "src/config/box_config.hpp"
#include "test/support/kin_fixtures.hpp"

namespace pcnl::hal {
namespace {

config::BoxConfig virtual_box() {
  config::BoxConfig c = config::load_box_config(testing::repo_path("config/sim.toml"));
  c.loop.virtual_time = true;
  return c;
}

TEST(BoxTime, VirtualTimeAdvancesOnePeriodPerWaitWithoutSleeping) {
  const config::BoxConfig cfg = virtual_box();
  Box b = make_box(cfg);
  b.pacer->start();
  const std::int64_t t0 = b.clock->now_ns();
  const auto wall0 = std::chrono::steady_clock::now();
  for (int k = 0; k < 1000; ++k) b.pacer->wait();
  EXPECT_EQ(b.clock->now_ns() - t0, 1'000'000'000) << "1000 periods of 1 ms";
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count(), 0.5) << "no sleeping";
  EXPECT_STREQ(b.pacer->time_base(), "virtual");
  EXPECT_TRUE(b.pacer->prepare_thread(RealtimeRequest{}, true).empty()) << "nothing to prepare on virtual time";
}

TEST(BoxWorld, TheSimulatedWorldActsByNameAndRefusesUnknownNames) {
  const config::BoxConfig cfg = virtual_box();
  Box b = make_box(cfg);
  EXPECT_EQ(b.world->act("clutch press"), WorldStatus::ok);
  EXPECT_TRUE(dynamic_cast<sim::SimWorld&>(*b.world).clutch_pressed());
  EXPECT_EQ(b.world->act("estop press"), WorldStatus::ok);
  EXPECT_EQ(b.world->act("pedal stamp"), WorldStatus::unknown);
}

TEST(BoxWorld, ARealBoxsNullWorldSupportsNoAction) {
  NullWorld w;
  EXPECT_EQ(w.act("drop-arm"), WorldStatus::not_supported);
  EXPECT_EQ(w.act("pedal press"), WorldStatus::not_supported);
}

TEST(OperatorAim, FollowsTheReferenceFromTheNearestPointAtThePace) {
  // GIVEN a navigation reference along x, 1 mm apart, and the tip near its 4th point
  std::vector<kin::Vec3> nav;
  for (int i = 0; i <= 10; ++i) nav.emplace_back(0.001 * i, 0, 0);
  sim::OperatorAim aim;
  aim.set_reference({{}, nav});
  OperatorCue cue;
  cue.task = OperatorCue::Task::navigate;
  cue.tip = kin::Vec3(0.0031, 0.0002, 0);
  // WHEN it navigates at 6 mm/s for one 1 ms tick THEN it aims 6 µm past the 4th point
  sim::OperatorView v = aim.aim(cue, 0.006, 0.001);
  EXPECT_EQ(v.task, sim::OperatorView::Task::follow);
  EXPECT_NEAR(v.aim.x(), 0.003006, 1e-12);
  // and after 2 s it holds at the end of the reference
  for (int k = 0; k < 2000; ++k) v = aim.aim(cue, 0.006, 0.001);
  EXPECT_NEAR(v.aim.x(), 0.010, 1e-12);
}

TEST(OperatorAim, CentringTheHandleAndIdleHaveNoAim) {
  sim::OperatorAim aim;
  OperatorCue cue;
  cue.task = OperatorCue::Task::centre_handle;
  EXPECT_EQ(aim.aim(cue, 0.006, 0.001).task, sim::OperatorView::Task::centre_handle);
  cue.task = OperatorCue::Task::insert;  // no reference given: nothing to follow
  EXPECT_EQ(aim.aim(cue, 0.006, 0.001).task, sim::OperatorView::Task::idle);
}

}  // namespace
}  // namespace pcnl::hal
