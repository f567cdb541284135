// The controller's events on the simulated box: the e-stop pressed in teleoperation becomes a
// trip event with what the check measured and its limit, the state change into Fault and the
// Fault entry — written by ticks that allocate nothing — and the status shows the latched
// interlock with the same figures and its line in the units people read.
#include <cstring>
#include <string>

#include <gtest/gtest.h>

#include "fsm/states.hpp"
#include "hal/control/sim_command.hpp"
#include "test/support/alloc_counter.hpp"
#include "test/support/sim_box.hpp"

namespace pcnl::fsm {
namespace {

using telemetry::EventKind;

const telemetry::EventRecord* find(const telemetry::LogContents& c, EventKind k, std::uint8_t subject = 255) {
  for (const telemetry::EventRecord& e : c.events)
    if (e.kind == k && (subject == 255 || e.subject == subject)) return &e;
  return nullptr;
}

TEST(ControllerEvents, GIVEN_teleop_WHEN_the_estop_is_pressed_THEN_the_trip_state_and_fault_events_carry_what_happened) {
  testing::SimRig rig("events");
  ASSERT_TRUE(rig.walk_to_teleop()) << rig.state();
  char out[160];
  ASSERT_TRUE(hal::simulate(rig.sys->world(), "estop press", out, sizeof out)) << out;
  std::uint64_t allocations = 0;
  for (int k = 0; k < 3000 && rig.state().find("Fault") == std::string::npos; ++k) {
    const std::int64_t now = rig.sys->advance();
    testing::ThreadAllocationScope scope;
    rig.sys->tick(now);
    allocations += scope.count();
  }
  ASSERT_NE(rig.state().find("Fault"), std::string::npos) << rig.state();
  EXPECT_EQ(allocations, 0u) << "the ticks that found the trip and wrote its events allocated";

  const std::string status = rig.command(control::CommandKind::status);
  EXPECT_NE(status.find("\"latched_detail\":[{\"interlock\":\"estop_chain\",\"value_si\":0,\"limit_si\":1,\"index\":0,"
                        "\"text\":\"estop_chain: e-stop chain open\"}]"),
            std::string::npos)
      << status;

  const telemetry::LogContents c = rig.close_and_read();
  const auto estop = static_cast<std::uint8_t>(safety::Interlock::estop_chain);
  const telemetry::EventRecord* trip = find(c, EventKind::trip, estop);
  ASSERT_NE(trip, nullptr) << "no estop_chain trip among " << c.events.size() << " events";
  EXPECT_EQ(trip->value, 0.0) << "ESTOP_OK read 0";
  EXPECT_EQ(trip->limit, 1.0) << "where 1 is required";
  EXPECT_STREQ(trip->text.data(), "estop_chain: e-stop chain open");
  const telemetry::EventRecord* fault = find(c, EventKind::fault);
  ASSERT_NE(fault, nullptr);
  EXPECT_TRUE(fault->from & safety::bit(safety::Interlock::estop_chain));
  bool into_fault = false;
  for (const telemetry::EventRecord& e : c.events)
    into_fault |= e.kind == EventKind::state && std::strstr(state_path_of_id(e.to), "Fault") != nullptr &&
                  std::strcmp(state_path_of_id(e.from), "Procedure/Navigation/Teleop") == 0;
  EXPECT_TRUE(into_fault) << "a state event from Teleop into Fault";
  EXPECT_NE(find(c, EventKind::config), nullptr) << "the configs it ran with";
  EXPECT_EQ(c.end, telemetry::LogEnd::clean) << c.problem;
}

}  // namespace
}  // namespace pcnl::fsm
