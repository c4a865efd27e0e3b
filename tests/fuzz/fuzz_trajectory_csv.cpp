// Trajectory files of the two-robot cell (read_trajectory_csv): any bytes give a trajectory or one
// InputError; a trajectory has strictly increasing finite times and full rows, and interpolating it
// stays within the right row width.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <cmath>
#include <sstream>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace capwatch;
  static const std::vector<std::string> robots{"r1", "r2"};
  static const std::vector<std::size_t> joints{6, 6};
  std::istringstream in{std::string(fuzz::as_text(data, size))};
  try {
    const Trajectory t = read_trajectory_csv(in, "fuzz.csv", robots, joints);
    fuzz::check(t.t_s.size() == t.q_rad.size(), "times and rows differ in number");
    for (std::size_t i = 0; i < t.t_s.size(); ++i) {
      fuzz::check(std::isfinite(t.t_s[i]), "a non-finite time was accepted");
      fuzz::check(i == 0 || t.t_s[i] > t.t_s[i - 1], "a non-increasing time was accepted");
      fuzz::check(t.q_rad[i].size() == 12, "a row of the wrong width was accepted");
    }
    if (!t.t_s.empty()) {
      std::vector<double> q;
      for (double at : {t.t_s.front() - 1.0, 0.5 * (t.t_s.front() + t.t_s.back()), t.t_s.back() + 1.0}) {
        interpolate(t, at, q);
        fuzz::check(q.size() == 12, "interpolate gave the wrong width");
      }
    }
  } catch (const InputError&) {
  }
  return 0;
}
