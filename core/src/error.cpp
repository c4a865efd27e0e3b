#include "capwatch/core/error.hpp"

#include "capwatch/core/format.hpp"

#include <sstream>

namespace capwatch {
namespace {
std::string compose(const std::string& source, long line, const std::string& field,
                    const std::string& message) {
  // A stream, not string concatenation: GCC 12 reports a false -Wrestrict on the inlined appends.
  std::ostringstream out;
  if (!source.empty()) {
    out << source;
    if (line > 0) out << ':' << line;
    out << ": ";
  }
  if (!field.empty()) out << field << ": ";
  out << message;
  // One line whatever the parts hold: a file name or a message with a control byte is escaped.
  return escape_nonprintable(out.str());
}
}  // namespace

InputError::InputError(std::string source, long line, std::string field, const std::string& message)
    : std::runtime_error(compose(source, line, field, message)),
      source_(std::move(source)),
      line_(line),
      field_(std::move(field)) {}

InputError::InputError(std::string field, const std::string& message)
    : InputError(std::string{}, 0, std::move(field), message) {}

}  // namespace capwatch
