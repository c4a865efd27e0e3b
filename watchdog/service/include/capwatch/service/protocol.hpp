#pragma once
// The online watchdog service of the paper's §4 (Figure 2): each robot streams its joint states
// over TCP to a central computer, which runs the watchdog cycle and answers GO or STOP. This header
// is the protocol and its state machine, free of sockets and of the clock (time comes in as an
// argument), so that every rule is tested with an injected time; service_server.hpp puts it on
// Boost.Asio. README "The online watchdog service" is the protocol's reference.

#include <array>
#include <chrono>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "capwatch/core/watchdog.hpp"

namespace capwatch::service {

using Clock = std::chrono::steady_clock;

/// One robot as the service sees it: the name its client sends and its joint position limits
/// (rad or m, one entry per joint; the joint count is lower_rad.size()).
struct RobotLimits {
  std::string name;
  std::vector<double> lower_rad, upper_rad;
};

/// What the service runs once every robot has a state for a cycle. The service checks the line
/// syntax, the sequence, the freshness and the joint limits before calling evaluate(), so an
/// evaluator sees only finite, in-limit joint values.
class CycleEvaluator {
 public:
  virtual ~CycleEvaluator() = default;
  /// The robots in cell order; evaluate() gets their joints concatenated in this order.
  virtual const std::vector<RobotLimits>& robots() const = 0;
  /// Forgets the previous cycle (after a RESET): the next evaluate() has no history.
  virtual void reset() = 0;
  /// A fault came between the last cycle and the next: the next cycle must not measure speeds
  /// across it (CellWatchdog::invalidate).
  virtual void invalidate() = 0;
  /// One watchdog cycle at sensor time t_s (strictly increasing between calls).
  virtual WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) = 0;
  /// evaluate() with a time limit, which the service calls: nullopt when no verdict came within
  /// `limit` (the evaluation may still be running elsewhere, see WorkerEvaluator, and a call while
  /// it does answers nullopt at once). The default runs evaluate() to the end, however long.
  virtual std::optional<WatchdogVerdict> evaluate_within(std::span<const double> q_rad, double t_s,
                                                         Clock::duration limit) {
    (void)limit;
    return evaluate(q_rad, t_s);
  }
  /// Why the last evaluate_within() gave no verdict, as it stood when that call returned: true when
  /// an evaluation was still running (a worker's call past its limit, or one an earlier call left
  /// running), false when the verdict came after the limit and was discarded (an evaluator on the
  /// caller's thread). Meaningful only right after a nullopt.
  virtual bool left_running() const { return false; }
  /// A name for WatchdogVerdict::deciding_pair ("r1.link3-r2.link4").
  virtual std::string pair_name(int pair) const = 0;
};

/// Faults of the input stream. Each one answers STOP and latches the service (see WatchdogService).
enum class Fault : std::uint8_t {
  malformed,       ///< wrong field count, a field that is not a number, a bad sequence number
  unknown_robot,   ///< a robot name the cell does not have
  robot_conflict,  ///< a robot on two connections, or two robots on one connection
  bad_joint,       ///< a NaN, an infinite or an out-of-limit joint value
  sequence,        ///< a sequence number that skips or goes backwards; a robot too far ahead
  time,            ///< a sensor time that is not finite or does not increase; the states of one
                   ///< cycle stamped with different times; sensor time that ran ahead of the
                   ///< server's clock between two cycles
  stale,           ///< no state from a robot for longer than stale_after_s, a cycle that waited
                   ///< or was decided later than that after its oldest state was read, an
                   ///< evaluation that did not finish within stale_after_s, or a service thread
                   ///< held that long
  disconnect,      ///< a robot's connection closed
  oversized,       ///< a line longer than the connection's buffer (discarded up to its newline)
};
constexpr std::size_t kFaultCount = 9;
std::string_view to_string(Fault f);

/// How much faster than the server's steady clock a sensor clock may run over many cycles (beyond
/// the allowance of stale_after): 0.1 %, some ten times the drift of a free-running quartz clock.
inline constexpr double kMaxSensorClockRate = 1e-3;

struct ServiceConfig {
  /// A robot whose last state arrived longer ago than this (server clock) is stale; so is a cycle
  /// whose oldest state waited longer than this for the others. 5 periods at 250 Hz.
  double stale_after_s = 0.02;
  /// States a robot may be ahead of the others (per robot): 1 s at 250 Hz, far beyond stale_after,
  /// so a robot that is really behind is caught as stale first; the bound is for memory. A robot
  /// further ahead is a fault while running; while stopped its oldest states are dropped, so that a
  /// robot that streams alone (the others not yet connected) uses bounded memory.
  std::size_t max_pending_states = 256;
  /// The largest difference of the sensor times of the states of one cycle: a sequence number is
  /// one instant of the common sensor clock, so its states carry one time (to rounding).
  double max_time_spread_s = 1e-6;
};

