// UTC times of the calibration and registration files (specs/registration.md §1): ISO 8601 to
// the second with a Z, "2026-05-04T09:12:44Z", exactly that shape — no offsets, no fractions,
// no lower-case t or z, no leap second — parsed strictly (month 1–12, the day inside its month
// with the Gregorian leap years, hour 0–23, minute and second 0–59, year 1970–9999) to seconds
// since the Unix epoch, and formatted back; and the files' reading of such a time at a key
// (refused at file:line:col naming the key, what was expected and the text found), with the
// refusal of one later than now plus kClockSkew. Pure: src/ reads no clock; the caller passes now.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace pcnl::config {
class TomlTable;
}

namespace pcnl::reg {

/// [s] how far a file's time may lie after now (clocks of two machines disagree a little).
inline constexpr std::int64_t kClockSkew = 300;

/// Seconds since 1970-01-01T00:00:00Z, or false (out untouched) for anything but the shape above.
bool parse_utc(std::string_view text, std::int64_t& seconds) noexcept;
/// The same second as "YYYY-MM-DDTHH:MM:SSZ"; `seconds` in [0, 253402300799] (year ≤ 9999),
/// clamped into it.
std::string format_utc(std::int64_t seconds);

/// The string at `key` of `t` as a UTC time (parse_utc) into `seconds`; otherwise throws
/// config::ConfigError at the key: `expected an ISO 8601 UTC time YYYY-MM-DDThh:mm:ssZ, found "…"`.
std::string read_utc(config::TomlTable& t, std::string_view key, std::int64_t& seconds);
/// Throws config::ConfigError at `key` when `seconds` lies more than kClockSkew after `now_s`
/// (null: no clock given, nothing checked): the time, now, and "is the clock right?".
void refuse_future(const config::TomlTable& t, std::string_view key, std::int64_t seconds, const std::int64_t* now_s);

}  // namespace pcnl::reg
