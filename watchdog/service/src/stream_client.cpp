#include "capwatch/service/stream_client.hpp"

#include "capwatch/core/io/csv.hpp"
#include "capwatch/core/io/files.hpp"

#include <algorithm>
#include <boost/asio/io_context.hpp>
#include <boost/asio/read_until.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/streambuf.hpp>
#include <boost/asio/write.hpp>
#include <charconv>
#include <chrono>
#include <cmath>
#include <istream>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "capwatch/core/error.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/service/protocol.hpp"

namespace capwatch::service {

namespace asio = boost::asio;
using asio::ip::tcp;
using boost::system::error_code;

namespace {

// Decision lines are short; a longer one is not from a capwatch server.
constexpr std::size_t kMaxDecisionBytes = 4096;

// How long before its first row a client connects.
constexpr std::chrono::milliseconds kConnectAhead{100};

// The time field of "GO <t>" / "STOP <t> ...", NaN when absent.
double decision_time(std::string_view line) {
  const auto a = line.find(' ');
  if (a == std::string_view::npos) return std::nan("");
  auto b = line.find(' ', a + 1);
  if (b == std::string_view::npos) b = line.size();
  double t = std::nan("");
  std::from_chars(line.data() + a + 1, line.data() + b, t);
  return t;
}

class Streamer {
 public:
  Streamer(const Trajectory& traj, std::size_t robot, const StreamOptions& options,
           std::ostream& out)
      : traj_(traj),
        options_(options),
        out_(out),
        socket_(io_),
        timer_(io_),
        inbox_(kMaxDecisionBytes),
        first_col_(traj.offset(robot)),
        joints_(traj.joints_per_robot[robot]) {}

  StreamResult run() {
    // Row 0 is due at start_; from a shared start_at, rows already due are skipped so that a late
    // client joins the others at the same sequence number.
    const auto steady_now = std::chrono::steady_clock::now();
    start_ = steady_now;
    if (options_.start_at_unix_s) {
      const double system_now_s =
          std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch())
              .count();
      start_ += std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(*options_.start_at_unix_s - system_now_s));
      while (next_ < traj_.t_s.size() && due(next_) < steady_now) ++next_;
    }
    // Connect shortly before the first row is due: the server closes a connection that does not
    // identify (send a state) within its --identify-within.
    if (next_ < traj_.t_s.size()) std::this_thread::sleep_until(due(next_) - kConnectAhead);
    error_code ec;
    socket_.connect(options_.server, ec);
    if (ec) {
      // The stream's one output is this connection: not reaching it is exit 1, not an internal error.
      throw OutputError("cannot connect to " + options_.server.address().to_string() + ":" +
                        std::to_string(options_.server.port()) + ": " + ec.message());
    }
    socket_.set_option(tcp::no_delay(true), ec);
    if (options_.send_reset && !send("RESET\n")) return result_;
    read();
    if (next_ < traj_.t_s.size()) {
      schedule();
    } else {
      drain();
    }
    io_.run();
    return result_;
  }

