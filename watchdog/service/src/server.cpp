#include <algorithm>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <ostream>
#include <utility>
#include <sched.h>

#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/service/server.hpp"

namespace capwatch::service {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

class WatchdogServer::Impl : public DecisionSink {
 public:
  Impl(asio::io_context& io, const tcp::endpoint& endpoint, CycleEvaluator& evaluator,
       ServerOptions options)
      : io_(io),
        acceptor_(io, endpoint),
        timer_(io),
        options_(options),
        service_(evaluator, options.service, *this, Clock::now()),
        port_(acceptor_.local_endpoint().port()) {
    if (options_.max_line_bytes < 2 || options_.max_connections < 1 ||
        !(options_.identify_within_s > 0.0) || !std::isfinite(options_.identify_within_s)) {
      throw std::invalid_argument(
          "WatchdogServer: max_line_bytes >= 2, max_connections >= 1, identify_within_s > 0");
    }
    identify_within_ = std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(options_.identify_within_s));
    // The timer serves both limits: a silent robot within 1.25 stale_after, a connection that does
    // not identify within 1.25 identify_within.
    tick_period_ = std::min(service_.tick_period(), std::max<Clock::duration>(
                                                        identify_within_ / 4,
                                                        std::chrono::milliseconds(1)));
    latencies_ns_.reserve(std::min<std::size_t>(options_.latency_window, 1 << 16));
    // Non-blocking so that discard_queued() can take the connections waiting in the backlog.
    error_code ignored;
    acceptor_.non_blocking(true, ignored);
    accept();
    tick();
  }

  std::uint16_t port() const { return port_; }
  const ServiceCounters& counters() const { return service_.counters(); }
  const ServerStats& stats() const { return stats_; }
  bool stopped() const { return service_.stopped(); }

  stats::Distribution latency_ns() const {
    std::vector<double> ns(latencies_ns_.begin(), latencies_ns_.end());
    return stats::describe(ns);
  }

  void shutdown() {
    if (shutting_down_) return;
    shutting_down_ = true;
    error_code ignored;
    acceptor_.close(ignored);
    timer_.cancel();
    for (const auto& conn : connections_) {
      conn->closed = true;
      conn->socket.close(ignored);
    }
    connections_.clear();
    stats_.open_connections = 0;
    if (options_.on_shutdown) options_.on_shutdown();
  }

  void discard_queued_input() override { discard_requested_ = true; }

