#include "capwatch/experiments/progress.hpp"

#include <cstdio>
#include <ostream>

namespace capwatch {
namespace {

// Nothing is printed before this: runs shorter than it stay quiet.
constexpr std::chrono::seconds kQuietStart{3};
// A rewritten terminal line can be frequent; appended log lines should not flood the log.
constexpr std::chrono::milliseconds kTerminalInterval{250};
constexpr std::chrono::seconds kLogInterval{10};

}  // namespace

Progress::Progress(std::ostream& err, bool is_terminal, std::string label, std::size_t total,
                   const std::atomic<bool>* cancel)
    : err_(err),
      cancel_(cancel),
      terminal_(is_terminal),
      label_(std::move(label)),
      total_(total),
      start_(std::chrono::steady_clock::now()),
      last_print_(start_) {}

Progress::~Progress() { finish(); }

std::string Progress::line(const std::string& label, std::size_t done, std::size_t total,
                           double elapsed_s) {
  const double rate = elapsed_s > 0.0 ? static_cast<double>(done) / elapsed_s : 0.0;
  const double pct = total ? 100.0 * static_cast<double>(done) / static_cast<double>(total) : 100.0;
  char buf[160];
  if (rate > 0.0 && done < total) {
    const auto eta = static_cast<long>(static_cast<double>(total - done) / rate + 0.5);
    std::snprintf(buf, sizeof buf, "%s: %zu/%zu (%.0f%%), %.3g/s, ETA %ld:%02ld", label.c_str(),
                  done, total, pct, rate, eta / 60, eta % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%s: %zu/%zu (%.0f%%), %.3g/s, %.1f s", label.c_str(), done,
                  total, pct, rate, elapsed_s);
  }
  return buf;
}

void Progress::add(std::size_t n) {
  if (cancel_ != nullptr && cancel_->load(std::memory_order_relaxed)) throw Interrupted();
  done_.fetch_add(n, std::memory_order_relaxed);
  const auto now = std::chrono::steady_clock::now();
  if (now - start_ < kQuietStart) return;
  const auto interval = terminal_ ? std::chrono::duration_cast<std::chrono::milliseconds>(kTerminalInterval)
                                  : std::chrono::duration_cast<std::chrono::milliseconds>(kLogInterval);
  // try_lock: a worker never waits for another one's printing.
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || finished_) return;
  if (printed_ && now - last_print_ < interval) return;
  print(false);
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (printed_) print(true);
}

void Progress::print(bool final) {
  last_print_ = std::chrono::steady_clock::now();
  const double elapsed_s = std::chrono::duration<double>(last_print_ - start_).count();
  const std::string text = line(label_, done_.load(std::memory_order_relaxed), total_, elapsed_s);
  if (terminal_) {
    err_ << '\r' << text << "\x1b[K" << (final ? "\n" : "") << std::flush;
  } else {
    err_ << text << '\n' << std::flush;
  }
  printed_ = true;
}

}  // namespace capwatch
