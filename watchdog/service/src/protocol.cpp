#include "capwatch/service/protocol.hpp"

#include "capwatch/core/parse.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>
#include <variant>

#include "capwatch/core/format.hpp"

namespace capwatch::service {
namespace {

constexpr std::array<std::string_view, kFaultCount> kFaultNames{
    "malformed", "unknown_robot", "robot_conflict", "bad_joint", "sequence",
    "time",      "stale",         "disconnect",     "oversized"};

bool is_blank(char c) { return c == ' ' || c == '\t'; }

// Fields of a line separated by runs of blanks, without allocation.
class Fields {
 public:
  explicit Fields(std::string_view line) : rest_(line) {}
  std::string_view next() {
    std::size_t i = 0;
    while (i < rest_.size() && is_blank(rest_[i])) ++i;
    std::size_t j = i;
    while (j < rest_.size() && !is_blank(rest_[j])) ++j;
    const std::string_view field = rest_.substr(i, j - i);
    rest_.remove_prefix(j);
    return field;
  }

 private:
  std::string_view rest_;
};

std::size_t count_fields(std::string_view line) {
  std::size_t n = 0;
  bool in_field = false;
  for (const char c : line) {
    if (is_blank(c)) {
      in_field = false;
    } else if (!in_field) {
      in_field = true;
      ++n;
    }
  }
  return n;
}

bool parse_sequence(std::string_view field, std::int64_t& out) {
  const char* end = field.data() + field.size();
  const auto [ptr, ec] = std::from_chars(field.data(), end, out);
  return !field.empty() && ec == std::errc{} && ptr == end && out >= 0;
}

std::string seconds(Clock::duration d) {
  std::string s;
  append_number(s, std::round(std::chrono::duration<double>(d).count() * 1e6) / 1e6);
  return s + " s";
}

// The same for a span of sensor time in seconds (a double).
std::string seconds_text(double s) {
  return seconds(std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s)));
}

}  // namespace

std::string_view to_string(Fault f) { return kFaultNames[static_cast<std::size_t>(f)]; }

void append_number(std::string& out, double v) {
  if (std::isnan(v)) {
    out += "nan";
    return;
  }
  if (std::isinf(v)) {
    out += v > 0 ? "inf" : "-inf";
    return;
  }
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, ptr);
}

WatchdogService::WatchdogService(CycleEvaluator& evaluator, ServiceConfig config,
                                 DecisionSink& sink, Clock::time_point now)
    : evaluator_(evaluator),
      config_(config),
      sink_(sink),
      reset_armed_at_(now),
      newest_t_s_(std::numeric_limits<double>::quiet_NaN()) {
  if (!(config_.stale_after_s > 0.0) || !std::isfinite(config_.stale_after_s)) {
    throw std::invalid_argument("WatchdogService: stale_after_s must be positive");
  }
  stale_after_ = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(config_.stale_after_s));
  if (config_.max_pending_states < 1) {
    throw std::invalid_argument("WatchdogService: max_pending_states must be at least 1");
  }
  std::size_t total_joints = 0;
  for (const RobotLimits& limits : evaluator_.robots()) {
    if (limits.lower_rad.size() != limits.upper_rad.size() || limits.lower_rad.empty()) {
      throw std::invalid_argument("WatchdogService: robot " + limits.name +
                                  " needs one lower and one upper limit per joint");
    }
    Robot r;
    r.limits = limits;
    r.joints = limits.lower_rad.size();
    r.q_seq.resize(config_.max_pending_states);
    r.q_t_s.resize(config_.max_pending_states);
    r.q_arrival.resize(config_.max_pending_states);
    r.q_rad.resize(config_.max_pending_states * r.joints);
    r.scratch_rad.resize(r.joints);
    total_joints += r.joints;
    robots_.push_back(std::move(r));
  }
  if (robots_.empty()) throw std::invalid_argument("WatchdogService: no robots");
  cycle_q_rad_.resize(total_joints);
}

