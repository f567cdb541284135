// pcnld's status, read from the `status` reply ("ok " and one line of JSON) and printed for an
// operator: the full view (state, why the next step is blocked, latched interlocks with what
// tripped them, a device
// table, the live figures) and a one-line live view for `watch`.
//
// Reading is strict about the documented fields: each must be there with its type (a number may
// be null, meaning unknown); a member the daemon adds later is ignored. Every problem names the
// field ("devices.arm.age_ms") and what was expected. Pure functions: no I/O.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace pcnl::step {

struct DeviceStatus {
  std::string name;              ///< e.g. "haptic", "arm", "safety_node"
  std::string lifecycle;         ///< e.g. "active"
  std::string read;              ///< the last read() status, e.g. "ok"
  std::optional<double> age_ms;  ///< [ms] age of the latest sample; nullopt: unknown
  std::string error;
  std::string recovery;  ///< what its recovery is doing ("reconnecting …: attempt 3"); "" idle or an older pcnld
  /// The device's boolean members besides those above (clutch, estop_ok, pedal, …), in order.
  std::vector<std::pair<std::string, bool>> flags;
};

struct Status {
  std::string state;  ///< the state path, e.g. "Procedure/Navigation/Teleop"
  std::string mode, phase;
  std::string why_not;    ///< why `step` would not advance; "" when it would
  std::string next_step;  ///< what `step` does from here; "" when nothing
  std::vector<std::string> latched;
  /// Each latched interlock's line with what it measured and its limit ("heartbeat_arm: newest
  /// sample 127.0 ms old, limit 25.0 ms"): latched_detail[].text; empty from an older pcnld.
  std::vector<std::string> latched_detail;
  std::optional<std::int64_t> trips, ticks, selected_path, completed;
  std::optional<double> t_s;  ///< [s] controller time
  std::string puncture_mode;
  bool recording = false;
  std::vector<DeviceStatus> devices;  ///< in the reply's order
  struct Live {
    std::optional<double> tip_error_mm, rcm_deviation_mm, guidance_force_n, depth_mm, path_deviation_mm;
  } live;
  /// Setup's figures (specs/registration.md §7: points held, residual/FRE, predicted TRE, guard);
  /// `present` false from an older pcnld.
  struct Setup {
    bool present = false, calibrated = false, solved = false, verified = false, still = false;
    std::optional<std::int64_t> poses, fit_touched;
    std::optional<double> residual_rms_mm, fre_rms_mm, predicted_tre_mm, check_error_mm;
  } setup;
  struct Loop {
    std::optional<std::int64_t> overruns, log_dropped;
    std::optional<double> tick_us_max;  ///< [us]
  } loop;
};

struct StatusResult {
  bool ok = false;
  Status status;
  std::string error;     ///< when !ok: the reply itself when it was "refused: …"/"error: …", else what was malformed
  bool refused = false;  ///< the daemon answered "refused: …" or "error: …" (not a malformed reply)
};

/// Reads one reply line to `status`. Errors: a refused/error reply (`refused` set, `error` the
/// reply), "malformed status reply: …" naming the JSON column or the field.
StatusResult parse_status_reply(std::string_view reply);
/// Reads the JSON document alone; errors name the column or the field.
StatusResult parse_status_json(std::string_view json);

struct FormatOptions {
  bool color = false;  ///< ANSI emphasis (only for a terminal)
};

/// The full view, several lines, each ending in '\n'.
std::string format_status(const Status& s, const FormatOptions& opt);
/// One line (no '\n'): time, state, live figures, and what blocks the next step.
std::string format_live_line(const Status& s);
/// A number with `decimals` digits, or "-" when unknown.
std::string figure(const std::optional<double>& v, int decimals);

}  // namespace pcnl::step
