// A small, strict JSON reader (RFC 8259) for pcnld's status replies: objects, arrays, strings
// with every escape (\uXXXX with surrogate pairs, to UTF-8), numbers, true, false, null. Strict
// means: one value and nothing after it but whitespace; no trailing commas, comments, leading
// zeros, NaN or Infinity; no raw control characters or invalid UTF-8 in strings; no duplicate
// keys (which one would win is unspecified, so neither is taken); at most kMaxDepth levels of
// nesting (the recursion is bounded). A bad document gets one error naming the column, what was
// expected and what was found, with an excerpt around it.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace pcnl::step {

class JsonValue {
 public:
  enum class Kind : std::uint8_t { null, boolean, number, string, array, object };
  Kind kind = Kind::null;
  bool boolean = false;
  double number = 0.0;
  std::string text;               ///< a string's decoded text (UTF-8)
  std::vector<JsonValue> items;   ///< an array's items, or an object's member values
  std::vector<std::string> keys;  ///< an object's member keys, parallel to items, in document order

  bool is(Kind k) const { return kind == k; }
  /// An object's member, or nullptr when there is none (or this is not an object).
  const JsonValue* get(std::string_view key) const;
};

/// "null", "a boolean", "a number", "a string", "an array", "an object".
const char* describe(JsonValue::Kind k);

inline constexpr int kMaxDepth = 32;

struct JsonResult {
  bool ok = false;
  JsonValue value;
  std::string error;  ///< when !ok, e.g. "column 12: expected ':' after the key "mode", found ','  near …"
};

JsonResult parse_json(std::string_view text);

}  // namespace pcnl::step
