#pragma once
// Number formatting shared by every output: full double precision, fixed spellings for non-finite.

#include <Eigen/Core>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace capwatch {

/// "%.17g", with "nan", "inf" and "-inf" spelled that way (printf may write "-nan").
std::string format_double(double v);
/// A JSON number with "%.17g". JSON has no NaN or infinity: NaN (no value) becomes null, and an
/// infinity (a singular pair's condition number, say) becomes 1e999 or -1e999, a number JSON's
/// grammar allows and that Python's json and JavaScript's JSON.parse read as +/-Infinity, so that
/// "infinite" is not read as "not computed".
std::string json_number(double v);
/// A JSON array of three numbers.
std::string json_vec3(const Eigen::Vector3d& v);
/// Appends the UTF-8 bytes of a Unicode code point (at most U+10FFFF, no surrogate: the caller's
/// check) to `out`.
void append_utf8(std::string& out, std::uint32_t code_point);
/// A JSON string literal with the characters JSON requires escaped.
std::string json_string(const std::string& s);
/// json_number of the value, null without one.
std::string json_optional(const std::optional<double>& v);
/// true, false, or null without a value (a flag that is not known).
std::string json_flag(const std::optional<bool>& v);
/// json_string of s, null for an empty one.
std::string json_string_or_null(const std::string& s);

/// Input text as an error message may quote it: one line of printable ASCII. Bytes outside 0x20..0x7e
/// are written as \xHH (so a NUL, a newline or binary garbage cannot cut or split the message), and
/// text longer than max_chars is cut there with "..." and the total length appended.
/// Every error that echoes input goes through this.
std::string quoted_excerpt(std::string_view text, std::size_t max_chars = 80);

/// The same escaping without the cut, for messages composed of several parts: the one-line
/// guarantee of InputError.
std::string escape_nonprintable(std::string_view text);

}  // namespace capwatch