  void publish(const Decision& d) override {
    if (d.broadcast && !d.line.empty()) {
      out_line_.assign(d.line).push_back('\n');
      for (const auto& conn : connections_) send(conn, out_line_);
    }
    std::int64_t latency_ns = -1;
    if (d.kind == Decision::Kind::cycle) {
      latency_ns =
          std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - d.arrival).count();
      record_latency(latency_ns);
    }
    if (options_.log != nullptr) log(d, latency_ns);
    if (d.kind == Decision::Kind::cycle && options_.max_cycles > 0 &&
        service_.counters().cycles >= options_.max_cycles) {
      // Posted: this runs inside the read handler of the connection that completed the cycle.
      asio::post(io_, [this] { shutdown(); });
    }
  }

 private:
  struct Connection {
    Connection(std::uint64_t id_in, tcp::socket s, std::size_t buffer_bytes, Clock::time_point at)
        : id(id_in), socket(std::move(s)), in(buffer_bytes), accepted_at(at) {}
    std::uint64_t id;
    tcp::socket socket;
    std::vector<char> in;  // fixed size: the line buffer never grows
    std::size_t used = 0;
    bool discarding = false;  // inside an oversized line, until its newline
    std::size_t stale_prefix = 0;  // held bytes of a line begun before a discard (dropped)
    std::string queued;       // decisions not yet handed to a write
    std::string writing;      // the bytes of the write in flight
    bool write_active = false;
    bool closed = false;
    bool doomed = false;  // closing (posted): what it sends is no longer read
    Clock::time_point accepted_at;
  };
  using ConnectionPtr = std::shared_ptr<Connection>;

  void accept() {
    acceptor_.async_accept([this](const error_code& ec, tcp::socket socket) {
      if (shutting_down_) return;
      // Accepted before a discard whose queued handlers have not all run yet: what the socket
      // holds may have waited through the stall.
      if (!ec) admit(std::move(socket), flushes_pending_ > 0);
      accept();
    });
  }

  void admit(tcp::socket socket, bool discard_queued_bytes = false) {
    error_code ignored;
    const Clock::time_point now = Clock::now();
    if (connections_.size() >= options_.max_connections) {
      // Full. While a robot is absent, a slot is its: the connection that has had the longest to
      // identify gives way (the newcomer may be the robot; monitors hold at most their share, so
      // an unidentified one exists). With every robot connected the newcomer is refused.
      const ConnectionPtr oldest = oldest_pending();
      if (oldest == nullptr || service_.robots_absent() == 0) {
        ++stats_.refused;
        farewell(socket, "CLOSE full " + std::to_string(connections_.size()) +
                             " connections open and every robot is connected\n");
        return;
      }
      ++stats_.evicted;
      say_and_close(oldest, "CLOSE evicted the server is full and this connection has not "
                            "identified; the slot is kept for " +
                                service_.absent_robot_names() + "\n");
    }
    // Decisions are small and latency-bound: no Nagle delay. Non-blocking so that send() can hand
    // a decision to the kernel at once and fall back to an asynchronous write only when it is full.
    socket.set_option(tcp::no_delay(true), ignored);
    // A small kernel send buffer (the kernel doubles it): so that a client that does not read its
    // decisions fills the server's own queue (max_output_bytes) and is dropped, instead of vanishing
    // into megabytes of an autotuned buffer.
    socket.set_option(asio::socket_base::send_buffer_size(kSendBufferBytes), ignored);
    socket.non_blocking(true, ignored);
    auto conn =
        std::make_shared<Connection>(next_id_++, std::move(socket), options_.max_line_bytes, now);
    connections_.push_back(conn);
    ++stats_.accepted;
    stats_.open_connections = connections_.size();
    stats_.max_open_connections = std::max(stats_.max_open_connections, connections_.size());
    if (discard_queued_bytes) {
      bool in_line = false;
      const std::size_t dropped = drain_kernel(*conn, in_line);
      stats_.discarded_bytes += dropped;
      if (dropped > kMaxDiscardBytes) {
        conn->doomed = true;
        close_later(conn, "more than " + std::to_string(kMaxDiscardBytes) +
                              " bytes queued while the server was held");
        return;
      }
      conn->discarding = in_line;
    }
    read(conn);
  }

  ConnectionPtr oldest_pending() const {
    ConnectionPtr oldest;
    for (const auto& conn : connections_) {
      if (service_.role(conn->id) != ConnectionRole::pending) continue;
      if (oldest == nullptr || conn->accepted_at < oldest->accepted_at) oldest = conn;
    }
    return oldest;
  }

  // Monitors beyond their share (max_connections - robots) are closed: the rest is the robots'.
  void check_monitor_share(const ConnectionPtr& conn) {
    if (service_.role(conn->id) != ConnectionRole::monitor) return;
    const std::size_t robots = service_.robot_count();
    const std::size_t share =
        options_.max_connections > robots ? options_.max_connections - robots : 0;
    std::size_t monitors = 0;
    for (const auto& c : connections_) {
      monitors += service_.role(c->id) == ConnectionRole::monitor ? 1 : 0;
    }
    if (monitors <= share) return;
    ++stats_.monitors_refused;
    say_and_close(conn, "CLOSE full " + std::to_string(share) +
                            " monitors at most, the other slots are kept for the robots\n");
  }

  // One line, then close: no handler is left, the service hears a close (a fault only if the
  // connection was a robot's).
  void say_and_close(const ConnectionPtr& conn, const std::string& line) {
    if (conn->closed) return;
    if (!conn->write_active && conn->queued.empty()) {
      error_code ignored;
      conn->socket.write_some(asio::buffer(line), ignored);
    }
    close(conn, line.substr(0, line.size() - 1));
  }

  // The line to a socket that was never admitted, then close. The input the client already sent is
  // read first (bounded): closing with unread input would reset the connection and could discard
  // the line before the client reads it.
  static void farewell(tcp::socket& socket, const std::string& line) {
    error_code ec;
    socket.non_blocking(true, ec);
    socket.write_some(asio::buffer(line), ec);
    drain_and_close(socket);
  }

  static void drain_and_close(tcp::socket& socket) {
    error_code ec;
    char sink[4096];
    for (int i = 0; i < 16; ++i) {
      socket.read_some(asio::buffer(sink), ec);
      if (ec) break;
    }
    socket.shutdown(tcp::socket::shutdown_send, ec);
    socket.close(ec);
  }

  void read(const ConnectionPtr& conn) {
    conn->socket.async_read_some(
        asio::buffer(conn->in.data() + conn->used, conn->in.size() - conn->used),
        [this, conn](const error_code& ec, std::size_t n) { on_read(conn, ec, n); });
  }

  void on_read(const ConnectionPtr& conn, const error_code& ec, std::size_t n) {
    if (conn->closed || conn->doomed) return;
    if (ec) {
      close(conn, ec == asio::error::eof ? "" : ec.message());
      return;
    }
    stats_.bytes_received += n;
    if (flushes_pending_ > 0) {
      // A read that completed before the discard ran (Asio reads speculatively when a read is
      // started, and queues the handler) or in the discard's wake: its bytes may have waited
      // through the stall. Dropped with what the connection held; losing a fresh line only stops.
      stats_.discarded_bytes += conn->used + n;
      if (n > 0) conn->discarding = conn->discarding || conn->in[conn->used + n - 1] != '\n';
      conn->used = 0;
      conn->stale_prefix = 0;
      read(conn);
      return;
    }
    const Clock::time_point now = Clock::now();
    const std::size_t scanned = conn->used;
    conn->used += n;
    stats_.input_high_water_bytes = std::max(stats_.input_high_water_bytes, conn->used);
    // Bytes held across a discard (a line begun before it) are not part of the next line.
    std::size_t line_start = std::exchange(conn->stale_prefix, 0);
    for (std::size_t i = scanned; i < conn->used; ++i) {
      if (conn->in[i] != '\n') continue;
      if (conn->discarding) {
        conn->discarding = false;  // the tail of an oversized line
      } else {
        service_.on_line(conn->id, std::string_view(conn->in.data() + line_start, i - line_start),
                         now);
        // Busy since the read for stale_after or longer (a log write that blocked, cycles of one
        // read decided one after another): what queued meanwhile must not pass for fresh.
        if (!discard_requested_) {
          const Clock::time_point after = Clock::now();
          service_.on_served(after);
          if (after - now >= service_.stale_after()) service_.on_held(after - now, after);
        }
        if (discard_requested_) {  // even if `conn` closed: the others' input is still queued
          discard_queued(conn, i + 1);
          return;
        }
        if (conn->closed) return;
        check_monitor_share(conn);
        if (conn->closed) return;
      }
      line_start = i + 1;
    }
    const std::size_t rest = conn->used - line_start;
    if (line_start > 0 && rest > 0)
      std::memmove(conn->in.data(), conn->in.data() + line_start, rest);
    conn->used = rest;
    if (conn->used == conn->in.size() && !conn->discarding) {
      service_.on_oversized(conn->id, conn->in.size(), now);
      if (conn->closed) return;
      conn->discarding = true;
    }
    if (conn->discarding) conn->used = 0;
    read(conn);
  }

  // DecisionSink::discard_queued_input, from the read handler of `current`, whose line ending at
  // in[next - 1] was the last one served: its later lines, every connection's line in progress
  // and whatever the kernel has queued for any connection are dropped, up to the end of the last
  // line begun (a connection whose dropped bytes end inside a line discards up to its newline).
  // A connection with more than kMaxDiscardBytes queued is closed. Then `current` reads again.
  // From the timer, `current` is null: every connection has a read pending.
  void discard_queued(const ConnectionPtr& current, std::size_t next) {
    discard_requested_ = false;
    // Handlers Asio has already queued (reads it performed speculatively when they were started,
    // accepts likewise) hold input from before the stall that neither the line buffers nor the
    // kernel show: until this marker runs, whatever they deliver is dropped (on_read, accept).
    ++flushes_pending_;
    asio::post(io_, [this] { --flushes_pending_; });
    std::uint64_t dropped = 0;
    const std::vector<ConnectionPtr> open = connections_;  // close_later() leaves it as it is
    for (const auto& conn : open) {
      if (conn->closed || conn->doomed) continue;
      // The bytes held: for `current` those after the line just served; for another, a line begun.
      const std::size_t from = current != nullptr && conn == current ? next : 0;
      bool in_line = conn->used > from ? conn->in[conn->used - 1] != '\n' : false;
      std::size_t drained = conn->used > from ? conn->used - from : 0;
      if (conn == current) {
        conn->used = 0;  // no read is pending on it
      } else {
        // Its pending read appends after the held bytes: the next line starts after them.
        conn->stale_prefix = conn->used;
      }
      drained += drain_kernel(*conn, in_line);
      dropped += drained;
      if (drained > kMaxDiscardBytes) {
        conn->doomed = true;
        close_later(conn, "more than " + std::to_string(kMaxDiscardBytes) +
                              " bytes queued while the server was held");
        continue;
      }
      if (in_line) conn->discarding = true;
    }
    // Connections that waited in the listen backlog: what they sent queued meanwhile too.
    for (std::size_t i = 0; i < options_.max_connections * 4; ++i) {
      tcp::socket socket(io_);
      error_code ec;
      acceptor_.accept(socket, ec);
      if (ec) break;  // would_block: nobody else waiting
      admit(std::move(socket), true);
    }
    // The lines held while the discard was pending (send()) go out now.
    for (const auto& conn : connections_) start_write(conn);
    ++stats_.input_discards;
    stats_.discarded_bytes += dropped;
    if (options_.log != nullptr) {
      *options_.log << "{\"event\":\"input_discarded\",\"bytes\":" << dropped << "}\n";
      options_.log->flush();
    }
    if (current != nullptr && !current->closed && !current->doomed) read(current);
  }

  static constexpr std::size_t kMaxDiscardBytes = std::size_t{16} << 20;
  // SO_SNDBUF of every accepted connection (admit()).
  static constexpr int kSendBufferBytes = 16 * 1024;

  // Reads and drops what the kernel has queued for `conn` (up to just over kMaxDiscardBytes);
  // in_line tells whether the last byte dropped ends inside a line (unchanged if none).
  static std::size_t drain_kernel(Connection& conn, bool& in_line) {
    char sink[4096];
    std::size_t drained = 0;
    error_code ec;
    while (drained <= kMaxDiscardBytes) {
      const std::size_t got = conn.socket.read_some(asio::buffer(sink), ec);
      if (ec || got == 0) break;  // would_block: nothing more queued; an error: its read sees it
      drained += got;
      in_line = sink[got - 1] != '\n';
    }
    return drained;
  }

  void send(const ConnectionPtr& conn, const std::string& data) {
    if (conn->closed) return;
    // A discard is pending (DecisionSink::discard_queued_input): the line waits for it, so that no
    // client can answer it before the discard has dropped what queued during the stall.
    if (!discard_requested_ && !conn->write_active && conn->queued.empty()) {
      error_code ec;
      std::size_t written = conn->socket.write_some(asio::buffer(data), ec);
      if (ec == asio::error::would_block || ec == asio::error::try_again) {
        ec = {};
        written = 0;
      }
      if (ec) {
        close_later(conn, "write: " + ec.message());
        return;
      }
      if (written == data.size()) return;
      conn->queued.append(data, written, std::string::npos);
    } else {
      if (conn->queued.size() + conn->writing.size() + data.size() > options_.max_output_bytes) {
        ++stats_.slow_readers_dropped;
        close_later(conn, "not reading its decisions");
        return;
      }
      conn->queued.append(data);
    }
    stats_.output_high_water_bytes =
        std::max(stats_.output_high_water_bytes, conn->queued.size() + conn->writing.size());
    if (!discard_requested_) start_write(conn);
  }

  void start_write(const ConnectionPtr& conn) {
    if (conn->write_active || conn->queued.empty() || conn->closed) return;
    conn->writing.swap(conn->queued);
    conn->queued.clear();
    conn->write_active = true;
    asio::async_write(conn->socket, asio::buffer(conn->writing),
                      [this, conn](const error_code& ec, std::size_t) {
                        conn->write_active = false;
                        conn->writing.clear();
                        if (conn->closed) return;
                        if (ec) {
                          close(conn, "write: " + ec.message());
                          return;
                        }
                        start_write(conn);
                      });
  }

  // From inside publish(): closing there would report a disconnect while the service is busy.
  void close_later(const ConnectionPtr& conn, std::string why) {
    asio::post(io_, [this, conn, why = std::move(why)] { close(conn, why); });
  }

  void close(const ConnectionPtr& conn, const std::string& why) {
    if (conn->closed) return;
    conn->closed = true;
    drain_and_close(conn->socket);
    connections_.erase(std::remove(connections_.begin(), connections_.end(), conn),
                       connections_.end());
    stats_.open_connections = connections_.size();
    if (!shutting_down_) service_.on_close(conn->id, why, Clock::now());
  }

  void tick() {
    timer_.expires_after(tick_period_);
    timer_.async_wait([this](const error_code& ec) {
      if (ec || shutting_down_) return;
      const Clock::time_point now = Clock::now();
      service_.on_tick(now);
      close_unidentified(now);
      // A timer handler held as long (its fault's log write blocked) is a stall like a read
      // handler's: what queued meanwhile is discarded.
      const Clock::time_point after = Clock::now();
      if (after - now >= service_.stale_after() && !shutting_down_) {
        service_.on_held(after - now, after);
        if (discard_requested_) discard_queued(nullptr, 0);
      }
      tick();
    });
  }

  void close_unidentified(Clock::time_point now) {
    std::vector<ConnectionPtr> late;
    for (const auto& conn : connections_) {
      if (now - conn->accepted_at > identify_within_ &&
          service_.role(conn->id) == ConnectionRole::pending) {
        late.push_back(conn);
      }
    }
    std::string seconds;
    append_number(seconds, options_.identify_within_s);
    for (const auto& conn : late) {
      ++stats_.unidentified;
      say_and_close(conn, "CLOSE unidentified no state line or MONITOR within " + seconds +
                              " s\n");
    }
    // A robot's connection that has sent nothing for as long (a peer that rebooted without
    // closing, whose socket stays open) is closed too: it would hold the robot's name, and its
    // reconnection would be a robot_conflict for every line until TCP gave up, minutes later.
    // The longer of the two limits, so that a robot whose period exceeds identify_within but not
    // stale_after is not closed.
    const Clock::duration silent_limit = std::max(identify_within_, service_.stale_after());
    std::string silent_seconds;
    append_number(silent_seconds, std::max(options_.identify_within_s,
                                           options_.service.stale_after_s));
    std::vector<ConnectionPtr> silent;
    for (const auto& conn : connections_) {
      if (service_.robot_silent_for(conn->id, now) > silent_limit) silent.push_back(conn);
    }
    for (const auto& conn : silent) {
      say_and_close(conn, "CLOSE silent no state for longer than " + silent_seconds + " s\n");
    }
  }

  void record_latency(std::int64_t ns) {
    if (latencies_ns_.size() < options_.latency_window) {
      latencies_ns_.push_back(ns);
    } else {
      latencies_ns_[latency_next_] = ns;
      latency_next_ = (latency_next_ + 1) % options_.latency_window;
    }
  }

  void log(const Decision& d, std::int64_t latency_ns) {
    std::ostream& out = *options_.log;
    out << "{\"event\":\"" << event_name(d.kind) << '"';
    switch (d.kind) {
      case Decision::Kind::cycle: {
        const WatchdogVerdict& v = d.verdict;
        out << ",\"seq\":" << d.seq << ",\"t\":" << json_number(d.t_s)
            << ",\"decision\":\"" << (d.stop ? "STOP" : "GO")
            << "\",\"reason\":" << json_string(d.reason) << ",\"detail\":" << json_string(d.detail)
            << ",\"latched\":" << (d.latched ? "true" : "false")
            << ",\"verdict\":" << json_string(std::string(v.stop ? to_string(v.reason) : "go"))
            << ",\"deciding_pair\":" << v.deciding_pair
            << ",\"distance\":" << json_number(v.distance_m)
            << ",\"margin\":" << json_number(v.margin_m) << ",\"skipped\":" << v.skipped
            << ",\"latency_ns\":" << latency_ns << ",\"evaluation_ns\":"
            << std::chrono::duration_cast<std::chrono::nanoseconds>(d.evaluation).count()
            << "}\n";
        break;
      }
      case Decision::Kind::fault:
        out << ",\"t\":" << json_number(d.t_s)
            << ",\"reason\":" << json_string(d.reason) << ",\"detail\":" << json_string(d.detail)
            << "}\n";
        break;
      case Decision::Kind::reset_requested:
        out << ",\"t\":" << json_number(d.t_s)
            << ",\"latched\":" << json_string(d.detail) << "}\n";
        break;
      case Decision::Kind::reset:
        out << ",\"seq\":" << d.seq << ",\"t\":" << json_number(d.t_s) << "}\n";
        break;
    }
    out.flush();
    if (!out && !log_failed_) {
      log_failed_ = true;
      if (options_.on_log_failure) {
        options_.on_log_failure(d.kind == Decision::Kind::cycle ? "cycle " + std::to_string(d.seq)
                                                                : "a " + std::string(event_name(d.kind)) +
                                                                      " event");
      }
    }
  }

  // The "event" of a log line, and what the log-failure report calls the line.
  static const char* event_name(Decision::Kind k) {
    switch (k) {
      case Decision::Kind::cycle: return "cycle";
      case Decision::Kind::fault: return "fault";
      case Decision::Kind::reset_requested: return "reset_requested";
      case Decision::Kind::reset: return "reset";
    }
    return "?";
  }

  asio::io_context& io_;
  tcp::acceptor acceptor_;
  asio::steady_timer timer_;
  ServerOptions options_;
  bool log_failed_ = false;  // on_log_failure was called
  WatchdogService service_;
  std::uint16_t port_;
  std::vector<ConnectionPtr> connections_;
  Clock::duration identify_within_{};
  Clock::duration tick_period_{};
  std::uint64_t next_id_ = 1;
  bool shutting_down_ = false;
  bool discard_requested_ = false;  // DecisionSink::discard_queued_input, served in on_read
  int flushes_pending_ = 0;         // discards whose already-queued handlers have not all run
  ServerStats stats_;
  std::string out_line_;
  std::vector<std::int64_t> latencies_ns_;
  std::size_t latency_next_ = 0;
};

