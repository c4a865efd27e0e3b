#pragma once
// Strict number parsing for every text format capwatch reads. Each call names where the text came
// from, so that a failure becomes one InputError line with the file, the line and the field.

#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

/// Where a value came from, for error messages.
struct SourceRef {
  std::string source;  ///< file name or "--flag"
  long line = 0;       ///< 1-based; 0 when it does not apply
  std::string field;   ///< column or key name
};

/// The one number syntax, without exceptions (the service's hot path, the URDF scan): the whole of
/// `text` (no blanks) as a double, one optional '+', nan and inf included. Returns "" when it
/// parses, else why not, as the rest of a message: " is not a number", " is out of the range of a
/// double" (a number whose magnitude a double cannot hold, 1e400 or 1e-400).
const char* number_problem(std::string_view text, double& out);

/// Parses the whole of `text` (surrounding blanks allowed) as a double (number_problem's syntax). "nan", "inf" and anything
/// with trailing characters are rejected unless allow_non_finite is set.
double parse_double(std::string_view text, const SourceRef& where, bool allow_non_finite = false);

/// Parses a non-negative integer that fits in long.
long parse_long(std::string_view text, const SourceRef& where);

/// Splits on `sep` without dropping empty fields ("1,,2" gives three fields).
std::vector<std::string_view> split(std::string_view text, char sep);

/// Parses a comma-separated list of doubles; `expected` > 0 demands that many values. Field names in
/// errors are "<where.field>[i]".
std::vector<double> parse_double_list(std::string_view text, const SourceRef& where,
                                      std::size_t expected = 0);

std::string_view trim(std::string_view text);

/// The command line before Boost.Program_options sees it: an argument holding one of that library's
/// message placeholders ("%canonical_option%", any "%name%") is an InputError naming the argument,
/// because Boost 1.74 loops forever substituting a placeholder into an error message that contains
/// it again. Every argv parser (the CLI's parse_options, the experiment's flags) calls this first.
void check_command_line(const std::vector<std::string>& args);

/// The Boost.Program_options style of every argv parser (its command_line_style bits): the default
/// without allow_guessing, so that a flag is spelt in full (Boost would take --back for
/// --backend, and --experiment.nam for --experiment.name).
int command_line_style();

/// A Boost.Program_options error message made fit for one line: the library quotes whole arguments,
/// so the message is cut at 200 characters and escaped like quoted input (quoted_excerpt).
std::string options_error_message(std::string_view message);
/// Throws InputError("options", options_error_message(message)).
[[noreturn]] void throw_options_error(std::string_view message);
/// Throws the InputError of a plain argument where only --flags are taken (every argv parser
/// collects plain arguments into a hidden option and refuses the first by name).
[[noreturn]] void throw_unexpected_argument(const std::string& argument);

}  // namespace capwatch
