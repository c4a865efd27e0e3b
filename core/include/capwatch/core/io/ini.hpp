#pragma once
// The small INI dialect of capwatch's model, capsule and cell files. Strict on purpose: an unknown
// section or key, a duplicate key or a line that is neither is an error naming file, line and field,
// because a silently ignored typo in a radius or a base pose is a wrong safety margin.

#include "capwatch/core/parse.hpp"

#include <Eigen/Core>

#include <initializer_list>
#include <iosfwd>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

struct IniEntry {
  std::string key;
  std::string value;  ///< trimmed, inline comment removed
  long line = 0;
};

/// One [section]; sections may repeat ([robot] in a cell, [joint] in a DH model) and keep file order.
struct IniSection {
  std::string name;
  long line = 0;  ///< line of the [name] header
  std::vector<IniEntry> entries;
};

/// Syntax: `[name]` headers, `key = value` lines, blank lines, comments starting with '#' or ';'
/// (also after a value, when preceded by a blank). Keys before the first header are an error.
class IniFile {
 public:
  /// Throws InputError when the file cannot be read or a line is malformed.
  static IniFile read(const std::string& path);
  static IniFile parse(std::istream& in, const std::string& source);

  const std::string& source() const { return source_; }
  const std::vector<IniSection>& sections() const { return sections_; }
  /// Throws InputError naming the first section whose name is not in `allowed`.
  void require_sections_in(std::initializer_list<std::string_view> allowed) const;

 private:
  std::string source_;
  std::vector<IniSection> sections_;
};

/// Typed, checked access to the keys of one section. Field names in errors are "[section] key".
class IniSectionView {
 public:
  IniSectionView(const IniFile& file, const IniSection& section) : file_(file), section_(section) {}

  const IniEntry* find(std::string_view key) const;
  bool has(std::string_view key) const { return find(key) != nullptr; }
  /// Where a key is (or, if absent, the section header), for errors about its value.
  SourceRef where(std::string_view key) const;

  /// Required values: throw InputError when the key is missing or its value is malformed.
  const std::string& text(std::string_view key) const;
  double number(std::string_view key) const;
  Eigen::Vector3d vec3(std::string_view key) const;
  std::optional<double> optional_number(std::string_view key) const;

  /// Throws InputError naming the first key not in `allowed`.
  void require_keys_in(std::initializer_list<std::string_view> allowed) const;

  const IniSection& section() const { return section_; }
  const std::string& source() const { return file_.source(); }

 private:
  const IniFile& file_;
  const IniSection& section_;
};

/// `value` as the value of an INI line that capwatch writes, when IniFile reads it back as exactly
/// `value`; else throws InputError(field) saying why: a line break, a blank at either end (trimmed
/// on reading), or a '#' or ';' at the start or after a blank (a comment on reading: a model path
/// "robot.urdf #2" would be read back as "robot.urdf", another file).
const std::string& ini_value(const std::string& value, const std::string& field);
/// Why ini_value would refuse `value`; empty when it would not.
std::string ini_value_problem(const std::string& value);

}  // namespace capwatch
