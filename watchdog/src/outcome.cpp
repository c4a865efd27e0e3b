#include "capwatch/watchdog/outcome.hpp"

#include <algorithm>
#include <cmath>

namespace capwatch {

std::string_view to_string(Outcome o) {
  switch (o) {
    case Outcome::no_contact: return "no_contact";
    case Outcome::unavoidable: return "unavoidable";
    case Outcome::in_time: return "in_time";
    case Outcome::late: return "late";
    case Outcome::missed: return "missed";
  }
  return "?";
}

std::optional<Outcome> outcome_from_string(std::string_view s) {
  for (Outcome o : {Outcome::no_contact, Outcome::unavoidable, Outcome::in_time, Outcome::late,
                    Outcome::missed}) {
    if (to_string(o) == s) return o;
  }
  return std::nullopt;
}

Outcome classify(const RunTimes& run, double response_time_s) {
  if (!run.first_contact_t_s) return Outcome::no_contact;
  const double contact = *run.first_contact_t_s;
  if (contact - run.start_t_s < response_time_s) return Outcome::unavoidable;
  if (!run.first_stop_t_s || !(*run.first_stop_t_s < contact)) return Outcome::missed;
  return contact - *run.first_stop_t_s >= response_time_s ? Outcome::in_time : Outcome::late;
}

Outcome classify_braking(const RunTimes& run, double response_time_s, bool stop_path_contact) {
  const Outcome without_braking = classify(run, response_time_s);
  switch (without_braking) {
    case Outcome::unavoidable:
    case Outcome::missed:
      return without_braking;
    case Outcome::no_contact:
      return run.first_stop_t_s && stop_path_contact ? Outcome::late : Outcome::no_contact;
    case Outcome::in_time:
    case Outcome::late:
      return stop_path_contact ? Outcome::late : Outcome::in_time;
  }
  return without_braking;
}

bool is_false_stop(const RunTimes& run, double response_time_s, double window_s) {
  const double window = std::isnan(window_s) ? 2.0 * response_time_s : window_s;
  return run.first_stop_t_s &&
         (!run.first_contact_t_s || *run.first_contact_t_s > *run.first_stop_t_s + window);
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
  }
  ++contacts;
  if (o == Outcome::unavoidable) return;
  if (!warned_in_time) ++not_warned;
  if (o == Outcome::in_time || o == Outcome::late) leads_s.push_back(lead_time_s);
}

void OutcomeCounts::finish() { std::sort(leads_s.begin(), leads_s.end()); }

}  // namespace capwatch