Clock::duration WatchdogService::tick_period() const {
  const auto quarter = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(config_.stale_after_s / 4.0));
  return std::max<Clock::duration>(quarter, std::chrono::milliseconds(1));
}

WatchdogService::Connection* WatchdogService::connection(ConnectionId c) {
  for (Connection& conn : connections_) {
    if (conn.id == c) return &conn;
  }
  connections_.push_back(Connection{c, -1, false, 0});
  return &connections_.back();
}

std::string WatchdogService::robot_label(const Connection& conn) const {
  if (conn.robot >= 0) return robots_[static_cast<std::size_t>(conn.robot)].limits.name;
  return "connection " + std::to_string(conn.id);
}

void WatchdogService::on_line(ConnectionId c, std::string_view line, Clock::time_point now) {
  ++counters_.lines;
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  Connection& conn = *connection(c);
  Fields probe(line);
  const std::string_view first = probe.next();
  if (first == "RESET" && probe.next().empty()) {
    handle_reset(now);
    return;
  }
  if (first == "MONITOR" && probe.next().empty() && conn.robot < 0) {
    conn.monitor = true;
    return;
  }
  handle_state(conn, line, now);
}

void WatchdogService::handle_state(Connection& conn, std::string_view line, Clock::time_point now) {
  // A monitor listens only (docs/service.md): a state from it (a console or a logger replaying
  // data) is a fault, never a robot's state.
  if (conn.monitor) {
    fault(Fault::robot_conflict, &conn,
          "connection " + std::to_string(conn.id) + " said MONITOR and sent a state line", now);
    return;
  }
  auto parsed = parse_state(conn, line);
  if (auto* bad = std::get_if<LineFault>(&parsed)) {
    fault(bad->fault, &conn, std::move(bad->detail), now);
    return;
  }
  const ParsedState& state = std::get<ParsedState>(parsed);
  Robot& r = robots_[static_cast<std::size_t>(state.robot)];
  // Bound by its first well-formed state line: a garbage line that happens to start with a robot
  // name does not claim the robot.
  if (conn.robot < 0) bind(conn, state.robot, now);
  if (!accept_sequence_and_time(conn, r, state.seq, state.t_s, now)) return;
  if (!accept_joints(conn, r, now)) return;
  enqueue(conn, r, state.seq, state.t_s, now);
}

std::variant<WatchdogService::ParsedState, WatchdogService::LineFault>
WatchdogService::parse_state(const Connection& conn, std::string_view line) {
  Fields fields(line);
  const std::string_view name = fields.next();
  if (name.empty()) return LineFault{Fault::malformed, robot_label(conn) + ": empty line"};
  const auto it = std::find_if(robots_.begin(), robots_.end(),
                               [&](const Robot& r) { return r.limits.name == name; });
  if (it == robots_.end()) {
    return LineFault{Fault::unknown_robot, quoted_excerpt(name) + " is not a robot of the cell"};
  }
  ParsedState state;
  state.robot = static_cast<int>(it - robots_.begin());
  Robot& r = *it;
  if (conn.robot < 0 && r.connected) {
    return LineFault{Fault::robot_conflict, r.limits.name + " already streams on connection " +
                                                std::to_string(r.connection)};
  }
  if (conn.robot >= 0 && conn.robot != state.robot) {
    return LineFault{Fault::robot_conflict, "the connection of " + robot_label(conn) +
                                                " sent a state for " + r.limits.name};
  }

  const std::size_t expected = 3 + r.joints;
  const std::size_t got = count_fields(line);
  if (got != expected) {
    return LineFault{Fault::malformed, r.limits.name + ": expected " + std::to_string(expected) +
                                           " fields, got " + std::to_string(got)};
  }
  const std::string_view seq_field = fields.next();
  if (!parse_sequence(seq_field, state.seq)) {
    return LineFault{Fault::malformed, r.limits.name + ": sequence number " +
                                           quoted_excerpt(seq_field) +
                                           " is not a non-negative integer"};
  }
  const std::string_view t_field = fields.next();
  // nan and inf parse: they are data that must stop, not syntax errors.
  if (const char* why = number_problem(t_field, state.t_s); *why != '\0') {
    return LineFault{Fault::malformed, r.limits.name + ": time " + quoted_excerpt(t_field) + why};
  }
  for (std::size_t j = 0; j < r.joints; ++j) {
    const std::string_view q_field = fields.next();
    if (const char* why = number_problem(q_field, r.scratch_rad[j]); *why != '\0') {
      return LineFault{Fault::malformed, r.limits.name + ": q" + std::to_string(j + 1) + " " +
                                             quoted_excerpt(q_field) + why};
    }
  }
  return state;
}

