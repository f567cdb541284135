// The telemetry log's format: one fixed-size record per control tick, and between them the
// events (src/telemetry/event.hpp: trips, state changes, commands, devices, configs), framed so
// that a reader tells a clean end, a torn last record (the process died mid-write) and
// corruption apart.
//
// File:   header (32 bytes) then records, all little-endian.
//   header: "PCNLLOG\0" · u32 version · u32 record bytes · i64 start time [ns] · u32 event
//           bytes (version 2; 0 in version 1, where the field was unused flags) · u32 CRC-32
//           of the preceding 28 bytes
//   record: u32 magic "PCNR" · u32 sequence · payload (kPayloadBytes) · u32 CRC-32 of sequence
//           and payload
//   event:  u32 magic "PCNE" · u32 sequence · payload (kEventPayloadBytes) · u32 CRC-32
//           (version 2 only). Records and events share one sequence, in the order written.
// Versions: 1 ticks only (read as they are, with no events), 2 ticks and events. A reader
// refuses a newer version by its number.
// Encoding and decoding are explicit field by field (no struct memcpy, no padding in the file).
//
// What the numbers of a record mean is part of the format, so that old logs read the same:
//   state       the procedure state's id. Their one table is fsm/states.hpp (src/ does not see
//               fsm/; a reader gets the names from it, as pcnl-log does through StateNames), and
//               test/fsm/test_states.cpp pins every id to its path:
//                  0 none (machine not started)         8 Procedure/Navigation/Aligning
//                  1 Boot/Connecting                    9 Procedure/Navigation/Teleop
//                  2 Standby                           10 Procedure/Retraction/Withdrawing
//                  3 Procedure/Incision/Approach       11 Procedure/Retraction/Complete
//                  4 Procedure/Incision/AwaitIncision  12 Paused
//                  5 Procedure/Puncture/Aligning       13 Fault/SafeHold
//                  6 Procedure/Puncture/Inserting      14 Fault/ControlledStop
//                  7 Procedure/Puncture/AtCalyx        15 Fault/EStop
//                 16 Boot; 17..23 the composite states Root, Procedure, Incision, Puncture,
//                 Navigation, Retraction, Fault (never the active leaf)
//                 24 Setup, 25 Setup/ToolCalibration, 26 …/Collecting, 27 …/Solved,
//                 28 Setup/Registration, 29 …/Touching, 30 …/Solved, 31 Setup/Verification,
//                 32 …/Touching, 33 …/Verified (appended by issue 19; 26, 27, 29, 30, 32, 33 leaves)
//   interlocks  bit k = safety::Interlock k (src/safety/interlock.hpp, names by safety::name:
//               bit 0 estop_chain … bit 15 non_finite); pinned by test/unit/test_telemetry.cpp
//   phase       Phase below (0 none … 4 retraction)
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "src/telemetry/event.hpp"