/// What a connection has said it is: nothing yet (pending), a robot (its first well-formed state
/// line binds it), or a monitor (a `MONITOR` line: it only listens). The server closes connections
/// that stay pending too long and keeps a slot free for every robot that is not connected.
enum class ConnectionRole : std::uint8_t { pending, robot, monitor };

/// Everything the service reports. The transport sends `line` (with '\n') to every connection when
/// `broadcast`, and logs every event.
struct Decision {
  enum class Kind : std::uint8_t {
    cycle,            ///< a completed cycle: GO or STOP
    fault,            ///< a fault was detected
    reset_requested,  ///< a RESET line arrived while stopped
    reset,            ///< the latch was released (the cycle that follows is evaluated afresh)
  };
  Kind kind = Kind::cycle;
  bool broadcast = false;
  std::string line;  ///< "GO <t>" or "STOP <t> <reason> [<detail>]", no newline; empty if none
  double t_s = 0.0;  ///< cycle: its sensor time; otherwise the newest sensor time seen (or NaN)
  bool stop = true;
  bool latched =
      false;           ///< cycle: the service was stopped, so the watchdog's verdict was overridden
  std::string reason;  ///< a WatchdogVerdict reason ("predicted_contact"), a fault name, "latched"
  std::string detail;  ///< the deciding pair and margin, or what was wrong
  std::int64_t seq = -1;    ///< cycle: its sequence number
  WatchdogVerdict verdict;  ///< cycle: the watchdog's own verdict (also while latched)
  /// cycle: when the last state of the cycle arrived (the start of the end-to-end latency);
  /// otherwise when the event was detected.
  Clock::time_point arrival{};
  /// cycle: how long evaluate_within() took (the hand-off, the cycle and the way back).
  Clock::duration evaluation{};
};

class DecisionSink {
 public:
  virtual ~DecisionSink() = default;
  virtual void publish(const Decision& d) = 0;
  /// The service's thread was held for stale_after or longer (an evaluation without a verdict in
  /// that time: a worker's that still runs, or one on this thread whose verdict came late): every
  /// line that queued meanwhile would be read as if it had just arrived, so the
  /// transport discards what it holds and what the kernel has queued for every connection, up to
  /// the end of the line in progress (WatchdogServer). Called before the fault is published: the
  /// transport holds the lines it is given until it has discarded, so that no client answers a
  /// line about the stall before the discard and loses its answer with the stale input.
  virtual void discard_queued_input() {}
};

struct ServiceCounters {
  std::uint64_t lines = 0;              ///< lines received, including bad ones
  std::uint64_t states = 0;             ///< states accepted into a robot's queue
  std::uint64_t cycles = 0;             ///< cycles evaluated
  std::uint64_t go = 0;                 ///< cycles answered GO
  std::uint64_t dropped_states = 0;     ///< states that could never complete a cycle
  std::uint64_t suppressed_faults = 0;  ///< repeated faults not broadcast again (still counted)
  std::array<std::uint64_t, kFaultCount> faults{};
  std::uint64_t fault_count(Fault f) const { return faults[static_cast<std::size_t>(f)]; }
};

/// The protocol state machine (README "The online watchdog service"):
///
/// - A line is `<robot> <seq> <t> <q1> ... <qN>` (N = that robot's joint count, fields separated by
///   blanks), `RESET`, or `MONITOR`. A connection is bound to the robot of its first state line;
///   one that sends MONITOR first is a monitor (it receives every decision and sends nothing else).
/// - Cycle k is the set of states with sequence number k, one per robot: the sequence number is the
///   index of the common sensor clock, so every state of a cycle was sampled at the same instant
///   and eq. (4)'s velocities difference two instants one period apart for every robot. The cycle's
///   time is the largest t among its states. A cycle is evaluated as soon as its last state
///   arrives; states of a robot that is ahead wait in a bounded queue.
/// - Starts stopped, with a reset pending. Any fault, and any watchdog STOP other than no_history,
///   latches STOP; while latched every cycle is still evaluated (and logged) but answered
///   `STOP <t> latched <reason>`. A RESET line (from any connection) arms a reset; the latch is
///   released at the first cycle whose states all arrived after the RESET, fresh. A fault before
///   then cancels the reset.
///
/// Not thread safe; the transport calls it from one thread.
class WatchdogService {
 public:
  using ConnectionId = std::uint64_t;