void WatchdogService::bind(Connection& conn, int robot, Clock::time_point now) {
  Robot& r = robots_[static_cast<std::size_t>(robot)];
  conn.robot = robot;
  r.connected = true;
  r.connection = conn.id;
  r.have_seq = false;
  r.have_data = false;
  r.stale_reported = false;
  r.size = 0;
  r.bound_at = now;
}

bool WatchdogService::accept_sequence_and_time(Connection& conn, Robot& r, std::int64_t seq,
                                               double t_s, Clock::time_point now) {
  // The stream's baseline follows every well-formed line, faulty or not, so that a robot that
  // resumes a consistent stream after a fault can be reset without reconnecting.
  const bool had_seq = r.have_seq;
  const std::int64_t last_seq = r.last_seq;
  const double last_t_s = r.last_t_s;
  r.have_seq = true;
  r.last_seq = seq;
  if (std::isfinite(t_s)) r.last_t_s = t_s;
  // seq - 1, not last_seq + 1: seq is at least 0, last_seq may be INT64_MAX (no overflow).
  if (had_seq && seq - 1 != last_seq) {
    counters_.dropped_states += r.size;
    r.size = 0;  // the queued states precede a gap: no cycle can use them with the new ones
    const std::string what = seq <= last_seq
                                 ? "goes backwards"
                                 : "skips " + std::to_string(seq - last_seq - 1) + " state(s)";
    fault(Fault::sequence, &conn,
          r.limits.name + ": seq " + std::to_string(seq) + " after " + std::to_string(last_seq) +
              " " + what,
          now);
    return false;
  }
  if (!std::isfinite(t_s) || (had_seq && !(t_s > last_t_s))) {
    std::string detail = r.limits.name + ": t=";
    append_number(detail, t_s);
    if (std::isfinite(t_s)) {
      detail += " does not increase (previous ";
      append_number(detail, last_t_s);
      detail += ")";
    } else {
      detail += " is not finite";
    }
    fault(Fault::time, &conn, detail, now);
    return false;
  }
  return true;
}

bool WatchdogService::accept_joints(Connection& conn, const Robot& r, Clock::time_point now) {
  for (std::size_t j = 0; j < r.joints; ++j) {
    const double q = r.scratch_rad[j];
    const double lo = r.limits.lower_rad[j], hi = r.limits.upper_rad[j];
    if (std::isfinite(q) && q >= lo && q <= hi) continue;
    std::string detail = r.limits.name + ".q" + std::to_string(j + 1) + "=";
    append_number(detail, q);
    if (std::isfinite(q)) {
      detail += " outside [";
      append_number(detail, lo);
      detail += ", ";
      append_number(detail, hi);
      detail += "]";
    }
    fault(Fault::bad_joint, &conn, detail, now);
    return false;
  }
  return true;
}