namespace pcnl::telemetry {

inline constexpr std::uint32_t kVersion = 2;
inline constexpr std::uint32_t kOldestVersion = 1;  ///< the oldest a reader still reads

/// TickRecord::phase: the procedure phase the state belongs to.
enum class Phase : std::uint8_t { none, incision, puncture, navigation, retraction };
inline constexpr int kPhaseCount = 5;
/// "none", "incision", … ("?" beyond retraction).
const char* phase_name(std::uint8_t phase) noexcept;

/// The names of the interlocks set in a TickRecord::interlocks mask, joined by `sep`
/// ("estop_chain|safety_node_fault"); "" for none.
std::string interlock_names(std::uint32_t mask, const char* sep = "|");

/// Flag bits of TickRecord::flags.
enum Flag : std::uint16_t {
  kPedal = 1 << 0,       ///< enable pedal pressed
  kEstop = 1 << 1,       ///< e-stop chain open
  kClutch = 1 << 2,      ///< teleoperation clutch engaged (tool follows the Falcon)
  kRecording = 1 << 3,   ///< a demonstration is being recorded
  kFault = 1 << 4,       ///< the machine is in Fault
  kInside = 1 << 5,      ///< the tool is through the entry point
  kAutonomous = 1 << 6,  ///< the puncture runs along the path by itself
  kGuidance = 1 << 7,    ///< the guidance field is rendered
  kFatal = 1 << 8,       ///< the fatal path's last record (fsm/fatal_path.hpp): tick_ns holds the cause
};
/// The cause a kFatal record carries in its tick_ns: a signal's number (SIGSEGV = 11 …), or
/// kFatalAssertion + the failed assertion's id.
inline constexpr std::uint32_t kFatalAssertion = 1000;

struct TickRecord {
  std::int64_t t_ns = 0;  ///< tick time [ns] on the controller's clock
  std::uint64_t tick = 0;
  std::uint32_t state = 0;       ///< procedure state id (fsm/states.hpp; listed above)
  std::uint32_t interlocks = 0;  ///< latched interlock mask (bit k: safety::Interlock k)
  std::uint32_t tick_ns = 0;     ///< the previous tick's duration [ns]
  std::uint16_t flags = 0;
  std::uint8_t phase = 0;                           ///< Phase: 0 none, 1 incision, 2 puncture, 3 navigation, 4 retraction
  std::uint8_t ik_status = 0;                       ///< kin::IkStatus of this tick's solve (0 = converged, also when none ran)
  std::array<double, 6> q_measured{}, q_command{};  ///< [rad]
  std::array<double, 3> tip{}, tip_target{};        ///< [m] base frame
  std::array<double, 3> device{};                   ///< [m] Falcon, device frame
  std::array<double, 3> force{};                    ///< [N] guidance, device frame
  double rcm_deviation = 0;                         ///< [m] entry point to the shaft line
  double tip_error = 0;                             ///< [m] tip to its target
  double path_deviation = 0;                        ///< [m] tip to the selected path
  double depth = 0;                                 ///< [m] insertion depth
};

inline constexpr std::size_t kHeaderBytes = 32;
inline constexpr std::size_t kPayloadBytes = 8 + 8 + 4 + 4 + 4 + 2 + 1 + 1 + 8 * (6 + 6 + 3 + 3 + 3 + 3 + 4);
inline constexpr std::size_t kRecordBytes = 4 + 4 + kPayloadBytes + 4;
inline constexpr std::uint32_t kRecordMagic = 0x524E4350;  // "PCNR" little-endian

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0) noexcept;

/// `version` other than kVersion: only for tests writing an older log (version 1: no events).
void encode_header(std::int64_t start_ns, std::uint8_t* out, std::uint32_t version = kVersion) noexcept;
/// Encodes one framed record (kRecordBytes) into `out`. No allocation.
void encode(const TickRecord& r, std::uint32_t sequence, std::uint8_t* out) noexcept;

/// What a reader found at the end of a log.
enum class LogEnd : std::uint8_t { clean, torn_tail, corrupt };

struct LogContents {
  std::int64_t start_ns = 0;
  std::uint32_t version = kVersion;
  std::vector<TickRecord> records;
  std::vector<EventRecord> events;  ///< in the order written (none in a version 1 log)
  LogEnd end = LogEnd::clean;
  std::string problem;  ///< for torn_tail / corrupt: what and where (byte offset)
  std::size_t good_bytes = 0;
};

/// Reads a whole log. A bad header (or a version newer than kVersion, named) throws
/// std::runtime_error naming the file and the field; a torn last record or a corrupt record or
/// event ends the read there (what came before it is returned), `problem` naming its byte.
LogContents read_log(const std::string& file);
LogContents parse_log(const std::uint8_t* data, std::size_t n, const std::string& name);

/// A state id's path text ("Procedure/Navigation/Teleop"): fsm::state_path_of_id, passed in by
/// the reader because src/ does not see fsm/.
using StateNames = const char* (*)(std::uint32_t state_id) noexcept;

/// The CSV header and one row (for pcnl-log). What a person reads is a name: `state` is the
/// state's path (from `names`), `phase` its name, `interlocks` the latched ones' names joined
/// by '|' (empty for none). The numbers stay at the end for programs: `state_id`,
/// `interlock_mask`. The figures are SI (tick_us in µs), each column naming its unit
/// (`q1_rad`, `qc1_rad`, `tip_x_m`, `target_x_m`, `device_x_m`, `f_x_n`, `depth_m`, ...).
std::string csv_header();
std::string csv_row(const TickRecord& r, StateNames names);

}  // namespace pcnl::telemetry
