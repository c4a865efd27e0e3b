#include "capwatch/watchdog/outcome.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace capwatch {

std::string_view to_string(Outcome o) {
  switch (o) {
    case Outcome::no_contact: return "no_contact";
    case Outcome::unavoidable: return "unavoidable";
    case Outcome::in_time: return "in_time";
    case Outcome::late: return "late";
    case Outcome::missed: return "missed";
    case Outcome::unjudged: return "unjudged";
  }
  return "?";
}

std::optional<Outcome> outcome_from_string(std::string_view s) {
  for (Outcome o : {Outcome::no_contact, Outcome::unavoidable, Outcome::in_time, Outcome::late,
                    Outcome::missed, Outcome::unjudged}) {
    if (to_string(o) == s) return o;
  }
  return std::nullopt;
}

Outcome classify(const RunTimes& run, double response_time_s) {
  if (!run.first_contact_t_s) return run.judged_until_t_s ? Outcome::unjudged : Outcome::no_contact;
  const double contact = *run.first_contact_t_s;
  if (contact - run.start_t_s < response_time_s) return Outcome::unavoidable;
  if (!run.first_stop_t_s || !(*run.first_stop_t_s < contact)) return Outcome::missed;
  return contact - *run.first_stop_t_s >= response_time_s ? Outcome::in_time : Outcome::late;
}

Outcome classify_braking(const RunTimes& run, double response_time_s,
                         std::optional<bool> stop_path_contact) {
  const Outcome without_braking = classify(run, response_time_s);
  const bool touches = stop_path_contact.value_or(false);
  switch (without_braking) {
    case Outcome::unavoidable:
    case Outcome::missed:
      return without_braking;
    case Outcome::unjudged:
      return run.first_stop_t_s && touches ? Outcome::late : Outcome::unjudged;
    case Outcome::no_contact:
      return run.first_stop_t_s && touches ? Outcome::late : Outcome::no_contact;
    case Outcome::in_time:
    case Outcome::late:
      if (!stop_path_contact) {  // a path not known: only a contact before the braking decides
        return *run.first_contact_t_s <= *run.first_stop_t_s + response_time_s ? Outcome::late
                                                                                : Outcome::unjudged;
      }
      return touches ? Outcome::late : Outcome::in_time;
  }
  return without_braking;
}

double false_stop_window(double response_time_s, double window_s) {
  return std::isnan(window_s) ? 2.0 * response_time_s : window_s;
}

std::optional<bool> is_false_stop(const RunTimes& run, double response_time_s, double window_s) {
  const double window = false_stop_window(response_time_s, window_s);
  if (!run.first_stop_t_s) return false;
  const double end = *run.first_stop_t_s + window;
  if (run.first_contact_t_s) return *run.first_contact_t_s > end;
  // No contact where the ground truth judges: known only for a window that ends there.
  if (run.judged_until_t_s && !(end <= *run.judged_until_t_s)) return std::nullopt;
  return true;
}

RunJudgement judge_run(const RunTimes& run, double response_time_s, double false_stop_window_s) {
  RunJudgement j;
  j.outcome = classify(run, response_time_s);
  j.lead_time_s = run.first_contact_t_s && run.first_stop_t_s
                      ? *run.first_contact_t_s - *run.first_stop_t_s
                      : std::numeric_limits<double>::quiet_NaN();
  if (j.outcome != Outcome::unjudged) {
    j.stopped_in_time = j.outcome == Outcome::no_contact || j.outcome == Outcome::in_time;
  }
  j.false_stop = is_false_stop(run, response_time_s, false_stop_window_s);
  return j;
}

void OutcomeCounts::add(Outcome o, bool false_stop, bool warned_in_time, double lead_time_s) {
  ++runs;
  if (false_stop) ++false_stops;
  switch (o) {
    case Outcome::no_contact: return;
    case Outcome::unavoidable: ++unavoidable; break;
    case Outcome::in_time: ++in_time; break;
    case Outcome::late: ++late; break;
    case Outcome::missed: ++missed; break;
    case Outcome::unjudged:
      throw std::logic_error("OutcomeCounts: an unjudged run cannot be counted");
  }
  ++contacts;
  if (o == Outcome::unavoidable) return;
  if (!warned_in_time) ++not_warned;
  if (o == Outcome::in_time || o == Outcome::late) leads_s.push_back(lead_time_s);
}

void OutcomeCounts::finish() { std::sort(leads_s.begin(), leads_s.end()); }

}  // namespace capwatch
