// capwatch watchdog | stream: the paper's set-up (§4, Figure 2) as a TCP service and its robot
// client.
#include <boost/asio/signal_set.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <ostream>

#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/service/cell_evaluator.hpp"
#include "watchdog_flags.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/service/server.hpp"
#include "capwatch/service/stream_client.hpp"

namespace capwatch::cli {
namespace {

// Opening truncates: the caller has checked the path (check_stream_output_path) with every other
// output first.
std::ofstream open_output(const std::string& path, const char* flag) {
  std::ofstream f(path);
  if (!f) throw InputError(path, 0, flag, "cannot open for writing");
  return f;
}

po::options_description watchdog_command_options() {
  const service::ServiceConfig service_defaults;
  po::options_description desc("options");
  add_cell_flags(desc, true);
  add_watchdog_flags(desc, true, true);
  desc.add_options()(
      "listen", po::value<std::string>()->required(),
      "HOST:PORT or PORT (host 127.0.0.1; port 0 picks a free one, printed on stdout)")(
      "stale-after", po::value<double>()->default_value(service_defaults.stale_after_s),
      ("a robot silent for longer than this (s, server clock) is a fault; so is an evaluation "
       "that gives no verdict within it" +
       limit_help(limits::stale_after)).c_str())(
      "identify-within", po::value<double>()->default_value(service::kIdentifyWithinS),
      ("close a connection that sends neither a state line nor MONITOR within this (s), and a "
       "robot's that sends no accepted state for this long (or --stale-after, if longer)" +
       limit_help(limits::identify_within)).c_str())(
      "log", po::value<std::string>(),
      "JSON lines: every decision and reset, and each fault (a repeat of one kind from one "
      "connection once per latch)")(
      "latency-report", po::value<std::string>(),
      "write the end-to-end latency summary (JSON) here at exit")(
      "max-cycles", po::value<std::string>()->default_value("0"),
      ("exit after this many cycles (0: run until SIGINT or SIGTERM)" +
       limit_help(limits::max_cycles)).c_str())(
      "evaluation", po::value<std::string>()->default_value("worker"),
      "worker|inline: where a cycle is evaluated. worker: on a thread of its own, so that a call "
      "that hangs still gets STOP stale within --stale-after; inline: on the thread that reads the "
      "sockets, without the hand-off's two thread wake-ups (lower latency); a verdict later than "
      "--stale-after is discarded as stale with the input that queued meanwhile, but nothing is "
      "said while a call hangs (docs/service.md, \"Where the evaluation runs\")")(
      "realtime-priority", po::value<std::string>()->default_value("0"),
      ("run the server's answering thread under SCHED_FIFO at this priority (1-98; 0: the "
       "default scheduler; the threads and processes it starts keep the default). Needs "
       "CAP_SYS_NICE or an rtprio limit; refused (exit 2) without" +
       limit_help(limits::realtime_priority)).c_str());
  add_guard_flags(desc, "time box of one guarded cycle's distances in seconds (default: "
                        "--stale-after, so a failing worker is a STOP within the stale deadline)");
  return desc;
}

// The counters on stdout and, with --latency-report, the latency summary in its file.
void write_watchdog_summary(const service::WatchdogServer& server, const po::variables_map& vm,
                            std::ofstream& latency_file, Io io) {
  const service::ServiceCounters& c = server.counters();
  const stats::Distribution latency = server.latency_ns();
  std::string faults;
  for (std::size_t f = 0; f < service::kFaultCount; ++f) {
    faults += (f == 0 ? "" : ",") +
              json_string(std::string(service::to_string(static_cast<service::Fault>(f)))) + ":" +
              std::to_string(c.faults[f]);
  }
  io.out << "{\"cycles\":" << c.cycles << ",\"go\":" << c.go << ",\"lines\":" << c.lines
         << ",\"faults\":{" << faults << "},\"latency\":" << service::latency_json(latency)
         << "}\n";
  if (latency_file.is_open()) {
    latency_file << service::latency_json(latency) << "\n";
    check_stream(latency_file, vm["latency-report"].as<std::string>() + " (--latency-report)");
  }
}

}  // namespace

int cmd_watchdog(const std::vector<std::string>& args, Io io) {
  return guarded("watchdog", io, [&] {
    po::options_description desc = watchdog_command_options();
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch watchdog [--cell FILE] [--candidates FILE] [--pairs inter|all]\n"
            "         --backend B [--criterion C] [--skip-policy P] --listen HOST:PORT\n"
            "         [--stale-after S] [--identify-within S] [--log FILE] [--response-time T]\n"
            "         [--safety S] [--latency-report FILE] [--max-cycles N]\n"
            "         [--guard auto|on|off] [--guard-timeout S] [--evaluation worker|inline]\n"
            "         [--realtime-priority N]\n\n"
            "The central computer of the paper's cell: every robot streams lines\n"
            "'<robot> <seq> <t> <q1> ... <qN>'; once every robot has sent sequence number k, the\n"
            "watchdog cycle runs and every connection gets 'GO <t>' or 'STOP <t> <reason>'. Any\n"
            "fault latches STOP until a 'RESET' line followed by a complete fresh cycle (docs/service.md,\n"
            "\"Protocol\"). A listener that is no robot sends 'MONITOR'; a connection that\n"
            "identifies neither way within --identify-within is closed with a 'CLOSE' line.\n"
            "Prints the listening address first, a summary at exit.\n\n"
            "A backend that is not crash-safe (capwatch backends, last column) runs guarded: in a\n"
            "worker process, one round trip per cycle, within --guard-timeout; a worker that\n"
            "crashes or spins makes that cycle STOP backend_failure and a fresh worker takes the\n"
            "next. --guard off with such a backend is refused (exit 2): a library abort would\n"
            "take the service down and leave the robots without an answer.",
            vm, io)) {
      return kExitOk;
    }
    CellWatchdogOptions options = watchdog_options(vm);
    service::ServerOptions server_options;
    server_options.service.stale_after_s = number_flag(vm, "stale-after", limits::stale_after);
    // Without --guard-timeout a failing worker is a STOP within the stale deadline.
    if (!vm.count("guard-timeout")) {
      options.backend_options.guard_timeout_s = std::clamp(
          server_options.service.stale_after_s, kMinGuardTimeout_s, kMaxGuardTimeout_s);
    }
    server_options.identify_within_s = number_flag(vm, "identify-within", limits::identify_within);
    server_options.max_cycles =
        static_cast<std::uint64_t>(integer_flag(vm, "max-cycles", limits::max_cycles));
    const auto endpoint = service::parse_endpoint(vm["listen"].as<std::string>(), "--listen");
    const std::string evaluation = vm["evaluation"].as<std::string>();
    const std::optional<service::EvaluationThread> where =
        service::evaluation_thread_from_string(evaluation);
    if (!where) {
      throw InputError("--evaluation", "must be worker or inline, got " + quoted_excerpt(evaluation));
    }
    const int priority =
        static_cast<int>(integer_flag(vm, "realtime-priority", limits::realtime_priority));

    const Registry registry = make_registry();
    check_backend(registry, options.backend, "--backend");
    refuse_unguarded(registry, options.backend, options.backend_options.guard, "the service");
    WatchedCell w = load_watched_cell(vm);
    note(io, "watchdog", w.note);
    const std::size_t num_pairs = w.pairs.size();
    // Before any thread starts, so that the worker (and a guarded backend's) inherit the policy.
    if (priority > 0) service::use_realtime_scheduling(priority, "--realtime-priority");
    // By default the evaluation runs on a worker thread of its own: a backend call that never
    // returns cannot silence the server's staleness timer.
    const std::shared_ptr<service::CycleEvaluator> evaluator =
        service::make_service_evaluator(w.cell, std::move(w.pairs), options, registry, *where);

    // Both outputs are checked before either is opened (opening truncates): a file, a terminal,
    // /dev/null or a FIFO that a process reads (one without a reader would block the open before
    // the service listens), never one of the command's inputs, nor each other.
    for (const char* flag : {"log", "latency-report"}) {
      if (vm.count(flag)) {
        check_stream_output_path(vm[flag].as<std::string>(), std::string("--") + flag);
      }
    }
    // A log FIFO or standard output whose reader has gone must not end the service: SIGPIPE's
    // default action killed it at the next write, mid-stream, without a line. Ignored, the write
    // fails with EPIPE instead, which is reported as any failed write of the log (below) or of
    // standard output (exit 1), while the service goes on deciding. (Its sockets never raise it:
    // Asio sends with MSG_NOSIGNAL.)
    std::signal(SIGPIPE, SIG_IGN);
    std::ofstream log_file;
    if (vm.count("log")) {
      log_file = open_output(vm["log"].as<std::string>(), "--log");
      server_options.log = &log_file;
      server_options.on_log_failure = [&io, name = vm["log"].as<std::string>()](
                                          const std::string& what) {
        io.err << "capwatch watchdog: " << name << " (--log): writing " << what
               << " failed; the log is incomplete from there (the service goes on)" << std::endl;
      };
    }
    std::ofstream latency_file;
    if (vm.count("latency-report")) {
      latency_file = open_output(vm["latency-report"].as<std::string>(), "--latency-report");
    }

    boost::asio::io_context ioc;
    boost::asio::signal_set signals(ioc, SIGINT, SIGTERM);
    server_options.on_shutdown = [&signals] { signals.cancel(); };
    std::unique_ptr<service::WatchdogServer> server;
    try {
      server = std::make_unique<service::WatchdogServer>(ioc, endpoint, *evaluator, server_options);
    } catch (const boost::system::system_error& e) {
      throw InputError("--listen", "cannot listen on " + vm["listen"].as<std::string>() + ": " +
                                       e.code().message());
    }
    signals.async_wait([&](const boost::system::error_code& ec, int) {
      if (!ec) server->shutdown();
    });
    // Once every input is good and the server listens (bad input is one line).
    const std::vector<Criterion> criteria{options.watchdog.criterion};
    note(io, "watchdog", unused_flag_note(vm, {options.backend}, &criteria));
    note(io, "watchdog", runtime_backend_note(registry, options.backend));
    std::string robots;
    for (const service::RobotLimits& r : evaluator->robots()) robots += " " + r.name;
    io.out << "listening on " << endpoint.address().to_string() << ":" << server->port()
           << " robots" << robots << " pairs " << num_pairs << " backend " << options.backend
           << " evaluation " << service::to_string(*where);
    if (priority > 0) io.out << " realtime-priority " << priority;
    io.out << std::endl;
    ioc.run();

    write_watchdog_summary(*server, vm, latency_file, io);
    if (log_file.is_open()) check_stream(log_file, vm["log"].as<std::string>() + " (--log)");
    return kExitOk;
  });
}

