#include "capwatch/core/parse.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"

#include <boost/program_options/cmdline.hpp>

#include <charconv>
#include <cmath>
#include <string>

namespace capwatch {

std::string_view trim(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string_view::npos) return {};
  const auto last = text.find_last_not_of(" \t\r\n");
  return text.substr(first, last - first + 1);
}

const char* number_problem(std::string_view text, double& out) {
  const char* begin = text.data();
  const char* end = begin + text.size();
  if (begin != end && *begin == '+') {  // from_chars rejects a leading '+', people write it
    ++begin;
    // "+-2.9" is no number ("+" then from_chars' own sign).
    if (begin != end && (*begin == '+' || *begin == '-')) return " is not a number";
  }
  const auto [ptr, ec] = std::from_chars(begin, end, out);
  if (begin == end || ptr != end) return " is not a number";
  if (ec == std::errc::result_out_of_range) return " is out of the range of a double";
  return ec == std::errc{} ? "" : " is not a number";
}

double parse_double(std::string_view text, const SourceRef& where, bool allow_non_finite) {
  const std::string_view t = trim(text);
  if (t.empty()) throw InputError(where.source, where.line, where.field, "empty value");
  double value = 0.0;
  if (const char* why = number_problem(t, value); *why != '\0') {
    throw InputError(where.source, where.line, where.field, quoted_excerpt(t) + why);
  }
  if (!allow_non_finite && !std::isfinite(value)) {
    throw InputError(where.source, where.line, where.field,
                     quoted_excerpt(t) + " is not finite");
  }
  return value;
}

long parse_long(std::string_view text, const SourceRef& where) {
  const std::string_view t = trim(text);
  long value = 0;
  const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  if (t.empty() || ec != std::errc{} || ptr != t.data() + t.size() || value < 0) {
    throw InputError(where.source, where.line, where.field,
                     quoted_excerpt(t) + " is not a non-negative integer");
  }
  return value;
}

std::vector<std::string_view> split(std::string_view text, char sep) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const auto pos = text.find(sep, start);
    if (pos == std::string_view::npos) {
      out.push_back(text.substr(start));
      return out;
    }
    out.push_back(text.substr(start, pos - start));
    start = pos + 1;
  }
}

std::vector<double> parse_double_list(std::string_view text, const SourceRef& where,
                                      std::size_t expected) {
  const auto fields = split(text, ',');
  if (expected > 0 && fields.size() != expected) {
    throw InputError(where.source, where.line, where.field,
                     "expected " + std::to_string(expected) + " comma-separated values, got " +
                         std::to_string(fields.size()));
  }
  std::vector<double> out;
  out.reserve(fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    SourceRef w = where;
    w.field += "[" + std::to_string(i) + "]";
    out.push_back(parse_double(fields[i], w));
  }
  return out;
}

namespace {
/// True when text holds "%name%" with name of lower-case letters and '_' (Boost's placeholders).
bool holds_placeholder(std::string_view text) {
  for (std::size_t open = text.find('%'); open != std::string_view::npos;
       open = text.find('%', open + 1)) {
    std::size_t i = open + 1;
    while (i < text.size() && ((text[i] >= 'a' && text[i] <= 'z') || text[i] == '_')) ++i;
    if (i > open + 1 && i < text.size() && text[i] == '%') return true;
  }
  return false;
}
}  // namespace

void check_command_line(const std::vector<std::string>& args) {
  for (const std::string& a : args) {
    if (holds_placeholder(a)) {
      throw InputError("options", "the argument " + quoted_excerpt(a) +
                                      " holds '%name%', which capwatch does not accept in arguments");
    }
  }
}

std::string options_error_message(std::string_view message) {
  constexpr std::size_t kMaxChars = 200;
  std::string m = escape_nonprintable(message.substr(0, kMaxChars));
  if (message.size() > kMaxChars) m += "... (" + std::to_string(message.size()) + " bytes)";
  return m;
}

int command_line_style() {
  namespace style = boost::program_options::command_line_style;
  return style::default_style & ~style::allow_guessing;
}

void throw_unexpected_argument(const std::string& argument) {
  throw InputError("options", "unexpected argument " + quoted_excerpt(argument) +
                                  " (every value belongs to a --flag)");
}

void throw_options_error(std::string_view message) {
  throw InputError("options", options_error_message(message));
}

}  // namespace capwatch