  WatchdogService(CycleEvaluator& evaluator, ServiceConfig config, DecisionSink& sink,
                  Clock::time_point now);

  /// One line without its newline (a trailing '\r' is ignored). A connection is known from its
  /// first event on.
  void on_line(ConnectionId c, std::string_view line, Clock::time_point now);
  /// A line longer than the transport's buffer; its bytes up to the next newline are discarded.
  void on_oversized(ConnectionId c, std::size_t limit_bytes, Clock::time_point now);
  /// why: appended to the detail of a robot's disconnect fault ("" for a plain close).
  void on_close(ConnectionId c, std::string_view why, Clock::time_point now);
  /// Staleness check; the transport calls it every tick_period().
  void on_tick(Clock::time_point now);
  /// The transport's thread has been busy for `held` (>= stale_after) since it read the input it is
  /// serving, or since its timer fired (a log that blocked, a burst of cycles): whatever queued
  /// meanwhile would be read as if it had just arrived. DecisionSink::discard_queued_input, then
  /// a stale fault.
  void on_held(Clock::duration held, Clock::time_point now);
  /// The transport's clock after it served a line: the decision time of the cycles that follow in
  /// the same read counts everything the thread did since the read (sends and log writes as well
  /// as evaluations), not only the evaluations.
  void on_served(Clock::time_point now) { busy_until_ = std::max(busy_until_, now); }

  /// What connection c has identified as (pending for a connection the service has not seen).
  ConnectionRole role(ConnectionId c) const;
  /// How long the robot bound to connection c has sent no accepted state (since it bound, if none
  /// yet); zero for any other connection.
  Clock::duration robot_silent_for(ConnectionId c, Clock::time_point now) const;
  /// Robots of the cell not bound to a connection.
  std::size_t robots_absent() const;
  /// Their names, blank-separated.
  std::string absent_robot_names() const;
  std::size_t robot_count() const { return robots_.size(); }

  /// A quarter of stale_after (at least 1 ms): a silent robot is caught within 1.25 stale_after.
  Clock::duration tick_period() const;
  /// stale_after_s on the service's clock: an evaluation's time limit, and the transport's measure
  /// of a held thread.
  Clock::duration stale_after() const { return stale_after_; }

  bool stopped() const { return stopped_; }
  bool reset_pending() const { return reset_armed_; }
  const std::string& latched_reason() const { return latched_reason_; }
  const ServiceCounters& counters() const { return counters_; }
  const ServiceConfig& config() const { return config_; }

 private:
  struct Robot {
    RobotLimits limits;
    std::size_t joints = 0;
    bool connected = false;
    ConnectionId connection = 0;
    bool have_seq = false;  // a state line has set the stream's baseline
    std::int64_t last_seq = 0;
    double last_t_s = 0.0;
    bool have_data = false;  // a state was accepted on the current connection
    Clock::time_point last_arrival{};
    bool stale_reported = false;
    Clock::time_point bound_at{};  // when the current connection bound the robot
    // Queue of accepted states not yet in a cycle: a ring of max_pending_states slots.
    std::vector<std::int64_t> q_seq;
    std::vector<double> q_t_s;
    std::vector<Clock::time_point> q_arrival;
    std::vector<double> q_rad;  // slot-major, `joints` values per slot
    std::size_t head = 0, size = 0;
    std::vector<double> scratch_rad;  // the line being parsed
  };
  struct Connection {
    ConnectionId id = 0;
    int robot = -1;                   // bound robot index, -1 while unbound
    bool monitor = false;             // sent MONITOR (and no state)
    std::uint32_t reported_mask = 0;  // faults already broadcast for it since the latch engaged
  };

  // A well-formed state line; its joint values are in the robot's scratch_rad.
  struct ParsedState {
    int robot = -1;
    std::int64_t seq = 0;
    double t_s = 0.0;
  };
  struct LineFault {
    Fault fault;
    std::string detail;
  };
  // The states at the heads of the queues, taken for one cycle.
  struct CycleStates {
    double t_s;
    double earliest_t_s;       // the smallest sensor time among them
    const Robot* earliest;     // its robot
    const Robot* latest;       // the robot of t_s
    Clock::time_point oldest;  // arrival of the state that waited longest
    const Robot* waited;       // its robot
  };

