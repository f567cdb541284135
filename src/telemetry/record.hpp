// The telemetry log's format: one fixed-size record per control tick, framed so that a reader
// tells a clean end, a torn last record (the process died mid-write) and corruption apart.
//
// File:   header (32 bytes) then records, all little-endian.
//   header: "PCNLLOG\0" · u32 version · u32 record bytes · i64 start time [ns] · u32 flags ·
//           u32 CRC-32 of the preceding 28 bytes
//   record: u32 magic "PCNR" · u32 sequence · payload (kPayloadBytes) · u32 CRC-32 of sequence
//           and payload
// Encoding and decoding are explicit field by field (no struct memcpy, no padding in the file).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace pcnl::telemetry {

inline constexpr std::uint32_t kVersion = 1;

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
};

struct TickRecord {
  std::int64_t t_ns = 0;          ///< tick time [ns] on the controller's clock
  std::uint64_t tick = 0;
  std::uint32_t state = 0;        ///< procedure state id (fsm::ProcedureMachine)
  std::uint32_t interlocks = 0;   ///< latched interlock mask
  std::uint32_t tick_ns = 0;      ///< the previous tick's duration [ns]
  std::uint16_t flags = 0;
  std::uint8_t phase = 0;         ///< 0 none, 1 incision, 2 puncture, 3 navigation, 4 retraction
  std::uint8_t ik_status = 0;     ///< kin::IkStatus of this tick's solve (0 = converged, also when none ran)
  std::array<double, 6> q_measured{}, q_command{};  ///< [rad]
  std::array<double, 3> tip{}, tip_target{};        ///< [m] base frame
  std::array<double, 3> device{};                   ///< [m] Falcon, device frame
  std::array<double, 3> force{};                    ///< [N] guidance, device frame
  double rcm_deviation = 0;   ///< [m] entry point to the shaft line
  double tip_error = 0;       ///< [m] tip to its target
  double path_deviation = 0;  ///< [m] tip to the selected path
  double depth = 0;           ///< [m] insertion depth
};

inline constexpr std::size_t kHeaderBytes = 32;
inline constexpr std::size_t kPayloadBytes = 8 + 8 + 4 + 4 + 4 + 2 + 1 + 1 + 8 * (6 + 6 + 3 + 3 + 3 + 3 + 4);
inline constexpr std::size_t kRecordBytes = 4 + 4 + kPayloadBytes + 4;
inline constexpr std::uint32_t kRecordMagic = 0x524E4350;  // "PCNR" little-endian

std::uint32_t crc32(const std::uint8_t* data, std::size_t n, std::uint32_t crc = 0) noexcept;

void encode_header(std::int64_t start_ns, std::uint8_t* out) noexcept;
/// Encodes one framed record (kRecordBytes) into `out`. No allocation.
void encode(const TickRecord& r, std::uint32_t sequence, std::uint8_t* out) noexcept;

/// What a reader found at the end of a log.
enum class LogEnd : std::uint8_t { clean, torn_tail, corrupt };

struct LogContents {
  std::int64_t start_ns = 0;
  std::vector<TickRecord> records;
  LogEnd end = LogEnd::clean;
  std::string problem;      ///< for torn_tail / corrupt: what and where (byte offset)
  std::size_t good_bytes = 0;
};

/// Reads a whole log. A bad header throws std::runtime_error naming the file and the field; a
/// torn last record or a corrupt record ends the read there (records before it are returned).
LogContents read_log(const std::string& file);
LogContents parse_log(const std::uint8_t* data, std::size_t n, const std::string& name);

/// The CSV header and one row (for pcnl-log).
std::string csv_header();
std::string csv_row(const TickRecord& r);

}  // namespace pcnl::telemetry
