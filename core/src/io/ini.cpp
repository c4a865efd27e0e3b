#include "capwatch/core/io/ini.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"

#include <algorithm>
#include <fstream>
#include <istream>

namespace capwatch {

namespace {

std::string_view strip_comment(std::string_view line) {
  // A comment starts a line, or follows a blank: "0.117  # link 1" but not "a#b".
  for (std::size_t i = 0; i < line.size(); ++i) {
    if ((line[i] == '#' || line[i] == ';') && (i == 0 || line[i - 1] == ' ' || line[i - 1] == '\t')) {
      return line.substr(0, i);
    }
  }
  return line;
}

}  // namespace

std::string ini_value_problem(const std::string& value) {
  if (value.find_first_of("\r\n") != std::string::npos) {
    return quoted_excerpt(value) + " cannot be written as an INI value: it holds a line break";
  }
  if (trim(value) != value) {
    return quoted_excerpt(value) +
           " cannot be written as an INI value: a blank at its start or end would be trimmed";
  }
  if (strip_comment(value) != value) {
    const std::size_t kept = trim(strip_comment(value)).size();
    return quoted_excerpt(value) +
           " cannot be written as an INI value: a '#' or ';' at its start or after a blank starts "
           "a comment, so it would be read back without its end " +
           quoted_excerpt(std::string_view(value).substr(kept)) + " (rename the file)";
  }
  return {};
}

const std::string& ini_value(const std::string& value, const std::string& field) {
  const std::string problem = ini_value_problem(value);
  if (!problem.empty()) throw InputError(field, problem);
  return value;
}

namespace {

// A section or key name as a message names it: as written when it is short and printable, else
// quoted_excerpt (a field name echoes input too).
std::string name_excerpt(std::string_view name) {
  const bool plain = name.size() <= 80 && std::all_of(name.begin(), name.end(), [](char c) {
                       return c >= 0x20 && c <= 0x7e;
                     });
  return plain ? std::string(name) : quoted_excerpt(name);
}

std::string field_name(const IniSection& s, std::string_view key) {
  return "[" + name_excerpt(s.name) + "] " + name_excerpt(key);
}

}  // namespace

IniFile IniFile::read(const std::string& path) {
  std::ifstream in = open_input_file(path);
  return parse(in, path);
}

IniFile IniFile::parse(std::istream& in, const std::string& source) {
  IniFile file;
  file.source_ = source;
  skip_utf8_bom(in);
  std::string raw;
  long line_no = 0;
  while (read_line(in, raw, source, line_no + 1)) {
    ++line_no;
    check_utf8(raw, source, "", line_no);  // names come from here: no NUL, no stray byte
    const std::string_view line = trim(strip_comment(raw));
    if (line.empty()) continue;
    if (line.front() == '[') {
      if (line.back() != ']' || line.size() < 3) {
        throw InputError(source, line_no, "", "malformed section header " + quoted_excerpt(line));
      }
      file.sections_.push_back({std::string(trim(line.substr(1, line.size() - 2))), line_no, {}});
      continue;
    }
    const auto eq = line.find('=');
    if (eq == std::string_view::npos) {
      throw InputError(source, line_no, "",
                       "expected 'key = value' or '[section]', got " + quoted_excerpt(line));
    }
    const std::string key(trim(line.substr(0, eq)));
    if (key.empty()) throw InputError(source, line_no, "", "missing key before '='");
    if (file.sections_.empty()) {
      throw InputError(source, line_no, name_excerpt(key), "key outside of any [section]");
    }
    IniSection& section = file.sections_.back();
    for (const IniEntry& e : section.entries) {
      if (e.key == key) {
        throw InputError(source, line_no, field_name(section, key),
                         "duplicate key (first on line " + std::to_string(e.line) + ")");
      }
    }
    section.entries.push_back({key, std::string(trim(line.substr(eq + 1))), line_no});
  }
  if (in.bad()) throw InputError(source, line_no, "", "read error");
  return file;
}

void IniFile::require_sections_in(std::initializer_list<std::string_view> allowed) const {
  for (const IniSection& s : sections_) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || s.name == a;
    if (!ok) {
      std::string names;
      for (std::string_view a : allowed) names.append(names.empty() ? "" : ", ").append(a);
      throw InputError(source_, s.line, "[" + name_excerpt(s.name) + "]",
                       "unknown section (expected one of: " + names + ")");
    }
  }
}

const IniEntry* IniSectionView::find(std::string_view key) const {
  for (const IniEntry& e : section_.entries) {
    if (e.key == key) return &e;
  }
  return nullptr;
}

SourceRef IniSectionView::where(std::string_view key) const {
  const IniEntry* e = find(key);
  return {file_.source(), e ? e->line : section_.line, field_name(section_, key)};
}

const std::string& IniSectionView::text(std::string_view key) const {
  const IniEntry* e = find(key);
  if (e == nullptr) {
    throw InputError(file_.source(), section_.line, field_name(section_, key), "missing key");
  }
  if (e->value.empty()) {
    throw InputError(file_.source(), e->line, field_name(section_, key), "empty value");
  }
  return e->value;
}

double IniSectionView::number(std::string_view key) const {
  return parse_double(text(key), where(key));
}

Eigen::Vector3d IniSectionView::vec3(std::string_view key) const {
  const std::vector<double> v = parse_double_list(text(key), where(key), 3);
  return {v[0], v[1], v[2]};
}

std::optional<double> IniSectionView::optional_number(std::string_view key) const {
  if (!has(key)) return std::nullopt;
  return number(key);
}

void IniSectionView::require_keys_in(std::initializer_list<std::string_view> allowed) const {
  for (const IniEntry& e : section_.entries) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || e.key == a;
    if (!ok) {
      std::string names;
      for (std::string_view a : allowed) names.append(names.empty() ? "" : ", ").append(a);
      throw InputError(file_.source(), e.line, field_name(section_, e.key),
                       "unknown key (expected one of: " + names + ")");
    }
  }
}

}  // namespace capwatch
