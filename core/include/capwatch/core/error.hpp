#pragma once
// The one error type of the edges (files, flags). The hot path returns statuses instead.

#include <stdexcept>
#include <string>

namespace capwatch {

/// Bad input from a file or a flag. what() is one line: "<source>:<line>: <field>: <message>", with
/// the parts that do not apply left out. The CLI prints it and exits 2.
class InputError : public std::runtime_error {
 public:
  InputError(std::string source, long line, std::string field, const std::string& message);
  /// For a flag or a value without a file.
  InputError(std::string field, const std::string& message);

  const std::string& source() const { return source_; }
  long line() const { return line_; }
  const std::string& field() const { return field_; }
  /// The message alone, without the source, line and field.
  const std::string& message() const { return message_; }

 private:
  std::string source_;
  long line_ = 0;
  std::string field_;
  std::string message_;
};

/// Asked for a backend that is not registered (or not compiled in).
class UnknownBackend : public InputError {
 public:
  using InputError::InputError;
};

}  // namespace capwatch