void WatchdogService::enqueue(Connection& conn, Robot& r, std::int64_t seq, double t_s,
                              Clock::time_point now) {
  // A silence that this state ends before the timer's next tick has seen it is still a silence.
  report_silence(r, now);
  r.have_data = true;
  r.last_arrival = now;
  r.stale_reported = false;
  if (!(newest_t_s_ >= t_s)) newest_t_s_ = t_s;
  ++counters_.states;
  if (r.size == config_.max_pending_states) {
    if (!stopped_) {
      std::string behind;
      for (const Robot& other : robots_) {
        if (other.size == 0) behind = other.limits.name;
      }
      fault(Fault::sequence, &conn,
            r.limits.name + " is " + std::to_string(r.size) + " states ahead of " + behind, now);
    }
    drop_front(r);
  }
  push_state(r, seq, t_s, now);
  try_cycles(now);
}

void WatchdogService::push_state(Robot& r, std::int64_t seq, double t_s, Clock::time_point now) {
  const std::size_t slot = (r.head + r.size) % config_.max_pending_states;
  r.q_seq[slot] = seq;
  r.q_t_s[slot] = t_s;
  r.q_arrival[slot] = now;
  std::copy(r.scratch_rad.begin(), r.scratch_rad.end(), r.q_rad.begin() + slot * r.joints);
  ++r.size;
}

void WatchdogService::drop_front(Robot& r) {
  r.head = (r.head + 1) % config_.max_pending_states;
  --r.size;
  ++counters_.dropped_states;
}

void WatchdogService::try_cycles(Clock::time_point now) {
  while (true) {
    std::int64_t newest_front = -1;
    for (const Robot& r : robots_) {
      if (r.size == 0) return;
      newest_front = std::max(newest_front, r.q_seq[r.head]);
    }
    // Each robot's queue holds consecutive sequence numbers, so a state older than another robot's
    // oldest can never be matched. This happens only while stopped: after a cycle every queue
    // resumes at the next number, and anything that breaks that (a gap, a reconnect) is a fault.
    bool aligned = true;
    for (Robot& r : robots_) {
      while (r.size > 0 && r.q_seq[r.head] < newest_front) drop_front(r);
      aligned = aligned && r.size > 0;
    }
    if (!aligned) return;
    run_cycle(newest_front, now);
  }
}

void WatchdogService::run_cycle(std::int64_t seq, Clock::time_point now) {
  const CycleStates states = pop_cycle_states(now);
  ++counters_.cycles;
  const bool times_ok = check_cycle_times(seq, states, now);

  const auto stale_after = std::chrono::duration<double>(config_.stale_after_s);
  const bool fresh = now - states.oldest <= stale_after;
  if (!fresh) {
    Connection* source = connection(states.waited->connection);
    fault(Fault::stale, source,
          "cycle " + std::to_string(seq) + ": " + states.waited->limits.name + "'s state waited " +
              seconds(now - states.oldest) + " for the others",
          now);
  }
  if (stopped_ && reset_armed_ && fresh && states.oldest > reset_armed_at_) {
    publish_reset(seq, states.t_s, now);
  }
  publish_cycle(seq, states.t_s, now, states.oldest, times_ok && fresh);
}

