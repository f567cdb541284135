// The whole controller on the simulated box, on virtual time, for tests and benchmarks, built
// by the composition root (fsm/system.hpp) from config/sim.toml: the HAL factory's simulated
// backends behind their real drivers, the phase controllers along a planned phantom path
// (bending-compensated), the telemetry log in a temporary directory, and the simulated
// operator of hal/sim (centres the handle while aligning, follows the route, steers to the
// stone).
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fsm/system.hpp"
#include "hal/sim/sim_world.hpp"
#include "src/plan/planner.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::testing {

/// The phantom's knee path (planned once per process, small population), as candidate 7.
const plan::PlannedPath& phantom_path();
/// The phantom planned from entry to target as that plan is (small population), its knee
/// written as a pcnl-plan path file; returns the knee's candidate index.
int write_phantom_path_file(const std::string& file, int entry, int target);

struct SimRig {
  static constexpr int kCandidate = 7;
  /// edit: changes to config/sim.toml (after --virtual-time) before the box is built.
  explicit SimRig(const std::string& name, bool compensate = true, void (*edit)(config::BoxConfig&) = nullptr);
  ~SimRig();
  /// One loop iteration: the world (with the simulated operator), then the tick.
  void tick();
  bool run_until(const char* state, int max_ticks);
  std::string command(control::CommandKind k, int arg = 0);
  std::string state() const;
  /// Standby → select → Incision → Puncture → Navigation/Teleop; false (gtest failure) if not.
  bool walk_to_teleop();
  telemetry::LogContents close_and_read();
  /// The simulated world behind the box's world interface (the hand's position).
  hal::sim::SimWorld& sim();

  std::filesystem::path dir;
  std::unique_ptr<fsm::System> sys;
  fsm::Controller* ctrl;
  const config::BoxConfig& cfg;
  const safety::SafetyLimits& safety;
  const plan::AccessRoute& route;
  /// When set, tick() appends each controller tick's wall time [s] (the world step excluded).
  std::vector<double>* tick_times = nullptr;
};

}  // namespace pcnl::testing
