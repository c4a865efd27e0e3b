#include "capwatch/watchdog/trajectory.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/csv.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/limits.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <ostream>
#include <sstream>
#include <stdexcept>

namespace capwatch {

std::size_t Trajectory::num_joints() const {
  return std::accumulate(joints_per_robot.begin(), joints_per_robot.end(), std::size_t{0});
}

std::size_t Trajectory::offset(std::size_t robot) const {
  return std::accumulate(joints_per_robot.begin(), joints_per_robot.begin() + robot,
                         std::size_t{0});
}

double trajectory_last_sample_s(double duration_s, double period_s, const SourceRef& where) {
  return static_cast<double>(trajectory_sample_count(duration_s, period_s, where) - 1) * period_s;
}

std::size_t trajectory_sample_count(double duration_s, double period_s, const SourceRef& where) {
  check_limit(duration_s, limits::duration, where);
  check_limit(period_s, limits::period, where);
  // The same count as the generator's loop: no accumulated rounding, a hair of slack for d/p.
  const double samples = std::floor(duration_s / period_s + 1e-9) + 1.0;
  if (!(samples >= limits::trajectory_samples.min && samples <= limits::trajectory_samples.max)) {
    throw InputError(where.source, where.line, where.field,
                     "duration " + limit_number_text(duration_s) + " s at period " +
                         limit_number_text(period_s) + " s gives " + limit_number_text(samples) +
                         " samples, outside the limit trajectory_samples = " +
                         range_text(limits::trajectory_samples) +
                         " (the first sample only primes the watchdog)");
  }
  return static_cast<std::size_t>(samples);
}

double estimated_trajectory_csv_bytes(std::size_t samples, std::size_t num_joints) {
  return 25.0 * static_cast<double>(num_joints + 1) * static_cast<double>(samples + 1);
}

namespace {

std::vector<std::string> header_columns(const std::vector<std::string>& names,
                                        const std::vector<std::size_t>& joints) {
  std::vector<std::string> cols{"t"};
  for (std::size_t r = 0; r < names.size(); ++r) {
    for (std::size_t j = 0; j < joints[r]; ++j) cols.push_back(names[r] + ".q" + std::to_string(j + 1));
  }
  return cols;
}

}  // namespace

void write_trajectory_csv(const Trajectory& traj, std::ostream& out) {
  const auto cols = header_columns(traj.robot_names, traj.joints_per_robot);
  for (std::size_t c = 0; c < cols.size(); ++c) out << (c ? "," : "") << cols[c];
  out << '\n';
  for (std::size_t i = 0; i < traj.t_s.size(); ++i) {
    out << format_double(traj.t_s[i]);
    for (const double q : traj.q_rad[i]) out << ',' << format_double(q);
    out << '\n';
  }
}

void write_trajectory_csv(const Trajectory& traj, const std::string& path) {
  std::ostringstream csv;
  write_trajectory_csv(traj, csv);
  write_file_atomic(path, csv.str(), "--out");
}

namespace {

Trajectory read_trajectory(CsvReader& reader, const std::vector<std::string>& robot_names,
                           const std::vector<std::size_t>& joints_per_robot) {
  const std::string& source = reader.source();
  Trajectory traj;
  traj.robot_names = robot_names;
  traj.joints_per_robot = joints_per_robot;
  const auto cols = header_columns(robot_names, joints_per_robot);
  bool have_header = false;
  while (reader.next()) {
    const long line_no = reader.line();
    const auto& fields = reader.fields();
    if (!have_header) {
      for (std::size_t c = 0; c < std::max(fields.size(), cols.size()); ++c) {
        const bool have = c < fields.size();
        const std::string want = c < cols.size() ? cols[c] : "<none>";
        if (!have || std::string_view(fields[c]) != want) {
          // The file's text cut to an excerpt: one error line, whatever the file holds.
          throw InputError(source, line_no, "header column " + std::to_string(c + 1),
                           "expected '" + want + "', got " +
                               (have ? quoted_excerpt(fields[c]) : std::string("'<missing>'")));
        }
      }
      have_header = true;
      continue;
    }
    const std::string row = "row " + std::to_string(traj.t_s.size());
    if (fields.size() != cols.size()) {
      throw InputError(source, line_no, row,
                       "expected " + std::to_string(cols.size()) + " columns, got " +
                           std::to_string(fields.size()));
    }
    const SourceRef time_field{source, line_no, row + ", column t"};
    const double time = check_limit(parse_double(fields[0], time_field), limits::sample_time,
                                    time_field);
    if (!traj.t_s.empty()) {
      if (!(time > traj.t_s.back())) {
        throw InputError(source, line_no, row + ", column t",
                         "time " + format_double(time) + " does not increase");
      }
      const double step = time - traj.t_s.back();
      // Met to the rounding of the times: the shortest period written out as times is not always
      // that period again (k * 1e-4 - (k - 1) * 1e-4 is 9.999999999999999e-05, and at Unix
      // seconds a step resolves to 2.4e-7 s), and the generator writes such files.
      const double rounding = 1e-9 * limits::sample_step.min +
                              8.0 * std::numeric_limits<double>::epsilon() *
                                  std::max(std::abs(time), std::abs(traj.t_s.back()));
      if (step < limits::sample_step.min - rounding) {
        throw InputError(source, line_no, row + ", column t",
                         "time " + limit_number_text(time) + " is " + limit_number_text(step) +
                             " s after the last, below the limit sample_step = " +
                             range_text(limits::sample_step));
      }
    }
    std::vector<double> q(cols.size() - 1);
    for (std::size_t c = 1; c < cols.size(); ++c) {
      q[c - 1] = parse_double(fields[c], {source, line_no, row + ", column " + cols[c]}, true);
    }
    traj.t_s.push_back(time);
    traj.q_rad.push_back(std::move(q));
  }
  if (!have_header) throw InputError(source, reader.line(), "header", "file is empty");
  if (traj.t_s.size() < kMinTrajectorySamples) {
    throw InputError(source, reader.line(), "rows",
                     "a trajectory needs at least " + std::to_string(kMinTrajectorySamples) +
                         " samples (the first one primes the watchdog), got " +
                         std::to_string(traj.t_s.size()));
  }
  return traj;
}

}  // namespace

Trajectory read_trajectory_csv(std::istream& in, const std::string& source,
                               const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot) {
  CsvReader reader(in, source);
  return read_trajectory(reader, robot_names, joints_per_robot);
}

Trajectory read_trajectory_csv(const std::string& path, const std::vector<std::string>& robot_names,
                               const std::vector<std::size_t>& joints_per_robot) {
  CsvReader reader(path);
  return read_trajectory(reader, robot_names, joints_per_robot);
}

void interpolate(const Trajectory& traj, double t_s, std::vector<double>& q_out) {
  const auto& ts = traj.t_s;
  q_out.resize(traj.num_joints());
  if (ts.empty()) throw std::invalid_argument("interpolate: empty trajectory");
  if (t_s <= ts.front()) {
    q_out = traj.q_rad.front();
    return;
  }
  if (t_s >= ts.back()) {
    q_out = traj.q_rad.back();
    return;
  }
  const auto hi = static_cast<std::size_t>(std::upper_bound(ts.begin(), ts.end(), t_s) - ts.begin());
  const std::size_t lo = hi - 1;
  const double w = (t_s - ts[lo]) / (ts[hi] - ts[lo]);
  for (std::size_t j = 0; j < q_out.size(); ++j) {
    q_out[j] = traj.q_rad[lo][j] + w * (traj.q_rad[hi][j] - traj.q_rad[lo][j]);
  }
}

}  // namespace capwatch