// Eq. (4) divides by the difference of two cycles' sensor times, so they are checked, not trusted:
// the states of one cycle must carry one time (a sequence number is one instant), and the sensor
// clock must not run ahead of the server's between two cycles by more than stale_after (a clock
// that claims a long time between states read a period apart would make every speed small).
// Sensor time running slower than the server's only makes speeds larger.
bool WatchdogService::check_cycle_times(std::int64_t seq, const CycleStates& states,
                                        Clock::time_point now) {
  std::string detail;
  if (states.t_s - states.earliest_t_s > config_.max_time_spread_s) {
    detail = "cycle " + std::to_string(seq) + ": " + states.earliest->limits.name + " t=";
    append_number(detail, states.earliest_t_s);
    detail += " but " + states.latest->limits.name + " t=";
    append_number(detail, states.t_s);
    detail += " (one sequence number is one instant)";
  } else if (have_cycle_clock_) {
    const double sensor_s = cycle_clock_.sensor_since(states.t_s);
    const double server_s = cycle_clock_.server_since(now);
    if (sensor_s > server_s + config_.stale_after_s) {
      detail = "cycle " + std::to_string(seq) + ": sensor time advanced " + seconds_text(sensor_s) +
               " in " + seconds(now - cycle_clock_.read) + " of server time";
    }
  }
  // Over many cycles: each one within the allowance could still let the sensor clock run ahead
  // without bound (5 times the server's clock at 250 Hz passed every cycle's test). From a base,
  // the sensor clock may lead by stale_after plus a rate far above any real clock's drift
  // (kMaxSensorClockRate). Two bases: the session's, once it has settled (publish_cycle: then the
  // cycle furthest behind the server's clock), and over the service's whole run, across resets
  // and faults, the first session's (lag is credit there: a client whose states fell behind and
  // caught up is back where it was, but no session adds to the lead).
  // (The message is built only for a fault: this runs every cycle.)
  const auto beyond_allowance = [&](const ClockMark& base, const char* since, const char* why) {
    const double sensor_s = base.sensor_since(states.t_s);
    if (sensor_s > base.server_since(now) * (1.0 + kMaxSensorClockRate) + config_.stale_after_s) {
      detail = "cycle " + std::to_string(seq) + ": sensor time advanced " + seconds_text(sensor_s) +
               " in " + seconds(now - base.read) + " of server time since " + since +
               std::to_string(base.seq) + " (more than --stale-after plus 0.1%: " + why + ")";
    }
  };
  if (detail.empty() && have_cycle_clock_ && now > session_settled_at_) {
    beyond_allowance(session_base_, "cycle ", "the states came late, or the clock runs fast");
  }
  if (detail.empty() && service_clock_final_) {
    beyond_allowance(service_base_, "the first session's cycle ",
                     "a RESET gives the clock no new allowance");
  }
  if (detail.empty()) return true;
  fault(Fault::time, connection(states.latest->connection), std::move(detail), now);
  return false;
}

WatchdogService::CycleStates WatchdogService::pop_cycle_states(Clock::time_point now) {
  CycleStates states{-std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity(), nullptr, nullptr, now, nullptr};
  std::size_t offset = 0;
  for (Robot& r : robots_) {
    const std::size_t slot = r.head;
    if (r.q_t_s[slot] > states.t_s) {
      states.t_s = r.q_t_s[slot];
      states.latest = &r;
    }
    if (r.q_t_s[slot] < states.earliest_t_s) {
      states.earliest_t_s = r.q_t_s[slot];
      states.earliest = &r;
    }
    if (r.q_arrival[slot] <= states.oldest) {
      states.oldest = r.q_arrival[slot];
      states.waited = &r;
    }
    std::copy_n(r.q_rad.begin() + slot * r.joints, r.joints, cycle_q_rad_.begin() + offset);
    offset += r.joints;
    r.head = (r.head + 1) % config_.max_pending_states;
    --r.size;
  }
  return states;
}

// An armed RESET releases the latch with the first fresh cycle whose states all came after it.
void WatchdogService::publish_reset(std::int64_t seq, double t_s, Clock::time_point now) {
  stopped_ = false;
  reset_armed_ = false;
  latched_reason_.clear();
  for (Connection& c : connections_) c.reported_mask = 0;
  evaluator_.reset();
  have_cycle_clock_ = false;
  Decision& d = begin_event(Decision::Kind::reset, t_s, false, seq, now);
  d.reason = "reset";
  sink_.publish(d);
}

