#include "capwatch/core/error.hpp"

namespace capwatch {
namespace {
std::string compose(const std::string& source, long line, const std::string& field,
                    const std::string& message) {
  std::string out;
  if (!source.empty()) {
    out.append(source);
    if (line > 0) out.append(":").append(std::to_string(line));
    out.append(": ");
  }
  if (!field.empty()) out.append(field).append(": ");
  out.append(message);
  return out;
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
