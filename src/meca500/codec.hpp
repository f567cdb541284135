// The Meca500 TCP text protocol's framing and messages (specs/meca500-protocol.md §1.2, §2):
// NUL-terminated frames (newline also ends a command), commands `[-]Name[(a1, a2, ...)]`,
// replies `[code][payload]`, the number formats each direction requires, and the values both
// sides of the wire share (joint sextuples, the [2007] status flags). Pure: no sockets, no
// allocation after construction in the splitter (fixed buffer), no exceptions.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace pcnl::meca500 {

inline constexpr std::size_t kMaxFrame = 1024;  ///< longer frames are refused ([3003])
inline constexpr int kMaxArgs = 16;

using Joints6 = std::array<double, 6>;  ///< [deg] or [deg/s]

/// The seven flags of [2007]: what the robot reports and what the client reads back.
struct StatusFlags {
  bool activated = false, homed = false, sim = false, error = false, paused = false, eob = true, eom = true;
  bool operator==(const StatusFlags&) const = default;
};

/// Splits a byte stream into frames. Feed whatever recv() returned; take frames until none.
class FrameSplitter {
 public:
  enum class Status : std::uint8_t { frame, need_more, too_long, non_ascii };
  /// `newline_ends` also splits on '\n' (robot side: commands may end with a newline).
  explicit FrameSplitter(bool newline_ends) : newline_ends_(newline_ends) {}

  /// Appends bytes; returns how many were consumed (all, unless the buffer is full: then feed
  /// the rest after taking frames).
  std::size_t feed(const char* data, std::size_t n) noexcept;
  /// The next complete frame (without its terminator). too_long / non_ascii report a frame
  /// that was dropped (its bytes discarded up to the next terminator).
  Status next(std::string_view& frame) noexcept;
  std::size_t buffered() const { return len_ - pos_; }

 private:
  bool newline_ends_;
  std::array<char, 2 * kMaxFrame> buf_{};
  std::size_t pos_ = 0, len_ = 0;
  bool discarding_ = false;  // inside a too-long frame, until its terminator
  bool bad_char_ = false;
};

/// How one comma-separated argument parsed: a finite number, or why it is not one. The robot
/// side answers each of the others with [1003] where a number is due.
enum class ArgStatus : std::uint8_t {
  number,        ///< finite, in `args`
  empty,         ///< nothing between the commas
  not_a_number,  ///< "abc", "1x", "0x10"
  non_finite,    ///< nan, inf, infinity (either sign)
  overflow       ///< a literal beyond the double range, e.g. 1e400 (or below it, 1e-400)
};

/// A parsed command. The name is lower-cased; each argument is classified and kept as a number
/// when it is one, and the raw text between the parentheses is kept (LogTrace carries free text).
struct Command {
  std::array<char, 48> name{};  ///< lower case, NUL-terminated
  bool silent = false;          ///< had the `-` prefix
  bool has_parens = false;
  int argc = 0;  ///< arguments seen, at most kMaxArgs (`too_many` says there were more)
  std::array<double, kMaxArgs> args{};
  std::array<ArgStatus, kMaxArgs> arg_status{};
  bool too_many = false;      ///< more than kMaxArgs arguments
  bool args_ok = true;        ///< every argument was a finite number (else: [1003] where numbers are due)
  std::string_view raw_args;  ///< between the first '(' and the last ')', into the frame
  bool is(std::string_view lower_name) const { return std::string_view(name.data()) == lower_name; }
  /// The text of argument i (0-based), trimmed; empty beyond the last one.
  std::string_view arg_text(int i) const noexcept;
};

enum class ParseStatus : std::uint8_t { ok, empty, syntax };
/// Parses one command frame ("ActivateRobot", "-MoveJoints(1, 2e-3, ...)"). `empty` for an
/// empty frame (ignored by the robot); `syntax` for a missing ')' or a bad name.
ParseStatus parse_command(std::string_view frame, Command& out) noexcept;

/// Parses one robot frame "[code][payload]" (payload: after the second '[' up to the last ']').
bool parse_reply(std::string_view frame, int& code, std::string_view& payload) noexcept;

/// Parses comma-separated numbers of a payload into out (up to max); returns the count, or -1
/// on a malformed token.
int parse_numbers(std::string_view payload, double* out, int max) noexcept;

/// "[code][payload]\0" appended to `out`.
void append_reply(std::string& out, int code, std::string_view payload);
/// Robot-side float format: fixed, six decimals, never exponent or inf (non-finite → 0).
void append_fixed(std::string& out, double v);
/// Client-side command "Name(a1,...,an)\0" with %.6f arguments (never locale-dependent).
std::string format_command(std::string_view name, const double* args, int n);

}  // namespace pcnl::meca500