void WatchdogService::publish_cycle(std::int64_t seq, double t_s, Clock::time_point now,
                                    Clock::time_point oldest, bool anchor) {
  // The evaluation gets stale_after: a verdict later than that is stale like a late state, so a
  // backend call that never returns answers STOP within the deadline instead of silence.
  const Clock::duration limit = stale_after_;
  const Clock::time_point started = std::max(now, busy_until_);
  const Clock::time_point evaluation_start = Clock::now();
  const std::optional<WatchdogVerdict> evaluated =
      evaluator_.evaluate_within(cycle_q_rad_, t_s, limit);
  const Clock::duration evaluation = Clock::now() - evaluation_start;
  busy_until_ = started + evaluation;
  // This cycle is the base of the next one's time check, if it passed its own checks (a fault
  // below takes it away again).
  if (anchor) {  // the base of the lead over many cycles
    const bool first = !have_cycle_clock_;
    // While the base settles, a cycle read more promptly for its sensor time than the base (its
    // sensor time leads the base's by more than the server's time does) becomes the base. Once
    // it has settled, a cycle whose sensor time falls behind the base's (it advanced less than
    // the server's time did) becomes the base: the lead is then measured from the furthest
    // behind the clock has been, so time it lagged is no credit that a later stretch could
    // spend (a clock that ran at 1/40 for 10 s and then at 3 times had 208 GOs after the stop
    // was due, with no fault).
    const double since_base_s = session_base_.lead_s(t_s, now);
    const bool settling = now <= session_settled_at_;
    // Not a cycle that leads the span's first by more than stale_after (answered `settling`
    // below): as the base it would carry that lead past the span, where it was forgiven (cycles
    // 1 ms apart stamped 20.5 ms apart had GO 0.41 s ahead of the server's clock after the span).
    const bool more_prompt = settling && since_base_s > 0.0 &&
                             (first || settling_lead_s(t_s, now) <= config_.stale_after_s);
    const bool further_behind = !settling && since_base_s < 0.0;
    if (first || more_prompt || further_behind) {
      const ClockMark mark{seq, t_s, now};
      if (first) {
        session_settled_at_ = now + stale_after_;
        session_first_ = mark;
      }
      session_base_ = mark;
    }
    // The first session's base, once settled, is the service's for as long as it runs: a RESET
    // or a fault starts a session with an allowance of its own, so without it a client that reset
    // at every stop gained one allowance per reset (GO 0.57 s ahead of the server's clock).
    if (!service_clock_final_) {
      service_base_ = session_base_;
      service_clock_final_ = now > session_settled_at_;  // (set above for a first cycle)
    }
  }
  have_cycle_clock_ = anchor;
  cycle_clock_ = {seq, t_s, now};
  // nullopt and no evaluation left running: the verdict came late on this thread (InlineEvaluator).
  const bool came_late = !evaluated && !evaluator_.left_running();
  // This thread waited the whole limit for a verdict (a first overrun) or longer (a late verdict).
  const bool held = !evaluated && !evaluation_overdue_;
  if (held) {
    // What queued while this thread was held must not pass for fresh input (a RESET among it would
    // release the latch on states older than stale_after). Asked first, so that the transport
    // sends no line about the stall, this fault's included, before it has discarded: a client
    // that answers such a line at once must not have its answer discarded with the stale input.
    sink_.discard_queued_input();
    // Once per overrun: while the evaluation hangs every cycle answers `latched stale` at once.
    evaluation_overdue_ = !came_late;
    fault(Fault::stale, nullptr,
          "cycle " + std::to_string(seq) + ": no verdict within " + seconds(limit) +
              (came_late ? " (the verdict came later and is discarded)"
                         : " (the evaluation is still running)"),
          now);
  } else if (evaluated) {
    evaluation_overdue_ = false;
    // A verdict is about states read at `oldest`; given later than stale_after after that (the
    // cycles of one read decided one after another), it is stale like a state that waited.
    if (!stopped_ && busy_until_ - oldest > limit) {  // (stopped: the answer is STOP anyway)
      fault(Fault::stale, nullptr,
            "cycle " + std::to_string(seq) + ": decided " + seconds(busy_until_ - oldest) +
                " after its oldest state was read",
            now);
    }
  }
  if (!evaluated) latch(std::string(to_string(Fault::stale)));
  const WatchdogVerdict verdict = evaluated ? *evaluated : WatchdogVerdict{};
  Decision& d = decision_;
  d.kind = Decision::Kind::cycle;
  d.broadcast = true;
  d.t_s = t_s;
  d.seq = seq;
  d.verdict = verdict;
  d.arrival = now;
  d.evaluation = evaluation;
  d.detail.clear();
  d.latched = stopped_;
  if (stopped_) {
    d.stop = true;
    d.reason = "latched";
    d.detail = latched_reason_;
  } else if (!verdict.stop && settling_lead_s(t_s, now) > config_.stale_after_s) {
    // While the base of the clock's lead settles (more_prompt above), the lead a sensor clock gains
    // is forgiven at each new base, so it is measured from the session's first cycle here: one
    // that leads by more than stale_after, as a client that stalled and catches up does, or a
    // clock that runs fast (cycles sent 1 ms apart and stamped 20.5 ms apart had 21 GOs), gets no
    // GO. Not a fault and not latched: the client that stalled goes on once the base has settled.
    d.stop = true;
    d.reason = "settling";
    d.detail = "sensor time leads the server's by " + seconds_text(settling_lead_s(t_s, now)) +
               " since cycle " + std::to_string(session_first_.seq);
  } else if (!verdict.stop) {
    d.stop = false;
    d.reason.clear();
    ++counters_.go;
  } else {
    d.stop = true;
    d.reason = to_string(verdict.reason);
    if (verdict.deciding_pair >= 0) {
      d.detail = evaluator_.pair_name(verdict.deciding_pair);
      if (std::isfinite(verdict.margin_m)) {
        d.detail += " margin=";
        append_number(d.detail, verdict.margin_m);
        d.detail += " distance=";
        append_number(d.detail, verdict.distance_m);
      }
    }
    // no_history is the one STOP that does not latch: eq. (4) needs a previous cycle, which the
    // next cycle has.
    if (verdict.reason != StopReason::no_history) latch(d.reason);
  }
  d.line = d.stop ? "STOP " : "GO ";
  append_number(d.line, t_s);
  if (d.stop) {
    d.line += ' ';
    d.line += d.reason;
    if (!d.detail.empty()) {
      d.line += ' ';
      d.line += d.detail;
    }
  }
  sink_.publish(d);
}

