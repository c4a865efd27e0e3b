#pragma once
// The pair-file format of the CLI contract (DESIGN §2).

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/distance_result.hpp"

#include <iosfwd>
#include <string>
#include <vector>

namespace capwatch {

struct CapsulePair {
  Capsule a;
  Capsule b;
};

/// Input header: ax0,ay0,az0,ax1,ay1,az1,ar,bx0,by0,bz0,bx1,by1,bz1,br
extern const char* const kPairsInputHeader;
/// Output header: id,distance,axis_distance,status,case,condition,pax,pay,paz,pbx,pby,pbz
extern const char* const kPairsOutputHeader;

/// Reads a whole pair file. Throws InputError naming the file, line, row and column on a wrong
/// header, a wrong column count, a non-number, a non-finite value, or a value outside the domain of
/// capsule.hpp (a coordinate beyond ±kMaxCoordinate_m, a radius outside [0, kMaxRadius_m]; the
/// message names the limit). Blank lines
/// are ignored; row ids count data rows from 0.
std::vector<CapsulePair> read_pairs_csv(const std::string& path);
std::vector<CapsulePair> read_pairs_csv(std::istream& in, const std::string& source_name);

/// Parses "x0,y0,z0,x1,y1,z1,r" (the --a / --b flags), with the checks of read_pairs_csv; the field
/// of an error is "<flag>[i]".
Capsule parse_capsule_flag(const std::string& text, const std::string& flag);

/// One output row (no newline).
std::string format_pair_row(std::size_t id, const DistanceResult& r);

}  // namespace capwatch
