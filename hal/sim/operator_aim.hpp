// The simulated surgeon's aim: where they want the tool tip this tick, from what the console
// shows them (hal::OperatorCue) and the route's reference geometry they were given (before the
// loop, or on load-plan). Following a reference (the insertion route in a guided puncture, the navigation path
// to the stone), the aim starts at the reference point nearest the tip when the task begins
// and moves along it at the operator's pace; centring the handle and idle have no aim. Plain
// points, kept as spans of the caller's; nothing here allocates.
#pragma once

#include <cstddef>
#include <span>

#include "hal/world.hpp"

namespace pcnl::hal::sim {

/// What the simulated hand is to do this tick.
struct OperatorView {
  enum class Task : std::uint8_t { idle, centre_handle, follow };
  Task task = Task::idle;
  kin::Vec3 tip = kin::Vec3::Zero();  ///< [m] base frame, measured
  kin::Vec3 aim = kin::Vec3::Zero();  ///< [m] base frame, where the operator steers the tip now
};

class OperatorAim {
 public:
  /// Before the loop or between ticks: keeps the reference's spans (their points must outlive
  /// it) and starts over from the point nearest the tip.
  void set_reference(const RouteReference& r) noexcept;
  /// The view for this tick; pace [m/s] along the reference, dt [s] one tick.
  OperatorView aim(const OperatorCue& cue, double pace, double dt) noexcept;

 private:
  std::span<const kin::Vec3> insertion_, navigation_;
  bool active_ = false;
  OperatorCue::Task task_ = OperatorCue::Task::idle;
  std::size_t seg_ = 0;
  double u_ = 0;  ///< along segment seg_, 0..1
};

}  // namespace pcnl::hal::sim
