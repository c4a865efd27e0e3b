#include "capwatch/core/io/pairs_csv.hpp"

#include "capwatch/core/io/csv.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/core/format.hpp"

#include <array>
#include <istream>
#include <span>

namespace capwatch {

const char* const kPairsInputHeader = "ax0,ay0,az0,ax1,ay1,az1,ar,bx0,by0,bz0,bx1,by1,bz1,br";
const char* const kPairsOutputHeader =
    "id,distance,axis_distance,status,case,condition,pax,pay,paz,pbx,pby,pbz";

namespace {

constexpr std::array<const char*, 14> kColumns{"ax0", "ay0", "az0", "ax1", "ay1", "az1", "ar",
                                               "bx0", "by0", "bz0", "bx1", "by1", "bz1", "br"};

// Why value i of a row (a capsule every 7 values, the radius last) is outside the domain of
// capsule.hpp; empty when it is inside.
std::string domain_error(std::span<const double> v, std::size_t i) {
  return i % 7 == 6 ? radius_domain_error(v[i]) : coordinate_domain_error(v[i]);
}

Capsule capsule_from(const double* v) {
  Capsule c;
  c.p0_W = Eigen::Vector3d(v[0], v[1], v[2]);
  c.p1_W = Eigen::Vector3d(v[3], v[4], v[5]);
  c.radius_m = v[6];
  return c;
}

std::vector<CapsulePair> read_pairs(CsvReader& reader) {
  const std::string& source = reader.source();
  bool have_header = false;
  std::vector<CapsulePair> out;
  while (reader.next()) {
    const long line_no = reader.line();
    const std::string_view t = reader.text();
    if (!have_header) {
      if (t != kPairsInputHeader) {
        throw InputError(source, line_no, "header",
                         "expected '" + std::string(kPairsInputHeader) + "', got " +
                             quoted_excerpt(t));
      }
      have_header = true;
      continue;
    }
    const std::string row = "row " + std::to_string(out.size());
    const auto& fields = reader.fields();
    if (fields.size() != kColumns.size()) {
      throw InputError(source, line_no, row,
                       "expected " + std::to_string(kColumns.size()) + " columns, got " +
                           std::to_string(fields.size()));
    }
    std::array<double, 14> v{};
    for (std::size_t i = 0; i < fields.size(); ++i) {
      v[i] = parse_double(fields[i], {source, line_no, row + ", column " + kColumns[i]});
    }
    for (std::size_t i = 0; i < v.size(); ++i) {
      const std::string why = domain_error(v, i);
      if (!why.empty()) throw InputError(source, line_no, row + ", column " + kColumns[i], why);
    }
    out.push_back({capsule_from(v.data()), capsule_from(v.data() + 7)});
  }
  if (!have_header) throw InputError(source, reader.line(), "header", "file is empty");
  return out;
}

}  // namespace

std::vector<CapsulePair> read_pairs_csv(const std::string& path) {
  CsvReader reader(path);
  return read_pairs(reader);
}

std::vector<CapsulePair> read_pairs_csv(std::istream& in, const std::string& source) {
  CsvReader reader(in, source);
  return read_pairs(reader);
}

Capsule parse_capsule_flag(const std::string& text, const std::string& flag) {
  const std::vector<double> v = parse_double_list(text, {"", 0, flag}, 7);
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string why = domain_error(v, i);
    if (!why.empty()) throw InputError(flag + "[" + std::to_string(i) + "]", why);
  }
  return capsule_from(v.data());
}

std::string format_pair_row(std::size_t id, const DistanceResult& r) {
  std::string s = std::to_string(id);
  auto add = [&](const std::string& f) { s += ","; s += f; };
  add(format_double(r.distance_m));
  add(format_double(r.axis_distance_m));
  add(std::string(to_string(r.status)));
  add(std::to_string(r.case_id));
  add(format_double(r.condition));
  for (int i = 0; i < 3; ++i) add(format_double(r.point_a_W[i]));
  for (int i = 0; i < 3; ++i) add(format_double(r.point_b_W[i]));
  return s;
}

}  // namespace capwatch
