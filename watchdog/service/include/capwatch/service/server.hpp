#pragma once
// The watchdog service on TCP (Boost.Asio, one thread): accepts the robots' connections, cuts their
// byte streams into bounded lines for WatchdogService, sends every decision to every connection,
// logs decisions as JSON lines and measures the end-to-end latency of each cycle.

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include "capwatch/service/protocol.hpp"
#include "capwatch/core/stats.hpp"

namespace capwatch::service {

/// The longest line the server reads, newline included. A longer line is an `oversized` fault and
/// its bytes are discarded up to the next newline, so a flood costs no memory.
inline constexpr std::size_t kMaxLineBytes = 4096;
/// How long a new connection may take to identify: as a robot (its first well-formed state line)
/// or as a monitor (a `MONITOR` line). Longer, it is closed with a `CLOSE unidentified` line.
inline constexpr double kIdentifyWithinS = 5.0;

struct ServerOptions {
  ServiceConfig service;
  /// Per-connection input buffer (kMaxLineBytes).
  std::size_t max_line_bytes = kMaxLineBytes;
  /// Seconds a connection may stay unidentified (kIdentifyWithinS); checked on the service's timer.
  double identify_within_s = kIdentifyWithinS;
  /// Decisions waiting to be written to one connection. A client that does not read is dropped
  /// (a robot that cannot hear STOP must not keep the others at GO; its disconnect is a fault).
  std::size_t max_output_bytes = 64 * 1024;
  /// Open connections at most. One of them is kept for every robot that is not connected: monitors
  /// may hold at most max_connections - robots, and when the server is full while a robot is
  /// absent a new connection takes the place of the oldest unidentified one (`CLOSE evicted`).
  /// Only when every open connection has identified is a new one refused (`CLOSE full`).
  std::size_t max_connections = 16;
  /// JSON lines, one per decision, fault and reset (nullptr: no log). Flushed after each line.
  std::ostream* log = nullptr;
  /// Called once, at the first log line that could not be written (a full disk, /dev/full), with
  /// what it was (e.g. "cycle 12"): the service goes on deciding, but its owner must say at once
  /// that the log is incomplete, not only at exit.
  std::function<void(const std::string&)> on_log_failure;
  /// Stop the server after this many cycle decisions (0: run until shutdown()).
  std::uint64_t max_cycles = 0;
  /// Latencies kept for the report: the most recent this many cycles.
  std::size_t latency_window = std::size_t{1} << 20;
  /// Called once when the server shuts down, so that the owner can release other work that keeps
  /// io.run() going (a signal_set).
  std::function<void()> on_shutdown;
};

/// Transport figures, for the bounded-memory guarantees and the latency report.
struct ServerStats {
  std::uint64_t accepted = 0;
  std::uint64_t refused = 0;       ///< over max_connections with none to evict
  std::uint64_t evicted = 0;       ///< unidentified, closed to make room for a new connection
  std::uint64_t unidentified = 0;  ///< closed after identify_within_s without identifying
  std::uint64_t monitors_refused = 0;  ///< MONITOR beyond max_connections - robots
  std::uint64_t slow_readers_dropped = 0;
  std::size_t open_connections = 0;
  std::size_t max_open_connections = 0;
  std::size_t input_high_water_bytes = 0;   ///< most bytes held in one connection's line buffer
  std::size_t output_high_water_bytes = 0;  ///< most bytes queued for one connection
  std::uint64_t bytes_received = 0;
  /// Input dropped after a late verdict (DecisionSink::discard_queued_input): how often, and the
  /// bytes (held in line buffers or queued in the kernel).
  std::uint64_t input_discards = 0;
  std::uint64_t discarded_bytes = 0;
};

class WatchdogServer {
 public:
  /// Listens on `endpoint` (port 0: an ephemeral port, see port()). The evaluator must outlive the
  /// server. Throws boost::system::system_error when the endpoint cannot be bound.
  WatchdogServer(boost::asio::io_context& io, const boost::asio::ip::tcp::endpoint& endpoint,
                 CycleEvaluator& evaluator, ServerOptions options);
  ~WatchdogServer();
  WatchdogServer(const WatchdogServer&) = delete;
  WatchdogServer& operator=(const WatchdogServer&) = delete;

  std::uint16_t port() const;
  /// Closes the acceptor, the timer and every connection; io.run() returns once their handlers
  /// have run. Call from the io thread (or asio::post it).
  void shutdown();

  // Read these from the io thread, or after io.run() has returned.
  const ServiceCounters& counters() const;
  const ServerStats& stats() const;
  /// End-to-end latencies in ns, over the last latency_window cycles: from the arrival of a cycle's
  /// last state (the read that delivered it) to its decision having been handed to the kernel for
  /// every connection. Nearest-rank percentiles (stats::describe).
  stats::Distribution latency_ns() const;
  bool stopped() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

/// Puts the calling thread under SCHED_FIFO at `priority` (1-98), with SCHED_RESET_ON_FORK: the
/// threads and processes it starts afterwards run under the default scheduler, so that a call that
/// spins on one never takes the processor from the thread that answers. Throws InputError naming
/// `flag` for a priority out of range or when the system refuses the policy.
void use_realtime_scheduling(int priority, const std::string& flag);

/// "HOST:PORT" or "PORT" (host 127.0.0.1). Throws InputError naming `flag`.
boost::asio::ip::tcp::endpoint parse_endpoint(const std::string& text, const std::string& flag);

/// A latency summary (ns) as one JSON object: count, p50_ns, p99_ns, p999_ns, max_ns.
std::string latency_json(const stats::Distribution& ns);

}  // namespace capwatch::service
