// UTC times of the calibration and registration files (specs/registration.md §1): ISO 8601 to
// the second with a Z, "2026-05-04T09:12:44Z", exactly that shape — no offsets, no fractions,
// no lower-case t or z, no leap second — parsed strictly (month 1–12, the day inside its month
// with the Gregorian leap years, hour 0–23, minute and second 0–59, year 1970–9999) to seconds
// since the Unix epoch, and formatted back. Pure: src/ reads no clock; the caller passes now.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace pcnl::reg {

/// Seconds since 1970-01-01T00:00:00Z, or false (out untouched) for anything but the shape above.
bool parse_utc(std::string_view text, std::int64_t& seconds) noexcept;
/// The same second as "YYYY-MM-DDTHH:MM:SSZ"; `seconds` in [0, 253402300799] (year ≤ 9999),
/// clamped into it.
std::string format_utc(std::int64_t seconds);

}  // namespace pcnl::reg