 private:
  std::chrono::steady_clock::time_point due(std::size_t row) const {
    const double offset_s = options_.rate_hz > 0.0 ? static_cast<double>(row) / options_.rate_hz
                                                   : traj_.t_s[row] - traj_.t_s.front();
    return start_ + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                        std::chrono::duration<double>(offset_s));
  }

  // Late rows are sent at once rather than skipped: a gap in the sequence would be a fault.
  void schedule() {
    timer_.expires_at(due(next_));
    timer_.async_wait([this](const error_code& ec) {
      if (ec || finished_) return;
      send_row();
    });
  }

  void send_row() {
    const std::size_t row = next_;
    line_.assign(options_.robot).push_back(' ');
    line_ += std::to_string(row);
    line_ += ' ';
    append_number(line_, traj_.t_s[row]);
    const std::vector<double>& q = traj_.q_rad[row];
    for (std::size_t j = 0; j < joints_; ++j) {
      line_ += ' ';
      append_number(line_, q[first_col_ + j]);
    }
    line_ += '\n';
    if (!send(line_)) return;
    ++result_.rows_sent;
    last_sent_t_s_ = traj_.t_s[row];
    ++next_;
    if (next_ < traj_.t_s.size()) {
      schedule();
    } else {
      drain();
    }
  }

  bool send(const std::string& data) {
    error_code ec;
    asio::write(socket_, asio::buffer(data), ec);
    if (ec) {
      result_.server_closed = true;
      finish();
      return false;
    }
    return true;
  }

  void drain() {
    sending_done_ = true;
    timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
        std::chrono::duration<double>(options_.drain_s)));
    timer_.async_wait([this](const error_code& ec) {
      if (!ec) finish();
    });
  }

  void read() {
    asio::async_read_until(socket_, inbox_, '\n', [this](const error_code& ec, std::size_t n) {
      if (finished_) return;
      if (ec) {
        result_.server_closed = !sending_done_;
        finish();
        return;
      }
      std::string line(asio::buffers_begin(inbox_.data()),
                       asio::buffers_begin(inbox_.data()) + static_cast<std::ptrdiff_t>(n - 1));
      inbox_.consume(n);
      out_ << line << '\n' << std::flush;
      ++result_.decisions;
      if (line.rfind("STOP", 0) == 0) ++result_.stops;
      // Done when the decision on the last row sent has come back.
      if (sending_done_ && decision_time(line) >= last_sent_t_s_) {
        finish();
        return;
      }
      read();
    });
  }

  void finish() {
    if (finished_) return;
    finished_ = true;
    error_code ignored;
    timer_.cancel();
    socket_.shutdown(tcp::socket::shutdown_both, ignored);
    socket_.close(ignored);
  }

  const Trajectory& traj_;
  const StreamOptions& options_;
  std::ostream& out_;
  asio::io_context io_;
  tcp::socket socket_;
  asio::steady_timer timer_;
  asio::streambuf inbox_;
  std::size_t first_col_, joints_;
  std::chrono::steady_clock::time_point start_{};
  std::size_t next_ = 0;
  double last_sent_t_s_ = -std::numeric_limits<double>::infinity();
  bool sending_done_ = false;
  bool finished_ = false;
  std::string line_;
  StreamResult result_;
};

}  // namespace

StreamResult stream_trajectory(const Trajectory& trajectory, const StreamOptions& options,
                               std::ostream& out) {
  const auto& names = trajectory.robot_names;
  const auto it = std::find(names.begin(), names.end(), options.robot);
  if (it == names.end()) {
    std::string known;
    for (const std::string& n : names) known += (known.empty() ? "" : ", ") + n;
    throw InputError("--robot",
                     "'" + options.robot + "' is not in the trajectory (it has " + known + ")");
  }
  Streamer streamer(trajectory, static_cast<std::size_t>(it - names.begin()), options, out);
  return streamer.run();
}

Trajectory read_trajectory_any(const std::string& path) {
  const std::string text = read_text_file(path);
  std::istringstream in(text);
  CsvReader header(in, path);
  if (!header.next()) throw InputError(path, 1, "header", "file is empty");
  std::vector<std::string> robots;
  std::vector<std::size_t> joints;
  const auto& cols = header.fields();
  for (std::size_t c = 1; c < cols.size(); ++c) {
    const std::string_view col = cols[c];
    const auto dot = col.rfind(".q");
    const std::string_view robot = dot == std::string_view::npos ? "" : col.substr(0, dot);
    if (robot.empty()) {
      throw InputError(path, header.line(), "header column " + std::to_string(c + 1),
                       "'" + std::string(col) + "' is not <robot>.q<k>");
    }
    if (robots.empty() || robots.back() != robot) {
      robots.emplace_back(robot);
      joints.push_back(0);
    }
    ++joints.back();
  }
  // The reader checks the header against the layout found here: names, order and q1..qN numbering.
  std::istringstream again(text);
  return read_trajectory_csv(again, path, robots, joints);
}

}  // namespace capwatch::service