double WatchdogService::settling_lead_s(double t_s, Clock::time_point now) const {
  if (!have_cycle_clock_ || now > session_settled_at_) return 0.0;  // settled (or no base at all)
  return session_first_.lead_s(t_s, now);
}

void WatchdogService::latch(std::string reason) {
  stopped_ = true;
  reset_armed_ = false;
  latched_reason_ = std::move(reason);
}

Decision& WatchdogService::begin_event(Decision::Kind kind, double t_s, bool latched,
                                      std::int64_t seq, Clock::time_point now) {
  Decision& d = decision_;
  d.kind = kind;
  d.broadcast = false;
  d.line.clear();
  d.t_s = t_s;
  d.stop = true;
  d.latched = latched;
  d.reason.clear();
  d.detail.clear();
  d.seq = seq;
  d.verdict = WatchdogVerdict{};
  d.arrival = now;
  d.evaluation = Clock::duration{};
  return d;
}

void WatchdogService::handle_reset(Clock::time_point now) {
  if (!stopped_) return;  // nothing to release
  reset_armed_ = true;
  reset_armed_at_ = now;
  Decision& d = begin_event(Decision::Kind::reset_requested, newest_t_s_, true, -1, now);
  d.reason = "reset_requested";
  d.detail = latched_reason_;
  sink_.publish(d);
}

