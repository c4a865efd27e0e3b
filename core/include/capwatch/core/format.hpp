#pragma once
// Number formatting shared by every output: full double precision, fixed spellings for non-finite.

#include <Eigen/Core>

#include <string>

namespace capwatch {

/// "%.17g", with "nan", "inf" and "-inf" spelled that way (printf may write "-nan").
std::string format_double(double v);
/// A JSON number with "%.17g"; non-finite values become null (JSON has no NaN).
std::string json_number(double v);
/// A JSON array of three numbers.
std::string json_vec3(const Eigen::Vector3d& v);
/// A JSON string literal with the characters JSON requires escaped.
std::string json_string(const std::string& s);

}  // namespace capwatch
