// The one table of the procedure machine's states: per state its stable id (the telemetry id of
// TickRecord::state, a log-format contract), its name, its parent, the motion mode it allows and
// the phase it belongs to, and its handler. The machine (path text, motion mode), the controller
// (the tick record, the status JSON), pcnl-log (CSV, info, report) read it; nothing else lists
// the states. The handlers' super() calls must name the same parents: test/fsm/test_states.cpp
// walks them, drives the machine into every leaf and pins every id to its path, so that a
// renumbering fails there (old logs must keep reading the same).
//
// Ids: the leaves first, in the order the telemetry has always numbered them (1..15), then Boot
// (16, numbered with them from the start although its initial transition always moves on to
// Connecting), then the other composite states (17..23), which are never the active leaf; then
// Setup's states (24..33, leaves and composites: appended, the older ids unchanged). 0 is
// "none": the machine not started. src/telemetry/record.hpp lists them as part of the log format.
#pragma once

#include <cstddef>
#include <cstdint>

#include "fsm/procedure.hpp"
#include "src/telemetry/record.hpp"

namespace pcnl::fsm {

enum class StateId : std::uint32_t {
  none = 0,
  connecting = 1,
  standby = 2,
  approach = 3,
  await_incision = 4,
  puncture_aligning = 5,
  inserting = 6,
  at_calyx = 7,
  navigation_aligning = 8,
  teleop = 9,
  withdrawing = 10,
  complete = 11,
  paused = 12,
  safe_hold = 13,
  controlled_stop = 14,
  estop = 15,
  boot = 16,
  root = 17,
  procedure = 18,
  incision = 19,
  puncture = 20,
  navigation = 21,
  retraction = 22,
  fault = 23,
  // Setup (specs/registration.md §5.1), appended: 24.. never renumber the ones above.
  setup = 24,
  tool_calibration = 25,
  cal_collecting = 26,
  cal_solved = 27,
  registration = 28,
  reg_touching = 29,
  reg_solved = 30,
  verification = 31,
  ver_touching = 32,
  verified = 33,
};

struct StateInfo {
  StateId id;
  const char* name;        ///< the state's own name ("Aligning" twice: Puncture's and Navigation's)
  const char* path;        ///< from below Root down to it: what status, logs and the console show
  StateId parent;          ///< what the handler's super() returns (none: Hsm::top)
  MotionMode mode;         ///< what the arm and the Falcon may do, with an autonomous puncture
  MotionMode mode_teleop;  ///< the same with a guided-teleop puncture (only Inserting differs)
  telemetry::Phase phase;  ///< TickRecord::phase of the state and of everything below it
  State handler;
};

namespace detail {
using S = StateId;
using M = MotionMode;
using P = telemetry::Phase;
using PM = ProcedureMachine;
// mode_teleop differs from mode only where the motion depends on the puncture mode (Inserting).
// clang-format off
inline constexpr StateInfo kStateTable[] = {
    // id                    name              path                                parent         mode            mode_teleop       phase          handler
    {S::connecting,          "Connecting",     "Boot/Connecting",                  S::boot,       M::none,        M::none,          P::none,       &PM::connecting},
    {S::standby,             "Standby",        "Standby",                          S::root,       M::hold,        M::hold,          P::none,       &PM::standby},
    {S::approach,            "Approach",       "Procedure/Incision/Approach",      S::incision,   M::approach,    M::approach,      P::incision,   &PM::approach},
    {S::await_incision,      "AwaitIncision",  "Procedure/Incision/AwaitIncision", S::incision,   M::hold,        M::hold,          P::incision,   &PM::await_incision},
    {S::puncture_aligning,   "Aligning",       "Procedure/Puncture/Aligning",      S::puncture,   M::align,       M::align,         P::puncture,   &PM::puncture_aligning},
    {S::inserting,           "Inserting",      "Procedure/Puncture/Inserting",     S::puncture,   M::insert_auto, M::insert_teleop, P::puncture,   &PM::inserting},
    {S::at_calyx,            "AtCalyx",        "Procedure/Puncture/AtCalyx",       S::puncture,   M::hold,        M::hold,          P::puncture,   &PM::at_calyx},
    {S::navigation_aligning, "Aligning",       "Procedure/Navigation/Aligning",    S::navigation, M::align,       M::align,         P::navigation, &PM::navigation_aligning},
    {S::teleop,              "Teleop",         "Procedure/Navigation/Teleop",      S::navigation, M::teleop,      M::teleop,        P::navigation, &PM::teleop},
    {S::withdrawing,         "Withdrawing",    "Procedure/Retraction/Withdrawing", S::retraction, M::retract,     M::retract,       P::retraction, &PM::withdrawing},
    {S::complete,            "Complete",       "Procedure/Retraction/Complete",    S::retraction, M::hold,        M::hold,          P::retraction, &PM::complete},
    {S::paused,              "Paused",         "Paused",                           S::root,       M::hold,        M::hold,          P::none,       &PM::paused},
    {S::safe_hold,           "SafeHold",       "Fault/SafeHold",                   S::fault,      M::hold,        M::hold,          P::none,       &PM::safe_hold},
    {S::controlled_stop,     "ControlledStop", "Fault/ControlledStop",             S::fault,      M::stop,        M::stop,          P::none,       &PM::controlled_stop},
    {S::estop,               "EStop",          "Fault/EStop",                      S::fault,      M::stop,        M::stop,          P::none,       &PM::estop},
    {S::boot,                "Boot",           "Boot",                             S::root,       M::hold,        M::hold,          P::none,       &PM::boot},
    {S::root,                "Root",           "",                                 S::none,       M::hold,        M::hold,          P::none,       &PM::root},
    {S::procedure,           "Procedure",      "Procedure",                        S::root,       M::hold,        M::hold,          P::none,       &PM::procedure},
    {S::incision,            "Incision",       "Procedure/Incision",               S::procedure,  M::hold,        M::hold,          P::incision,   &PM::incision},
    {S::puncture,            "Puncture",       "Procedure/Puncture",               S::procedure,  M::hold,        M::hold,          P::puncture,   &PM::puncture},
    {S::navigation,          "Navigation",     "Procedure/Navigation",             S::procedure,  M::hold,        M::hold,          P::navigation, &PM::navigation},
    {S::retraction,          "Retraction",     "Procedure/Retraction",             S::procedure,  M::hold,        M::hold,          P::retraction, &PM::retraction},
    {S::fault,               "Fault",          "Fault",                            S::root,       M::hold,        M::hold,          P::none,       &PM::fault},
    {S::setup,               "Setup",          "Setup",                            S::root,       M::setup,       M::setup,         P::none,       &PM::setup},
    {S::tool_calibration,    "ToolCalibration","Setup/ToolCalibration",            S::setup,      M::setup,       M::setup,         P::none,       &PM::tool_calibration},
    {S::cal_collecting,      "Collecting",     "Setup/ToolCalibration/Collecting", S::tool_calibration, M::setup, M::setup,         P::none,       &PM::cal_collecting},
    {S::cal_solved,          "Solved",         "Setup/ToolCalibration/Solved",     S::tool_calibration, M::setup, M::setup,         P::none,       &PM::cal_solved},
    {S::registration,        "Registration",   "Setup/Registration",               S::setup,      M::setup,       M::setup,         P::none,       &PM::registration},
    {S::reg_touching,        "Touching",       "Setup/Registration/Touching",      S::registration, M::setup,     M::setup,         P::none,       &PM::reg_touching},
    {S::reg_solved,          "Solved",         "Setup/Registration/Solved",        S::registration, M::setup,     M::setup,         P::none,       &PM::reg_solved},
    {S::verification,        "Verification",   "Setup/Verification",               S::setup,      M::setup,       M::setup,         P::none,       &PM::verification},
    {S::ver_touching,        "Touching",       "Setup/Verification/Touching",      S::verification, M::setup,     M::setup,         P::none,       &PM::ver_touching},
    {S::verified,            "Verified",       "Setup/Verification/Verified",      S::verification, M::setup,     M::setup,         P::none,       &PM::verified},
};
// clang-format on
}  // namespace detail

/// In id order: kStates[i].id == i + 1.
inline constexpr const auto& kStates = detail::kStateTable;
inline constexpr std::size_t kStateCount = std::size(kStates);

/// The entry of `id`, or nullptr for none and unknown ids (a log from a newer build).
constexpr const StateInfo* state_info(std::uint32_t id) noexcept {
  return id >= 1 && id <= kStateCount ? &kStates[id - 1] : nullptr;
}
constexpr const StateInfo* state_info(StateId id) noexcept { return state_info(static_cast<std::uint32_t>(id)); }
/// The entry of a handler, or nullptr (Hsm::top: the machine not started). A scan of 33
/// pointers: cheap enough for the tick.
constexpr const StateInfo* state_info(State handler) noexcept {
  for (const StateInfo& s : kStates) {
    if (s.handler == handler) return &s;
  }
  return nullptr;
}

/// The telemetry id of a state (0 for Hsm::top).
constexpr std::uint32_t state_id(State s) noexcept {
  const StateInfo* i = state_info(s);
  return i ? static_cast<std::uint32_t>(i->id) : 0;
}
/// The path text of a telemetry id: "none" for 0, "?" for an id this build does not know.
constexpr const char* state_path_of_id(std::uint32_t id) noexcept {
  if (id == 0) return "none";
  const StateInfo* i = state_info(id);
  return i ? i->path : "?";
}
/// What the arm and the Falcon may do in `s` (none before the machine starts).
constexpr MotionMode mode_in(State s, PunctureMode pm) noexcept {
  const StateInfo* i = state_info(s);
  if (!i) return MotionMode::none;
  return pm == PunctureMode::autonomous ? i->mode : i->mode_teleop;
}

// ------------------------------------------------------------------ the table checks itself
namespace detail {
constexpr bool same(const char* a, const char* b) {
  for (; *a && *a == *b; ++a, ++b) {}
  return *a == *b;
}
/// path == parent's path + "/" + name (Root's children start the path), ids in order.
constexpr bool consistent() {
  for (std::size_t k = 0; k < kStateCount; ++k) {
    const StateInfo& s = kStates[k];
    if (static_cast<std::size_t>(s.id) != k + 1) return false;
    if (s.parent == S::none) {
      if (s.id != S::root || !same(s.path, "")) return false;
      continue;
    }
    const StateInfo* p = state_info(s.parent);
    if (!p) return false;
    const char* rest = s.path;
    if (p->id != S::root) {
      for (const char* q = p->path; *q; ++q, ++rest) {
        if (*rest != *q) return false;
      }
      if (*rest++ != '/') return false;
    }
    if (!same(rest, s.name)) return false;
    if (s.phase != P::none && p->phase != P::none && p->phase != s.phase) return false;
  }
  return true;
}
}  // namespace detail
static_assert(detail::consistent(), "kStates: ids in order, each path its parent's path plus its name");

}  // namespace pcnl::fsm
