// The whole controller on the simulated box, on virtual time, for tests and benchmarks: the
// HAL factory's simulated backends behind their real drivers, the phase controllers along a
// planned phantom path (bending-compensated), the telemetry log in a temporary directory, and
// a scripted operator who centres the handle while aligning and steers to the stone.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "fsm/controller.hpp"
#include "hal/box.hpp"
#include "hal/telemetry/log_writer.hpp"
#include "src/bend/beam.hpp"
#include "src/config/box_config.hpp"
#include "src/config/robot_config.hpp"
#include "src/plan/access.hpp"
#include "src/safety/safety_config.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::testing {

class LogSink final : public fsm::TelemetrySink {
 public:
  explicit LogSink(hal::TelemetryLog& l) : l_(l) {}
  bool record(const telemetry::TickRecord& r) noexcept override { return l_.record(r); }
  void request_flush() noexcept override { l_.request_flush(); }
  hal::TelemetryLog& l_;
};

/// The phantom's knee path (planned once per process, small population), sampled.
const std::vector<kin::Vec3>& phantom_path();

struct SimRig {
  static constexpr int kCandidate = 7;
  explicit SimRig(const std::string& name, bool compensate = true);
  ~SimRig();
  /// One loop iteration: the world (with the scripted operator), then the tick.
  void tick();
  bool run_until(const char* state, int max_ticks);
  std::string command(control::CommandKind k, int arg = 0);
  std::string state() const;
  /// Standby → select → Incision → Puncture → Navigation/Teleop; false (gtest failure) if not.
  bool walk_to_teleop();
  telemetry::LogContents close_and_read();

  config::BoxConfig cfg;
  config::RobotConfig robot;
  safety::SafetyLimits safety;
  std::unique_ptr<bend::BeamModel> model;
  plan::AccessRoute route;
  hal::Box box;
  std::filesystem::path dir;
  hal::TelemetryLog log;
  LogSink sink{log};
  std::unique_ptr<fsm::Controller> ctrl;
  kin::Vec3 aim = kin::Vec3::Zero();
  bool inserting = false;
  double aim_s = 0;
  /// When set, tick() appends each controller tick's wall time [s] (the world step excluded).
  std::vector<double>* tick_times = nullptr;
};

}  // namespace pcnl::testing
