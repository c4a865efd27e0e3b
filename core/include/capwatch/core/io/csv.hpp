#pragma once
// The one CSV reader of capwatch's own files (pairs, trajectories, candidate pairs, results): plain
// comma-separated fields without quoting (no field of ours holds a comma), one record per line.

#include <fstream>
#include <iosfwd>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace capwatch {

/// Reads records one line at a time: blank lines are skipped, and so are lines starting with '#'
/// when `comments` is set; each field is trimmed of blanks. Errors name the source and line.
class CsvReader {
 public:
  /// Opens a file; throws InputError(path, "cannot open file").
  explicit CsvReader(const std::string& path, bool comments = false);
  /// Reads from a stream that outlives the reader; `source` names it in errors.
  CsvReader(std::istream& in, std::string source, bool comments = false);

  /// Advances to the next record; false at the end of the input.
  bool next();
  /// The current record: its 1-based line number, its trimmed text and its trimmed fields.
  long line() const { return line_no_; }
  std::string_view text() const { return text_; }
  const std::vector<std::string_view>& fields() const { return fields_; }
  const std::string& source() const { return source_; }

 private:
  std::unique_ptr<std::ifstream> file_;
  std::istream* in_;
  std::string source_;
  bool comments_;
  std::string raw_;
  std::string_view text_;
  std::vector<std::string_view> fields_;
  long line_no_ = 0;
};

/// A whole CSV file with a header line, e.g. a results file: rows must have the header's width.
struct CsvTable {
  std::string source;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<long> lines;  ///< line number of each row

  /// Index of a column; throws InputError naming the column when it is missing.
  std::size_t column(const std::string& name) const;
  /// A field as a number (nan allowed); throws InputError with its line and column.
  double number(std::size_t row, std::size_t col) const;
};

/// Throws InputError for a missing file, an empty file or a row of the wrong width.
CsvTable read_csv_table(const std::string& path);

}  // namespace capwatch
