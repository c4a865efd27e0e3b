#pragma once
// The robot side of the watchdog service: one robot's joint states from a trajectory file, sent in
// real time as protocol lines, and the decisions printed as they come back.

#include <boost/asio/ip/tcp.hpp>
#include <cstdint>
#include <iosfwd>
#include <optional>
#include <string>

#include "capwatch/watchdog/trajectory.hpp"

namespace capwatch::service {

struct StreamOptions {
  boost::asio::ip::tcp::endpoint server;
  std::string robot;  ///< a robot of the trajectory (and of the server's cell)
  /// Rows per second; 0 sends row i at the file's own time t_i - t_0.
  double rate_hz = 0.0;
  /// System-clock time (s since the epoch) at which row 0 is due. Clients of one cell that are
  /// given the same value send rows of equal sequence number at the same instant, wherever and
  /// whenever they were started: rows already due when the client starts are not sent, so a client
  /// that (re)connects late joins the others in step. Empty: now.
  std::optional<double> start_at_unix_s;
  /// Send `RESET` before the first state (a client that rejoins after a fault).
  bool send_reset = false;
  /// After the last row, how long to wait for the decisions still to come.
  double drain_s = 1.0;
};

struct StreamResult {
  std::size_t rows_sent = 0;
  std::size_t decisions = 0;   ///< lines received
  std::size_t stops = 0;       ///< of those, lines starting with STOP
  bool server_closed = false;  ///< the server closed the connection before the end
};

/// Streams robot `options.robot`'s columns of `trajectory` as lines `<robot> <row> <t> <q...>` and
/// writes every line received to `out`, exactly, one per line, flushed. Throws InputError for a
/// robot the trajectory does not have, std::runtime_error when the server cannot be reached.
StreamResult stream_trajectory(const Trajectory& trajectory, const StreamOptions& options,
                               std::ostream& out);

/// Reads a trajectory file of any robots: their names and joint counts come from its header
/// (`t,<robot>.q1,...,<robot>.qN,...`). Throws InputError like read_trajectory_csv.
Trajectory read_trajectory_any(const std::string& path);

}  // namespace capwatch::service
