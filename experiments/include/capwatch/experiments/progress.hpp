#pragma once
// A progress line on stderr for long runs: done/total, rate and ETA. Silent for the first few seconds
// (a quick run prints nothing); on a terminal one line rewritten with '\r', otherwise a plain line
// every few seconds so that a log file stays readable.

#include <atomic>
#include <chrono>
#include <cstddef>
#include <iosfwd>
#include <mutex>
#include <string>

namespace capwatch {

class Progress {
 public:
  /// is_terminal: whether `err` is a terminal (isatty on stderr for the CLI, false in tests).
  Progress(std::ostream& err, bool is_terminal, std::string label, std::size_t total);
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
