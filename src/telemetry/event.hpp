// The telemetry log's events, beside its tick records: what a person needs to explain a run
// without replaying it — every interlock trip with what it measured and its threshold, every
// state change, the latch cleared, devices up and down with the reason, the machine entering
// Fault, every console command with who sent it and the reply, and the configs and plans the
// box loaded with their hashes. The kinds and fields follow the web console's LiveEvent
// (/work/shared/specs/web-console.md §2: state, trip, latch_cleared, device_up, device_down,
// fault; value, limit and index in SI) so that stream can reuse this record as it is.
//
// An event is fixed-size (kEventBytes framed, a NUL-ended text of at most kEventTextBytes - 1
// characters) so that the tick can hand one over through a ring without allocating. Framing as
// a tick record's, with its own magic "PCNE" and the file's one sequence (record.hpp):
//   u32 magic · u32 sequence · payload · u32 CRC-32 of sequence and payload
//   payload: i64 t_ns · u64 tick · u8 kind · u8 subject · u16 reserved (0) · i32 index ·
//            u32 from · u32 to · f64 value · f64 limit · u64 hash · text (kEventTextBytes)
// What the fields hold, per kind:
//   state          from, to: the state ids (record.hpp's table); text "A -> B"
//   trip           subject: the safety::Interlock; value, limit [SI: s, rad, rad/s, m, N] and
//                  index (joint, region, axis; -1) of safety::TripInfo; text safety::describe's
//                  line in the units people read ("heartbeat_arm: newest sample 127.0 ms old,
//                  limit 25.0 ms")
//   latch_cleared  from: the interlock mask that was latched
//   device_up/down subject: hal::DeviceId (0 haptic, 1 arm, 2 safety node); text: the reason
//   fault          to: the Fault state's id, from: the latched mask; text: what latched
//   command        text: "<who>: <command> -> <reply>" (who: "uid U pid P" of the socket's
//                  peer, or "script")
//   config, plan   hash: FNV-1a 64 of the file's bytes (the hash family the project already
//                  uses for scenarios and demonstrations, src/plan/scenario.hpp); text:
//                  "<role> <file>"
//   lost           value: how many events the ring had to drop (full) before this one
//   setup          (appended: 10) a Setup step (specs/registration.md §5): subject: SetupAction
//                  (0 pose, 1 pose dropped, 2 calibration solve, 3 touch, 4 touch dropped,
//                  5 registration solve, 6 verify, 7 save, 8 use, 9 invalidate, 10 suspect, 11 axis_start, 12 axis_pose, 13 axis, 14 pivot_mode: index 1 on, 0 off);
//                  value: the figure in m (residual RMS, FRE, check error; 0 when none); index:
//                  the pose or fiducial (-1); hash: the file's (save, use); text: the reply
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace pcnl::telemetry {

enum class EventKind : std::uint8_t { state, trip, latch_cleared, device_up, device_down, fault, command, config, plan, lost, setup };
inline constexpr int kEventKindCount = 11;
/// EventRecord::subject of a setup event.
enum class SetupAction : std::uint8_t { pose, pose_dropped, calibration, touch, touch_dropped, registration, verify, save, use, invalidate, suspect,
                                      axis_start, axis_pose, axis, pivot_mode };
const char* setup_action_name(std::uint8_t a) noexcept;
/// "state", "trip", "latch_cleared", … ("?" beyond lost).
const char* event_kind_name(std::uint8_t kind) noexcept;

inline constexpr std::size_t kEventTextBytes = 200;

struct EventRecord {
  std::int64_t t_ns = 0;  ///< on the controller's clock, as TickRecord::t_ns
  std::uint64_t tick = 0;
  EventKind kind = EventKind::state;
  std::uint8_t subject = 0;  ///< trip: the interlock; device_*: the device
  std::int32_t index = -1;   ///< trip: TripInfo::index
  std::uint32_t from = 0, to = 0;
  double value = 0, limit = 0;  ///< trip: SI; lost: the count
  std::uint64_t hash = 0;       ///< config, plan
  std::array<char, kEventTextBytes> text{};

  /// Sets the text (printf-style, truncated to fit, always NUL-ended). No allocation.
  void say(const char* fmt, ...) noexcept __attribute__((format(printf, 2, 3)));
};

inline constexpr std::size_t kEventPayloadBytes = 8 + 8 + 1 + 1 + 2 + 4 + 4 + 4 + 8 + 8 + 8 + kEventTextBytes;
inline constexpr std::size_t kEventBytes = 4 + 4 + kEventPayloadBytes + 4;
inline constexpr std::uint32_t kEventMagic = 0x454E4350;  // "PCNE" little-endian

/// Encodes one framed event (kEventBytes) into `out`. No allocation.
void encode(const EventRecord& e, std::uint32_t sequence, std::uint8_t* out) noexcept;
/// Decodes a framed event's payload (at `payload`, kEventPayloadBytes); the text is NUL-ended
/// whatever the bytes held.
EventRecord decode_event(const std::uint8_t* payload) noexcept;

/// FNV-1a 64 of a file's bytes; throws std::runtime_error naming the file if it cannot be read.
std::uint64_t file_hash(const std::string& file);
/// 16 lower-case hex digits.
std::string hash_text(std::uint64_t h);

/// The one line a person reads: "trip estop_chain: e-stop chain open" (no time).
std::string event_text(const EventRecord& e);
/// One JSON object, SI with the unit in the key: t_s (from `start_ns`), tick, kind, text, and per
/// kind interlock/value_si/limit_si/index, device, from/to (state paths from `names`), hash.
using EventStateNames = const char* (*)(std::uint32_t state_id) noexcept;
std::string event_json(const EventRecord& e, std::int64_t start_ns, EventStateNames names);

}  // namespace pcnl::telemetry