  Connection* connection(ConnectionId c);
  void handle_state(Connection& conn, std::string_view line, Clock::time_point now);
  std::variant<ParsedState, LineFault> parse_state(const Connection& conn, std::string_view line);
  void bind(Connection& conn, int robot, Clock::time_point now);
  bool accept_sequence_and_time(Connection& conn, Robot& r, std::int64_t seq, double t_s,
                                Clock::time_point now);
  bool accept_joints(Connection& conn, const Robot& r, Clock::time_point now);
  void enqueue(Connection& conn, Robot& r, std::int64_t seq, double t_s, Clock::time_point now);
  void handle_reset(Clock::time_point now);
  // The reused decision_, reset for an event that is not a cycle: STOP, no line, no verdict.
  Decision& begin_event(Decision::Kind kind, double t_s, bool latched, std::int64_t seq,
                        Clock::time_point now);
  void fault(Fault f, Connection* source, std::string detail, Clock::time_point now);
  void latch(std::string reason);
  /// How far the sensor time t_s read at `now` leads the server's clock since the session's first
  /// cycle, while the base of the lead settles; 0 once it has settled.
  double settling_lead_s(double t_s, Clock::time_point now) const;
  void push_state(Robot& r, std::int64_t seq, double t_s, Clock::time_point now);
  void drop_front(Robot& r);
  void try_cycles(Clock::time_point now);
  void run_cycle(std::int64_t seq, Clock::time_point now);
  CycleStates pop_cycle_states(Clock::time_point now);
  // The cycle's sensor times against each other and against the server's clock (Fault::time).
  bool check_cycle_times(std::int64_t seq, const CycleStates& states, Clock::time_point now);
  // A robot silent for longer than stale_after (on_tick, and a state that ends the silence).
  void report_silence(Robot& r, Clock::time_point now);
  void publish_reset(std::int64_t seq, double t_s, Clock::time_point now);
  // anchor: the cycle passed its time and freshness checks, so the next cycle's time check may
  // compare with it.
  void publish_cycle(std::int64_t seq, double t_s, Clock::time_point now,
                     Clock::time_point oldest, bool anchor);
  std::string robot_label(const Connection& conn) const;

  CycleEvaluator& evaluator_;
  ServiceConfig config_;
  DecisionSink& sink_;
  std::vector<Robot> robots_;
  std::vector<Connection> connections_;
  std::vector<double> cycle_q_rad_;

  bool stopped_ = true;
  std::string latched_reason_ = "startup";
  bool reset_armed_ = true;
  Clock::time_point reset_armed_at_{};
  double newest_t_s_;
  ServiceCounters counters_;
  Decision decision_;  // reused so that a cycle's strings keep their capacity
  bool evaluation_overdue_ = false;  // the last evaluation gave no verdict within stale_after
  Clock::duration stale_after_{};    // config_.stale_after_s, converted once (stale_after())
  // How far the service's thread has got past the `now` of the input it serves: each evaluation
  // adds its duration, so that cycles decided one after another from one read are not all timed
  // at that read.
  Clock::time_point busy_until_{};
  // A cycle's sensor time and the server time it was read at: a reference of the time checks.
  struct ClockMark {
    std::int64_t seq = 0;
    double t_s = 0.0;
    Clock::time_point read{};
    /// Sensor time since the mark, of a cycle stamped t_s; server time since it, read at `now`.
    double sensor_since(double t) const { return t - t_s; }
    double server_since(Clock::time_point now) const {
      return std::chrono::duration<double>(now - read).count();
    }
    /// How far a cycle stamped t, read at `now`, leads the server's clock since the mark.
    double lead_s(double t, Clock::time_point now) const {
      return sensor_since(t) - server_since(now);
    }
  };
  // The previous cycle, for the time check of the next (none after a fault or a reset: the
  // watchdog does not difference across those either).
  bool have_cycle_clock_ = false;
  ClockMark cycle_clock_;
  // The base of the rule that bounds the sensor clock's lead over any number of cycles: the
  // cycle read most promptly for its sensor time among those of the first stale_after of server
  // time since the cycle clock was last lost (a fault, a reset, the start), so that a first cycle
  // read late (a client that stalled, then sent what was due at once) is not the base, but none
  // that leads the first by more than stale_after; after that span, any cycle that falls behind
  // the base's sensor time, so that a lag is no credit for a later lead.
  Clock::time_point session_settled_at_{};
  ClockMark session_base_;
  // The first cycle since the cycle clock was last lost: while the base settles, the lead is also
  // measured from it, and a cycle that leads it by more than stale_after is not answered GO.
  ClockMark session_first_;
  // The service's base: the first session's, once settled, for the whole run (a RESET gives the
  // clock no new allowance; check_cycle_times).
  bool service_clock_final_ = false;
  ClockMark service_base_;
};

/// Shortest text that parses back to the same double; "nan", "inf", "-inf" for the others.
void append_number(std::string& out, double v);

}  // namespace capwatch::service
