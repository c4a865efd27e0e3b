#include "capwatch/core/error.hpp"

#include "capwatch/core/format.hpp"

#include <sstream>

namespace capwatch {
namespace {
// A file name or field of absurd length (a 100 KB --config argument) is input too: cut it.
constexpr std::size_t kLongestName = 200;
std::string name_part(const std::string& name) {
  return name.size() > kLongestName ? quoted_excerpt(name) : name;
}

std::string compose(const std::string& source_text, long line, const std::string& field_text,
                    const std::string& message) {
  const std::string source = name_part(source_text), field = name_part(field_text);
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
      field_(std::move(field)),
      message_(message) {}

InputError::InputError(std::string field, const std::string& message)
    : InputError(std::string{}, 0, std::move(field), message) {}

}  // namespace capwatch