void WatchdogService::fault(Fault f, Connection* source, std::string detail,
                            Clock::time_point now) {
  ++counters_.faults[static_cast<std::size_t>(f)];
  latch(std::string(to_string(f)));
  // Whatever the fault, the samples around it are not one period apart: the watchdog's rule for a
  // bad sample applies (no speed is measured across it), and no time is compared across it.
  evaluator_.invalidate();
  have_cycle_clock_ = false;
  // A flood of one kind of bad line from one connection is one report: the latch holds anyway, and
  // answering every line would turn the flood around onto every client.
  const std::uint32_t bit = 1u << static_cast<unsigned>(f);
  if (source != nullptr) {
    if (source->reported_mask & bit) {
      ++counters_.suppressed_faults;
      return;
    }
    source->reported_mask |= bit;
  }
  Decision& d = begin_event(Decision::Kind::fault, newest_t_s_, false, -1, now);
  d.broadcast = true;
  d.reason = to_string(f);
  d.detail = std::move(detail);
  d.line = "STOP ";
  append_number(d.line, d.t_s);
  d.line += ' ';
  d.line += d.reason;
  d.line += ' ';
  d.line += d.detail;
  sink_.publish(d);
}

void WatchdogService::on_oversized(ConnectionId c, std::size_t limit_bytes, Clock::time_point now) {
  ++counters_.lines;
  Connection& conn = *connection(c);
  fault(
      Fault::oversized, &conn,
      robot_label(conn) + ": line longer than " + std::to_string(limit_bytes) + " bytes, discarded",
      now);
}

void WatchdogService::on_close(ConnectionId c, std::string_view why, Clock::time_point now) {
  const auto it = std::find_if(connections_.begin(), connections_.end(),
                               [&](const Connection& conn) { return conn.id == c; });
  if (it == connections_.end()) return;
  const int robot = it->robot;
  connections_.erase(it);
  if (robot < 0) return;  // a monitor or a connection that never sent a state
  Robot& r = robots_[static_cast<std::size_t>(robot)];
  r.connected = false;
  r.have_seq = false;
  r.have_data = false;
  r.size = 0;
  std::string detail = r.limits.name + " disconnected";
  if (!why.empty()) detail += " (" + std::string(why) + ")";
  fault(Fault::disconnect, nullptr, std::move(detail), now);
}

ConnectionRole WatchdogService::role(ConnectionId c) const {
  for (const Connection& conn : connections_) {
    if (conn.id != c) continue;
    if (conn.robot >= 0) return ConnectionRole::robot;
    return conn.monitor ? ConnectionRole::monitor : ConnectionRole::pending;
  }
  return ConnectionRole::pending;
}

Clock::duration WatchdogService::robot_silent_for(ConnectionId c, Clock::time_point now) const {
  for (const Connection& conn : connections_) {
    if (conn.id != c || conn.robot < 0) continue;
    const Robot& r = robots_[static_cast<std::size_t>(conn.robot)];
    return now - (r.have_data ? r.last_arrival : r.bound_at);
  }
  return Clock::duration::zero();
}

std::size_t WatchdogService::robots_absent() const {
  return static_cast<std::size_t>(
      std::count_if(robots_.begin(), robots_.end(), [](const Robot& r) { return !r.connected; }));
}

std::string WatchdogService::absent_robot_names() const {
  std::string names;
  for (const Robot& r : robots_) {
    if (!r.connected) names += (names.empty() ? "" : " ") + r.limits.name;
  }
  return names;
}

void WatchdogService::report_silence(Robot& r, Clock::time_point now) {
  const auto stale_after = std::chrono::duration<double>(config_.stale_after_s);
  if (!r.connected || !r.have_data || r.stale_reported) return;
  if (now - r.last_arrival <= stale_after) return;
  r.stale_reported = true;  // once per silence: it clears with the robot's next state
  fault(Fault::stale, connection(r.connection),
        r.limits.name + ": no state for " + seconds(now - r.last_arrival), now);
}

void WatchdogService::on_tick(Clock::time_point now) {
  for (Robot& r : robots_) report_silence(r, now);
}

void WatchdogService::on_held(Clock::duration held, Clock::time_point now) {
  sink_.discard_queued_input();  // first, as for a late verdict (publish_cycle)
  fault(Fault::stale, nullptr,
        "the service's thread was held " + seconds(held) + " after a read; what queued meanwhile "
        "is discarded",
        now);
}

}  // namespace capwatch::service
