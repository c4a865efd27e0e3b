#pragma once
// Test support for the watchdog service: a scripted evaluator, an in-process server on an ephemeral
// loopback port in its own thread, and a line client whose every read has a deadline.

#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <chrono>
#include <future>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

#include "capwatch/service/protocol.hpp"
#include "capwatch/service/server.hpp"

namespace capwatch::service::svctest {

/// Two robots of six joints within [-2, 2]. No history on the first call after a reset (like
/// CellEvaluator), then STOP predicted_contact when r1.q1 + r2.q1 > 1 (margin 1 - sum), else GO.
class FakeEvaluator : public CycleEvaluator {
 public:
  FakeEvaluator() {
    for (const char* name : {"r1", "r2"}) {
      robots_.push_back({name, std::vector<double>(6, -2.0), std::vector<double>(6, 2.0)});
    }
  }
  const std::vector<RobotLimits>& robots() const override { return robots_; }
  void reset() override {
    ++resets;
    primed_ = false;
  }
  void invalidate() override { ++invalidations; }
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override {
    if (delay > Clock::duration::zero()) std::this_thread::sleep_for(delay);
    calls.emplace_back(q_rad.begin(), q_rad.end());
    times.push_back(t_s);
    WatchdogVerdict v;
    if (!primed_) {
      primed_ = true;
      v.reason = StopReason::no_history;
      return v;
    }
    const double sum = q_rad[0] + q_rad[6];
    v.deciding_pair = 0;
    v.distance_m = 1.0 - sum;
    v.margin_m = 1.0 - sum;
    v.stop = sum > 1.0;
    v.reason = v.stop ? StopReason::predicted_contact : StopReason::none;
    return v;
  }
  std::string pair_name(int) const override { return "r1.link1-r2.link1"; }

  int resets = 0;
  int invalidations = 0;
  Clock::duration delay{};  ///< how long each evaluate() sleeps (wall clock)
  std::vector<std::vector<double>> calls;
  std::vector<double> times;

 private:
  std::vector<RobotLimits> robots_;
  bool primed_ = false;
};

/// A WatchdogServer on 127.0.0.1:0 run by its own thread; the destructor shuts it down and joins.
class ServerThread {
 public:
  ServerThread(CycleEvaluator& evaluator, ServerOptions options)
      : server_(io_, {boost::asio::ip::make_address("127.0.0.1"), 0}, evaluator, options),
        thread_([this] { io_.run(); }) {}
  ~ServerThread() { stop(); }
  /// Shuts the server down and joins its thread (io.run() has returned); idempotent.
  void stop() {
    if (!thread_.joinable()) return;
    boost::asio::post(io_, [this] { server_.shutdown(); });
    thread_.join();
  }
  std::uint16_t port() const { return server_.port(); }
  /// Waits (up to 5 s) until the server has accepted n connections: a client's connect() returns
  /// before the server's accept handler has run, and a decision goes only to accepted connections.
  bool await_connections(std::size_t n) {
    for (int i = 0; i < 500; ++i) {
      if (query([](WatchdogServer& s) { return s.stats().open_connections; }) >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  /// Runs fn on the server's thread and returns its result (the server is single-threaded).
  template <typename F>
  std::invoke_result_t<F, WatchdogServer&> query(F fn) {
    std::packaged_task<std::invoke_result_t<F, WatchdogServer&>()> task(
        [&] { return fn(server_); });
    auto result = task.get_future();
    boost::asio::post(io_, [&task] { task(); });
    return result.get();
  }

 private:
  boost::asio::io_context io_;
  WatchdogServer server_;
  std::thread thread_;
};

/// A blocking-style client: every read gives up after its timeout.
class LineClient {
 public:
  explicit LineClient(std::uint16_t port) : socket_(io_) {
    socket_.connect({boost::asio::ip::make_address("127.0.0.1"), port});
    socket_.set_option(boost::asio::ip::tcp::no_delay(true));
  }
  void send(const std::string& data) { boost::asio::write(socket_, boost::asio::buffer(data)); }
  void close() {
    boost::system::error_code ignored;
    socket_.shutdown(boost::asio::ip::tcp::socket::shutdown_both, ignored);
    socket_.close(ignored);
  }
  /// The next line (without '\n'), or nullopt on timeout or when the server closed.
  std::optional<std::string> read_line(
      std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    std::optional<std::string> line;
    bool done = false;
    boost::asio::async_read_until(socket_, inbox_, '\n',
                                  [&](const boost::system::error_code& ec, std::size_t n) {
                                    done = true;
                                    if (ec) return;
                                    auto begin = boost::asio::buffers_begin(inbox_.data());
                                    line.emplace(begin, begin + static_cast<std::ptrdiff_t>(n - 1));
                                    inbox_.consume(n);
                                  });
    io_.restart();
    io_.run_for(timeout);
    if (!done) {
      socket_.cancel();
      io_.restart();
      io_.run();  // the cancelled read's handler
    }
    return line;
  }
  /// Reads lines until one contains `text`, giving up after max_lines lines or the timeout.
  std::optional<std::string> read_until_containing(
      const std::string& text, int max_lines = 100,
      std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    return read_until([&](const std::string& l) { return l.find(text) != std::string::npos; },
                      max_lines, timeout);
  }
  /// Reads lines until one starts with `prefix`, giving up after max_lines lines or the timeout.
  std::optional<std::string> read_until_prefix(
      const std::string& prefix, int max_lines = 100,
      std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    return read_until([&](const std::string& l) { return l.rfind(prefix, 0) == 0; }, max_lines,
                      timeout);
  }
  /// Reads lines until `wanted(line)`, giving up after max_lines lines or the timeout.
  template <class Wanted>
  std::optional<std::string> read_until(const Wanted& wanted, int max_lines,
                                        std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (int i = 0; i < max_lines; ++i) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      auto line = read_line(left);
      if (!line) return std::nullopt;
      if (wanted(*line)) return line;
    }
    return std::nullopt;
  }

 private:
  boost::asio::io_context io_;
  boost::asio::ip::tcp::socket socket_;
  boost::asio::streambuf inbox_;
};

/// "<robot> <seq> <t> <q1> 0 0 0 0 0\n" with t = 0.004 seq.
inline std::string state_line(const std::string& robot, long seq, double q1 = 0.0) {
  std::string s = robot + " " + std::to_string(seq) + " ";
  append_number(s, 0.004 * static_cast<double>(seq));
  s += " ";
  append_number(s, q1);
  return s + " 0 0 0 0 0\n";
}

}  // namespace capwatch::service::svctest