int cmd_stream(const std::vector<std::string>& args, Io io) {
  return guarded("stream", io, [&] {
    po::options_description desc("options");
    desc.add_options()("trajectory", po::value<std::string>()->required(),
                       "trajectory CSV (header t,<robot>.q1,...)")(
        "connect", po::value<std::string>()->required(), "server HOST:PORT (or PORT: 127.0.0.1)")(
        "robot", po::value<std::string>()->required(), "the robot whose columns are sent")(
        "rate", po::value<double>()->default_value(0.0),
        ("rows per second (0: the file's own timestamps)" + limit_help(limits::rate)).c_str())(
        "start-at", po::value<double>(),
        "system-clock time (s since the epoch) of row 0; give every client the same value")(
        "reset", po::bool_switch(), "send RESET before the first state")(
        "drain", po::value<double>()->default_value(1.0),
        ("after the last row, wait up to this long (s) for its decision" +
         limit_help(limits::time_window)).c_str());
    po::variables_map vm;
    if (!parse_options(
            args, desc,
            "usage: capwatch stream --trajectory FILE --connect HOST:PORT --robot NAME [--rate "
            "HZ]\n"
            "         [--start-at UNIX_S] [--reset] [--drain S]\n\n"
            "Sends the robot's rows as '<robot> <row> <t> <q1> ... <qN>' in real time and prints\n"
            "every line the server sends, exactly, one per line. Exit 1 if the server closes the\n"
            "connection first.",
            vm, io)) {
      return kExitOk;
    }
    service::StreamOptions options;
    options.server = service::parse_endpoint(vm["connect"].as<std::string>(), "--connect");
    if (options.server.port() == 0) {
      throw InputError("--connect", "port 0 cannot be connected to (0 picks a free port only for "
                                    "capwatch watchdog --listen)");
    }
    check_not_empty(vm, "robot", "empty name");
    options.robot = vm["robot"].as<std::string>();
    options.rate_hz = number_flag(vm, "rate", limits::rate);
    if (vm.count("start-at")) {
      const double start_at = vm["start-at"].as<double>();
      if (!std::isfinite(start_at)) throw InputError("--start-at", "must be finite");
      options.start_at_unix_s = start_at;
    }
    options.send_reset = vm["reset"].as<bool>();
    options.drain_s = number_flag(vm, "drain", limits::time_window);
    const std::string path = vm["trajectory"].as<std::string>();
    const Trajectory trajectory = service::read_trajectory_any(path);
    if (trajectory.t_s.empty()) throw InputError(path, 0, "", "no rows");
    // The schedule is kept in steady-clock nanoseconds: a start or a last row more than a day
    // away would overflow it (and a schedule that long is not a stream anyone waits for).
    constexpr double kLongestSchedule_s = 86400.0;
    const double now_s =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    if (options.start_at_unix_s) {
      if (!(std::abs(*options.start_at_unix_s - now_s) <= kLongestSchedule_s)) {
        throw InputError("--start-at", format_double(*options.start_at_unix_s) +
                                           " is more than a day from now (" +
                                           format_double(now_s) + ")");
      }
    }
    const double span_s =
        options.rate_hz > 0.0
            ? static_cast<double>(trajectory.t_s.size() - 1) / options.rate_hz
            : trajectory.t_s.back() - trajectory.t_s.front();
    if (!(span_s <= kLongestSchedule_s)) {
      if (options.rate_hz > 0.0) {
        throw InputError("--rate", format_double(options.rate_hz) + " Hz spreads the " +
                                       std::to_string(trajectory.t_s.size()) +
                                       " rows over more than a day");
      }
      throw InputError(path, 0, "t", "the rows span more than a day (" + format_double(span_s) +
                                         " s); give --rate");
    }
    if (options.start_at_unix_s) {
      // Rows already due are skipped (a late client joins the others): a schedule already over
      // would send nothing and say nothing.
      if (*options.start_at_unix_s + span_s < now_s) {
        char ago[32];
        std::snprintf(ago, sizeof ago, "%.1f", now_s - *options.start_at_unix_s - span_s);
        throw InputError("--start-at", std::string("the schedule ended ") + ago +
                                           " s ago: every row is past, nothing would be sent");
      }
    }
    const service::StreamResult r = service::stream_trajectory(trajectory, options, io.out);
    if (r.server_closed) {
      io.err << "capwatch stream: the server closed the connection after " << r.rows_sent
             << " rows\n";
      return kExitFailure;
    }
    return kExitOk;
  });
}

}  // namespace capwatch::cli