WatchdogServer::WatchdogServer(asio::io_context& io, const tcp::endpoint& endpoint,
                               CycleEvaluator& evaluator, ServerOptions options)
    : impl_(std::make_unique<Impl>(io, endpoint, evaluator, options)) {}
WatchdogServer::~WatchdogServer() = default;
std::uint16_t WatchdogServer::port() const { return impl_->port(); }
void WatchdogServer::shutdown() { impl_->shutdown(); }
const ServiceCounters& WatchdogServer::counters() const { return impl_->counters(); }
const ServerStats& WatchdogServer::stats() const { return impl_->stats(); }
stats::Distribution WatchdogServer::latency_ns() const { return impl_->latency_ns(); }
bool WatchdogServer::stopped() const { return impl_->stopped(); }

void use_realtime_scheduling(int priority, const std::string& flag) {
  // 99 is the kernel's own watchdog and migration threads'.
  if (priority < sched_get_priority_min(SCHED_FIFO) ||
      priority >= sched_get_priority_max(SCHED_FIFO)) {
    throw InputError(flag, std::to_string(priority) + " is not a SCHED_FIFO priority below the "
                                                      "kernel's own (1-98)");
  }
  sched_param param{};
  param.sched_priority = priority;
  // SCHED_RESET_ON_FORK: threads and processes started afterwards (the evaluation worker, a
  // guarded backend's worker process) run under the default scheduler, so that one that spins
  // never keeps the thread that answers from its processor.
  if (sched_setscheduler(0, SCHED_FIFO | SCHED_RESET_ON_FORK, &param) != 0) {
    const int err = errno;
    throw InputError(flag, "cannot run under SCHED_FIFO at priority " + std::to_string(priority) +
                               ": " + std::strerror(err) +
                               " (needs CAP_SYS_NICE or an rtprio limit, ulimit -r)");
  }
}

