#pragma once
// A progress line on stderr for long runs: done/total, rate and ETA. Silent for the first few seconds
// (a quick run prints nothing); on a terminal one line rewritten with '\r', otherwise a plain line
// every few seconds so that a log file stays readable.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <iosfwd>
#include <mutex>
#include <stdexcept>
#include <string>

namespace capwatch {

/// Thrown by Progress::add once the run's cancel flag is set: the run stops at the next unit and
/// its output folder is never committed (an interrupt from Python, capwatch.run_experiment).
struct Interrupted : std::runtime_error {
  Interrupted() : std::runtime_error("interrupted") {}
};

class Progress {
 public:
  /// is_terminal: whether `err` is a terminal (isatty on stderr for the CLI, false in tests).
  /// cancel: when given and set, add() throws Interrupted.
  Progress(std::ostream& err, bool is_terminal, std::string label, std::size_t total,
           const std::atomic<bool>* cancel = nullptr);
  ~Progress();

  /// Counts n more units done; safe from any thread. Prints at most every `interval`.
  void add(std::size_t n = 1);
  /// Prints the final line (when anything was printed before) and stops.
  void finish();

  /// The text of a line: "<label>: done/total (pct%), rate/s, ETA m:ss".
  static std::string line(const std::string& label, std::size_t done, std::size_t total,
                          double elapsed_s);

 private:
  void print(bool final);

  std::ostream& err_;
  const std::atomic<bool>* cancel_;
  bool terminal_;
  std::string label_;
  std::size_t total_;
  std::atomic<std::size_t> done_{0};
  std::chrono::steady_clock::time_point start_, last_print_;
  std::mutex mutex_;
  bool printed_ = false;
  bool finished_ = false;
};

}  // namespace capwatch
