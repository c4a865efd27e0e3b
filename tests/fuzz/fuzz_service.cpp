// The watchdog service's line protocol and state machine (WatchdogService, no sockets) on the real
// two-robot cell (CellEvaluator, backend exact). One input line is one event:
//   "<c> <text>"  the line <text> from connection c (a digit 1..4);
//   "+<ms>"       the clock advances by ms milliseconds (at most 1000); every event also adds 1 ms;
//   "T"           a staleness tick;   "C<c>" connection c closes;   "O<c>" an oversized line on c;
//   anything else is a line from connection 1.
// Invariants: the evaluator only ever sees finite, in-limit joints, at finite times that increase
// between two calls with no fault or reset between them (the service's contract with it; after a
// fault the service re-baselines a robot's stream, and the next time may be earlier); GO is only ever a cycle's answer, unlatched, with the watchdog's own
// verdict GO, and after it the service is running; every line sent is one line.
#include "fuzz_support.hpp"

#include "capwatch/core/error.hpp"
#include "capwatch/kinematics/candidates.hpp"
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/backends/all.hpp"
#include "capwatch/service/cell_evaluator.hpp"
#include "capwatch/service/protocol.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <memory>
#include <string>
#include <string_view>

namespace {

using namespace capwatch;
using namespace capwatch::service;

// The real evaluator, with the service's promises to it checked on every call.
class CheckedEvaluator : public CycleEvaluator {
 public:
  explicit CheckedEvaluator(CellEvaluator& inner) : inner_(inner) {}
  const std::vector<RobotLimits>& robots() const override { return inner_.robots(); }
  void reset() override {
    broken_ = true;
    inner_.reset();
  }
  void invalidate() override {
    broken_ = true;
    inner_.invalidate();
  }
  WatchdogVerdict evaluate(std::span<const double> q_rad, double t_s) override {
    fuzz::check(std::isfinite(t_s), "evaluate() got a non-finite time");
    fuzz::check(!have_t_ || broken_ || t_s > last_t_s_,
                "evaluate() got a time that does not increase, with no fault or reset between");
    have_t_ = true;
    broken_ = false;
    last_t_s_ = t_s;
    std::size_t k = 0;
    for (const RobotLimits& r : robots()) {
      for (std::size_t j = 0; j < r.lower_rad.size(); ++j, ++k) {
        fuzz::check(k < q_rad.size(), "evaluate() got too few joints");
        fuzz::check(std::isfinite(q_rad[k]) && q_rad[k] >= r.lower_rad[j] &&
                        q_rad[k] <= r.upper_rad[j],
                    "evaluate() got a joint outside its limits");
      }
    }
    fuzz::check(k == q_rad.size(), "evaluate() got too many joints");
    return inner_.evaluate(q_rad, t_s);
  }
  std::string pair_name(int pair) const override { return inner_.pair_name(pair); }

 private:
  CellEvaluator& inner_;
  bool have_t_ = false;
  bool broken_ = false;  // reset() or invalidate() since the last evaluate()
  double last_t_s_ = 0.0;
};

class CheckedSink : public DecisionSink {
 public:
  void publish(const Decision& d) override {
    fuzz::check(d.line.find('\n') == std::string::npos, "a decision line holds a newline");
    if (d.line.rfind("GO", 0) == 0) {
      fuzz::check(d.broadcast && d.kind == Decision::Kind::cycle && !d.stop && !d.latched &&
                      !d.verdict.stop,
                  "GO that is not an unlatched cycle with the watchdog's GO");
      last_was_go = true;
    } else if (d.broadcast) {
      fuzz::check(d.line.rfind("STOP ", 0) == 0 && d.stop, "a broadcast that is neither GO nor STOP");
      last_was_go = false;
    }
  }
  bool last_was_go = false;
};

const kinematics::Cell& cell() {
  static const kinematics::Cell c =
      kinematics::Cell::load(fuzz::scratch_dir() + "/cells/two_irb120.ini");
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::shared_ptr<const kinematics::Cell> shared_cell(&cell(), [](auto*) {});
  static const std::vector<PairIndex> pairs = kinematics::load_candidates(cell(), "");
  static const Registry registry = make_registry();
  CellEvaluator inner(shared_cell, pairs, CellWatchdogOptions{}, registry);
  CheckedEvaluator evaluator(inner);
  CheckedSink sink;
  Clock::time_point now{std::chrono::hours(1)};
  WatchdogService svc(evaluator, ServiceConfig{}, sink, now);

  std::string_view text = fuzz::as_text(data, size);
  while (!text.empty()) {
    const std::size_t end = text.find('\n');
    const std::string_view line = text.substr(0, end);
    text = end == std::string_view::npos ? std::string_view{} : text.substr(end + 1);
    now += std::chrono::milliseconds(1);
    const auto conn_of = [](char c) -> WatchdogService::ConnectionId {
      return c >= '1' && c <= '4' ? static_cast<WatchdogService::ConnectionId>(c - '0') : 1;
    };
    if (!line.empty() && line[0] == '+') {
      unsigned ms = 0;
      std::from_chars(line.data() + 1, line.data() + line.size(), ms);
      now += std::chrono::milliseconds(std::min(ms, 1000u));
    } else if (line == "T") {
      svc.on_tick(now);
    } else if (line.size() == 2 && line[0] == 'C') {
      svc.on_close(conn_of(line[1]), "", now);
    } else if (line.size() == 2 && line[0] == 'O') {
      svc.on_oversized(conn_of(line[1]), 4096, now);
    } else if (line.size() >= 2 && line[0] >= '1' && line[0] <= '4' && line[1] == ' ') {
      svc.on_line(conn_of(line[0]), line.substr(2), now);
    } else {
      svc.on_line(1, line, now);
    }
    fuzz::check(!sink.last_was_go || !svc.stopped(), "stopped, but the last line sent was GO");
  }
  return 0;
}