tcp::endpoint parse_endpoint(const std::string& text, const std::string& flag) {
  const auto colon = text.rfind(':');
  const std::string host = colon == std::string::npos ? "" : text.substr(0, colon);
  const std::string port_text = colon == std::string::npos ? text : text.substr(colon + 1);
  unsigned port = 0;
  const char* end = port_text.data() + port_text.size();
  const auto [ptr, ec] = std::from_chars(port_text.data(), end, port);
  if (port_text.empty() || ec != std::errc{} || ptr != end || port > 65535) {
    throw InputError(flag, "'" + text + "': port must be an integer 0..65535 (HOST:PORT or PORT)");
  }
  error_code bad;
  const auto address =
      asio::ip::make_address(host.empty() || host == "localhost" ? "127.0.0.1" : host, bad);
  if (bad) throw InputError(flag, "'" + text + "': host must be a numeric IP address or localhost");
  return {address, static_cast<unsigned short>(port)};
}

std::string latency_json(const stats::Distribution& ns) {
  return "{\"count\":" + std::to_string(ns.count) + ",\"p50_ns\":" + json_number(ns.p50) +
         ",\"p99_ns\":" + json_number(ns.p99) + ",\"p999_ns\":" + json_number(ns.p999) +
         ",\"max_ns\":" + json_number(ns.max) + "}";
}

}  // namespace capwatch::service
