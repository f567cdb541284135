// The steps the anatomy-guard tests (test_anatomy_guard*.cpp) take on the simulated box: into the
// puncture, the fresh pedal press a Fault needs, and the anatomy detached before the rig's
// shutdown ticks.
#pragma once

#include <gtest/gtest.h>

#include "test/support/sim_box.hpp"

namespace pcnl::fsm::testing_guard {

/// Standby → path → Incision → (incised) Puncture.
inline void start_puncture(testing::SimRig& rig) {
  ASSERT_TRUE(rig.run_until("Standby", 3000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::select_path, testing::SimRig::kCandidate).rfind("ok", 0), 0u);
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
  ASSERT_TRUE(rig.run_until("AwaitIncision", 30000)) << rig.state();
  ASSERT_EQ(rig.command(control::CommandKind::step).rfind("ok", 0), 0u);
}

/// After a Fault motion needs a fresh press of the enable pedal.
inline void press_pedal_again(testing::SimRig& rig) {
  ASSERT_EQ(rig.sys->world().act("pedal release"), hal::WorldStatus::ok);
  for (int k = 0; k < 50; ++k) rig.tick();
  ASSERT_EQ(rig.sys->world().act("pedal press"), hal::WorldStatus::ok);
  for (int k = 0; k < 50; ++k) rig.tick();
}

/// Declared right after the rig: the anatomy (and the Sdf its lookups point into) is gone before
/// the rig's shutdown ticks, which must not check it (a tool held in Fault would).
struct DetachAnatomy {
  testing::SimRig& rig;
  ~DetachAnatomy() { rig.ctrl->runner().set_anatomy(nullptr); }
};

}  // namespace pcnl::fsm::testing_guard
