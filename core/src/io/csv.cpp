#include "capwatch/core/io/csv.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/parse.hpp"

#include <algorithm>
#include <istream>

namespace capwatch {

CsvReader::CsvReader(const std::string& path, bool comments)
    : file_(std::make_unique<std::ifstream>(open_input_file(path))),
      in_(file_.get()),
      source_(path),
      comments_(comments) {
  skip_utf8_bom(*in_);
}

CsvReader::CsvReader(std::istream& in, std::string source, bool comments)
    : in_(&in), source_(std::move(source)), comments_(comments) {
  skip_utf8_bom(*in_);
}

bool CsvReader::next() {
  while (read_line(*in_, raw_, source_, line_no_ + 1)) {
    ++line_no_;
    text_ = trim(raw_);
    if (text_.empty() || (comments_ && text_.front() == '#')) continue;
    fields_ = split(text_, ',');
    for (std::string_view& f : fields_) f = trim(f);
    return true;
  }
  return false;
}

std::size_t CsvTable::column(const std::string& name) const {
  const auto it = std::find(header.begin(), header.end(), name);
  if (it == header.end()) throw InputError(source, 1, name, "column missing");
  return static_cast<std::size_t>(it - header.begin());
}

double CsvTable::number(std::size_t row, std::size_t col) const {
  return parse_double(rows[row][col], {source, lines[row], header[col]}, true);
}

CsvTable read_csv_table(const std::string& path) {
  CsvTable csv;
  csv.source = path;
  CsvReader in(path);
  if (!in.next()) throw InputError(path, 1, "header", "file is empty");
  for (auto f : in.fields()) csv.header.emplace_back(f);
  while (in.next()) {
    if (in.fields().size() != csv.header.size()) {
      throw InputError(path, in.line(), "",
                       "expected " + std::to_string(csv.header.size()) + " columns, got " +
                           std::to_string(in.fields().size()));
    }
    csv.rows.emplace_back(in.fields().begin(), in.fields().end());
    csv.lines.push_back(in.line());
  }
  return csv;
}

}  // namespace capwatch
