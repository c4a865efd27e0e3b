#include "capwatch/viewer/view.hpp"

#include "capwatch/core/capsule.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/core/limits.hpp"
#include "capwatch/core/watchdog.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string_view>

namespace capwatch::viewer {

// The embedded page template and viewer script (viewer/assets, turned into C++ by
// cmake/embed_assets.cmake at build time).
extern const char* const kViewerHtml;
extern const char* const kViewerJs;

namespace {

static_assert(std::endian::native == std::endian::little, "typed arrays are written little-endian");

constexpr int kFormatVersion = 1;
constexpr std::int16_t kQuantNaN = std::numeric_limits<std::int16_t>::min();
/// Pair margins are stored in units of 0.1 mm, saturating at +-3.2767 m.
constexpr double kMarginUnit_m = 1e-4;

constexpr StopReason kReasons[] = {StopReason::none,          StopReason::predicted_contact,
                                   StopReason::skipped_pair,  StopReason::invalid_input,
                                   StopReason::no_history,    StopReason::backend_failure};

// Finite values beyond float's range saturate (a cast would be undefined); non-finite become NaN.
float as_float(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  return std::isfinite(v) ? static_cast<float>(std::clamp(v, -kMax, kMax)) : std::nanf("");
}

std::int16_t quantise(double v, double unit) {
  if (std::isnan(v)) return kQuantNaN;
  const double q = std::round(v / unit);
  return static_cast<std::int16_t>(std::clamp(q, -32767.0, 32767.0));
}

std::string base64(const void* data, std::size_t bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* p = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((bytes + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes; i += 3) {
    const unsigned v = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < bytes) {
    const unsigned v = (p[i] << 16) | (i + 1 < bytes ? p[i + 1] << 8 : 0);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < bytes ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

template <class T>
std::string b64(const std::vector<T>& v) {
  return "\"" + base64(v.data(), v.size() * sizeof(T)) + "\"";
}

std::string string_array(const std::vector<std::string>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? "," : "") + json_string(v[i]);
  return s + "]";
}

template <class T>
std::string number_array(const std::vector<T>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) {
    s += (i ? "," : "") + json_number(static_cast<double>(v[i]));
  }
  return s + "]";
}


// Replaces every placeholder {{NAME}} of `tpl` once, in order of appearance.
std::string fill(std::string_view tpl, const std::vector<std::pair<std::string, std::string_view>>& v) {
  std::string out;
  out.reserve(tpl.size() + 64);
  std::size_t pos = 0;
  while (pos < tpl.size()) {
    const std::size_t open = tpl.find("{{", pos);
    if (open == std::string_view::npos) break;
    const std::size_t close = tpl.find("}}", open);
    if (close == std::string_view::npos) break;
    const std::string_view name = tpl.substr(open + 2, close - open - 2);
    const auto it = std::find_if(v.begin(), v.end(), [&](const auto& kv) { return kv.first == name; });
    out.append(tpl.substr(pos, open - pos));
    if (it != v.end()) {
      out.append(it->second);
    } else {
      out.append(tpl.substr(open, close + 2 - open));
    }
    pos = close + 2;
  }
  out.append(tpl.substr(pos));
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

// A file the page inlines: present, or an InputError naming it and the Debian package.
std::string read_asset(const std::string& path, const std::string& what) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    throw InputError(path, 0, what,
                     "missing; --html inlines it (Debian package libjs-three, scripts/deps.sh)");
  }
  return read_text_file(path, what);
}

}  // namespace

ViewBuilder::ViewBuilder(const kinematics::Cell& cell, const std::vector<PairIndex>& pairs,
                         ViewSettings settings)
    : cell_(cell), pairs_(pairs) {
  view_.settings = std::move(settings);
  view_.component_names = cell.component_names();
  view_.robot_names = cell.robot_names();
  for (std::uint32_t c = 0; c < cell.num_components(); ++c) {
    view_.robot_of.push_back(static_cast<std::uint32_t>(cell.robot_of(c)));
  }
  view_.pairs = pairs;
}

ReplayResult ViewBuilder::add_run(const Trajectory& trajectory, const ReplayOptions& options,
                                  const Registry& registry,
                                  const std::optional<std::optional<double>>& first_contact_t_s) {
  const bool first = view_.runs.empty();
  ViewRun run;
  run.backend = options.backend;
  run.criterion = options.watchdog.criterion;
  run.skip_policy = options.watchdog.skip_policy;
  run.response_time_s = options.watchdog.response_time_s;
  run.safety_m = options.watchdog.safety_m;
  const std::size_t num_pairs = pairs_.size();
  auto observe = [&](const CycleRecord& rec, const CellWatchdog& w) {
    const WatchdogVerdict& v = rec.verdict;
    const std::span<const Capsule> caps = w.capsules_W();
    if (first) {
      view_.t_s.push_back(rec.t_s);
      if (view_.radii_m.empty()) {
        for (const Capsule& c : caps) view_.radii_m.push_back(c.radius_m);
      }
      for (const Capsule& c : caps) {
        for (int k = 0; k < 3; ++k) view_.capsules_W.push_back(c.p0_W[k]);
        for (int k = 0; k < 3; ++k) view_.capsules_W.push_back(c.p1_W[k]);
      }
    }
    run.stop.push_back(v.stop ? 1 : 0);
    run.reason.push_back(static_cast<std::uint8_t>(v.reason));
    run.deciding_pair.push_back(static_cast<std::int16_t>(v.deciding_pair));
    run.skipped.push_back(static_cast<std::uint8_t>(std::min<std::uint32_t>(v.skipped, 255)));
    run.distance_m.push_back(as_float(v.distance_m));
    run.margin_m.push_back(as_float(v.margin_m));
    const bool has_pair = v.deciding_pair >= 0 &&
                          static_cast<std::size_t>(v.deciding_pair) < num_pairs;
    const auto dp = static_cast<std::size_t>(std::max(v.deciding_pair, 0));
    run.kappa.push_back(has_pair ? as_float(w.last_condition(dp)) : std::nanf(""));
    if (has_pair) {
      const Eigen::Vector3d ca = critical_point(caps[pairs_[dp].a]);
      const Eigen::Vector3d cb = critical_point(caps[pairs_[dp].b]);
      for (int k = 0; k < 3; ++k) run.critical_W.push_back(as_float(ca[k]));
      for (int k = 0; k < 3; ++k) run.critical_W.push_back(as_float(cb[k]));
    } else {
      run.critical_W.insert(run.critical_W.end(), 6, std::nanf(""));
    }
    for (int k = 0; k < 3; ++k) run.velocity_W.push_back(as_float(v.velocity_a_mps[k]));
    for (int k = 0; k < 3; ++k) run.velocity_W.push_back(as_float(v.velocity_b_mps[k]));
    const std::span<const double> m = w.last_margins();
    for (std::size_t p = 0; p < num_pairs; ++p) run.pair_margins_m.push_back(as_float(m[p]));
  };
  ReplayResult r = replay(cell_, pairs_, trajectory, options, registry, first_contact_t_s,
                          /*braking=*/nullptr, observe);
  run.summary = r.summary;
  view_.runs.push_back(std::move(run));
  return r;
}

std::string view_json(const View& v) {
  const std::size_t n = v.t_s.size();
  // Capsule end points as int16 around the centre of their bounding box.
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  bool any = false;
  for (std::size_t i = 0; i < v.capsules_W.size(); ++i) {
    const double x = v.capsules_W[i];
    if (!std::isfinite(x)) continue;
    const int k = static_cast<int>(i % 3);
    if (!any) {
      lo[0] = lo[1] = lo[2] = hi[0] = hi[1] = hi[2] = x;
    }
    any = true;
    lo[k] = std::min(lo[k], x);
    hi[k] = std::max(hi[k], x);
  }
  double centre[3], half = 1e-3;
  for (int k = 0; k < 3; ++k) {
    centre[k] = 0.5 * (lo[k] + hi[k]);
    half = std::max(half, 0.5 * (hi[k] - lo[k]));
  }
  const double unit = half / 32000.0;
  std::vector<std::int16_t> geom(v.capsules_W.size());
  for (std::size_t i = 0; i < geom.size(); ++i) {
    const double x = v.capsules_W[i];
    geom[i] = std::isfinite(x) ? quantise(x - centre[i % 3], unit) : 0;
  }
  std::ostringstream j;
  j << "{\"format\":\"capwatch-view\",\"version\":" << kFormatVersion
    << ",\"settings\":{\"cell\":" << json_string(v.settings.cell)
    << ",\"trajectory\":" << json_string(v.settings.trajectory)
    << ",\"pairs_scope\":" << json_string(v.settings.scope)
    << ",\"revision\":" << json_string(v.settings.revision) << "}";
  std::vector<std::string> reasons;
  for (StopReason r : kReasons) {
    if (static_cast<std::size_t>(r) != reasons.size()) throw std::logic_error("view: reason order");
    reasons.emplace_back(to_string(r));
  }
  j << ",\"reasons\":" << string_array(reasons) << ",\"robots\":" << string_array(v.robot_names)
    << ",\"components\":{\"names\":" << string_array(v.component_names)
    << ",\"robot\":" << number_array(v.robot_of) << ",\"radius\":" << number_array(v.radii_m)
    << "},\"pairs\":[";
  for (std::size_t p = 0; p < v.pairs.size(); ++p) {
    j << (p ? "," : "") << "[" << v.pairs[p].a << "," << v.pairs[p].b << "]";
  }
  j << "],\"cycles\":" << n << ",\"t\":" << b64(v.t_s)
    << ",\"geometry\":{\"centre\":[" << json_number(centre[0]) << "," << json_number(centre[1])
    << "," << json_number(centre[2]) << "],\"unit\":" << json_number(unit)
    << ",\"int16\":" << b64(geom) << "},\"margin_unit\":" << json_number(kMarginUnit_m)
    << ",\"runs\":[";
  for (std::size_t r = 0; r < v.runs.size(); ++r) {
    const ViewRun& run = v.runs[r];
    std::vector<std::int16_t> margins(run.pair_margins_m.size());
    for (std::size_t i = 0; i < margins.size(); ++i) {
      margins[i] = quantise(run.pair_margins_m[i], kMarginUnit_m);
    }
    j << (r ? "," : "") << "{\"backend\":" << json_string(run.backend)
      << ",\"criterion\":" << json_string(std::string(to_string(run.criterion)))
      << ",\"skip_policy\":" << json_string(std::string(to_string(run.skip_policy)))
      << ",\"response_time\":" << json_number(run.response_time_s)
      << ",\"safety\":" << json_number(run.safety_m) << ",\"summary\":"
      << summary_json(run.summary, run.response_time_s, run.safety_m)
      << ",\"stop\":" << b64(run.stop) << ",\"reason\":" << b64(run.reason)
      << ",\"pair\":" << b64(run.deciding_pair) << ",\"skipped\":" << b64(run.skipped)
      << ",\"distance\":" << b64(run.distance_m) << ",\"margin\":" << b64(run.margin_m)
      << ",\"kappa\":" << b64(run.kappa) << ",\"critical\":" << b64(run.critical_W)
      << ",\"velocity\":" << b64(run.velocity_W) << ",\"pair_margins\":" << b64(margins) << "}";
  }
  j << "]}";
  // No '<' outside strings in JSON: escaping every one keeps "</script>" out of the page.
  std::string out;
  for (char c : j.str()) {
    if (c == '<') {
      out += "\\u003c";
    } else {
      out += c;
    }
  }
  return out;
}

double estimated_view_bytes(std::size_t cycles, std::size_t components, std::size_t pairs,
                            std::size_t runs) {
  const double per_cycle = 8.0 + 12.0 * static_cast<double>(components) +
                           static_cast<double>(runs) * (5.0 + 12.0 + 48.0 + 2.0 * static_cast<double>(pairs));
  return 4096.0 + 4.0 / 3.0 * per_cycle * static_cast<double>(cycles) +
         1024.0 * static_cast<double>(components);
}

namespace {

// One JSON value, read into a tree and checked against the RFC 8259 grammar as it is read
// (objects, arrays, strings with their escapes, numbers, true/false/null, nothing after the
// value). The nesting is limited (a view is four levels deep), so a hostile "[[[[..." cannot
// overflow the call stack. Throws InputError at source:1, field json, naming the byte offset and
// what was expected.
struct Json {
  enum class Kind { null, boolean, number, string, array, object };
  Kind kind = Kind::null;
  bool boolean = false;
  double number = 0.0;
  std::string text;  ///< a string's value, escapes decoded
  std::vector<Json> items;        ///< an array's values, or an object's member values
  std::vector<std::string> keys;  ///< an object's member names, one per item
};

class JsonReader {
 public:
  static constexpr int kMaxDepth = 16;
  JsonReader(std::string_view s, const std::string& source) : s_(s), source_(source) {}

  Json read() {
    Json v = value(0, '\0');
    skip_space();
    if (i_ != s_.size()) fail("text after the end of the document");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InputError(source_, 1, "json",
                     "malformed JSON at byte " + std::to_string(i_) + ": " + what);
  }
  // The end of the text inside the container opened by `open` ('\0': at the top).
  [[noreturn]] void fail_end(char open) const {
    fail(open == '\0' ? "ends where a value is expected"
         : open == '{' ? "ends inside an object (missing '}')"
                       : "ends inside an array (missing ']')");
  }
  void skip_space() {
    while (i_ < s_.size() && std::string_view(" \t\n\r").find(s_[i_]) != std::string_view::npos) {
      ++i_;
    }
  }
  bool digit() const { return i_ < s_.size() && s_[i_] >= '0' && s_[i_] <= '9'; }
  void digits() {
    if (!digit()) fail("expected a digit");
    while (digit()) ++i_;
  }

  // A value inside the container opened by `open`, `depth` containers deep.
  Json value(int depth, char open) {
    if (depth > kMaxDepth) {
      throw InputError(source_, 1, "json",
                       "nested deeper than " + std::to_string(kMaxDepth) + " levels at byte " +
                           std::to_string(i_) + " (a view has four)");
    }
    skip_space();
    if (i_ == s_.size()) fail_end(open);
    Json v;
    const char c = s_[i_];
    if (c == '{' || c == '[') {
      const bool object = c == '{';
      const char close = object ? '}' : ']';
      v.kind = object ? Json::Kind::object : Json::Kind::array;
      ++i_;
      skip_space();
      if (i_ < s_.size() && s_[i_] == close) {
        ++i_;
        return v;
      }
      for (;;) {
        if (object) {
          skip_space();
          if (i_ == s_.size()) fail_end(c);
          if (s_[i_] != '"') fail("expected a member name in quotes");
          v.keys.push_back(string());
          skip_space();
          if (i_ == s_.size() || s_[i_] != ':') fail("expected ':' after a member name");
          ++i_;
        }
        v.items.push_back(value(depth + 1, c));
        skip_space();
        if (i_ == s_.size()) fail_end(c);
        if (s_[i_] == close) {
          ++i_;
          return v;
        }
        if (s_[i_] != ',') fail(std::string("expected ',' or '") + close + "'");
        ++i_;
      }
    }
    if (c == '"') {
      v.kind = Json::Kind::string;
      v.text = string();
      return v;
    }
    for (const std::string_view word : {"true", "false", "null"}) {
      if (s_.substr(i_, word.size()) == word) {
        i_ += word.size();
        v.kind = word == "null" ? Json::Kind::null : Json::Kind::boolean;
        v.boolean = word == "true";
        return v;
      }
    }
    v.kind = Json::Kind::number;
    v.number = number();
    return v;
  }

  double number() {
    const std::size_t start = i_;
    const char c = s_[i_];
    if (c != '-' && !digit()) fail("expected a value");
    if (c == '-') ++i_;
    if (i_ < s_.size() && s_[i_] == '0') {
      ++i_;
    } else {
      digits();
    }
    if (i_ < s_.size() && s_[i_] == '.') {
      ++i_;
      digits();
    }
    if (i_ < s_.size() && (s_[i_] == 'e' || s_[i_] == 'E')) {
      ++i_;
      if (i_ < s_.size() && (s_[i_] == '+' || s_[i_] == '-')) ++i_;
      digits();
    }
    return std::strtod(std::string(s_.substr(start, i_ - start)).c_str(), nullptr);
  }

  // The four hexadecimal digits after "\u" (i_ on the 'u'); i_ ends on the last digit.
  unsigned hex4() {
    unsigned cp = 0;
    for (int k = 0; k < 4; ++k) {
      ++i_;
      if (i_ == s_.size() || !std::isxdigit(static_cast<unsigned char>(s_[i_]))) {
        fail("\\u needs four hexadecimal digits");
      }
      const auto h = static_cast<unsigned char>(s_[i_]);
      cp = cp * 16 + static_cast<unsigned>(std::isdigit(h) ? h - '0' : std::tolower(h) - 'a' + 10);
    }
    return cp;
  }
  // A string at i_ (its opening quote), escapes decoded.
  std::string string() {
    std::string out;
    ++i_;
    for (;;) {
      if (i_ == s_.size()) fail("a string is not closed");
      const auto c = static_cast<unsigned char>(s_[i_]);
      if (c == '"') {
        ++i_;
        return out;
      }
      if (c < 0x20) fail("a control character inside a string");
      if (c != '\\') {
        out += static_cast<char>(c);
        ++i_;
        continue;
      }
      ++i_;
      if (i_ == s_.size()) fail("a string is not closed");
      const char e = s_[i_];
      switch (e) {
        case '"': case '\\': case '/': out += e; break;
        case 'b': out += '\b'; break;
        case 'f': out += '\f'; break;
        case 'n': out += '\n'; break;
        case 'r': out += '\r'; break;
        case 't': out += '\t'; break;
        case 'u': {
          unsigned cp = hex4();
          // A high surrogate followed by an escaped low one is one code point; any other
          // surrogate is not a character: U+FFFD.
          if (cp >= 0xD800 && cp < 0xDC00 && s_.substr(i_ + 1, 2) == "\\u") {
            const std::size_t at = i_;
            i_ += 2;
            const unsigned low = hex4();
            if (low >= 0xDC00 && low < 0xE000) {
              cp = 0x10000 + ((cp - 0xD800) << 10) + (low - 0xDC00);
            } else {
              i_ = at;  // the second escape is read again as a character of its own
              cp = 0xFFFD;
            }
          } else if (cp >= 0xD800 && cp < 0xE000) {
            cp = 0xFFFD;
          }
          append_utf8(out, cp);
          break;
        }
        default: fail("an unknown escape in a string");
      }
      ++i_;
    }
  }

  std::string_view s_;
  const std::string& source_;
  std::size_t i_ = 0;
};

// The fields of a view, as viewer.js reads them: every key present with its type, every per-cycle
// array of the size the cycle, component and pair counts give, every index in range. Throws
// InputError(source, 1, "<path of the field>", what is wrong).
class ViewFields {
 public:
  explicit ViewFields(const std::string& source) : source_(source) {}

  void check(const Json& root) {
    object(root, "(document)");
    only_keys(root, "", {"format", "version", "settings", "reasons", "robots", "components",
                         "pairs", "cycles", "t", "geometry", "margin_unit", "runs"});
    // check_view_json has read the first format and version from the head; either given again
    // (which the page's parser would take instead) is "given twice" here.
    member(root, "format", "");
    member(root, "version", "");
    const Json& settings = member(root, "settings", "");
    const std::initializer_list<std::string_view> kSettings{"cell", "trajectory", "pairs_scope",
                                                            "revision"};
    only_keys(settings, "settings", kSettings);
    for (const std::string_view key : kSettings) {
      text(member(settings, std::string(key), "settings"), "settings." + std::string(key));
    }
    const std::vector<std::string> reasons = strings(member(root, "reasons", ""), "reasons");
    if (reasons.size() != std::size(kReasons)) {
      fail("reasons", "lists " + std::to_string(reasons.size()) + " reasons, this version has " +
                          std::to_string(std::size(kReasons)));
    }
    for (std::size_t k = 0; k < reasons.size(); ++k) {
      if (reasons[k] != to_string(kReasons[k])) {
        fail("reasons[" + std::to_string(k) + "]",
             quoted_excerpt(reasons[k]) + " is not the reason '" +
                 std::string(to_string(kReasons[k])) + "' of this version");
      }
    }
    const std::vector<std::string> robot_names = strings(member(root, "robots", ""), "robots");
    const std::size_t robots = robot_names.size();
    if (robots == 0) fail("robots", "no robot");
    if (const auto [k, m] = first_repeat(robot_names); k != m) {
      fail("robots[" + std::to_string(k) + "]", quoted_excerpt(robot_names[k]) + " given twice");
    }
    const Json& components = member(root, "components", "");
    only_keys(components, "components", {"names", "robot", "radius"});
    const std::size_t c =
        strings(member(components, "names", "components"), "components.names").size();
    if (c == 0) fail("components.names", "no component");
    const Json& robot_of = sized(member(components, "robot", "components"), "components.robot", c);
    const Json& radius = sized(member(components, "radius", "components"), "components.radius", c);
    std::vector<char> has_component(robots, 0);
    for (std::size_t k = 0; k < c; ++k) {
      const std::string at = "[" + std::to_string(k) + "]";
      has_component[static_cast<std::size_t>(integer(robot_of.items[k], "components.robot" + at, 0,
                                                     static_cast<double>(robots) - 1))] = 1;
      finite(radius.items[k], "components.radius" + at, 0.0);
    }
    for (std::size_t r = 0; r < robots; ++r) {
      if (!has_component[r]) fail("robots[" + std::to_string(r) + "]", "a robot without a component");
    }
    const Json& pairs = array(member(root, "pairs", ""), "pairs");
    for (std::size_t k = 0; k < pairs.items.size(); ++k) {
      const std::string at = "pairs[" + std::to_string(k) + "]";
      const Json& pair = sized(pairs.items[k], at, 2);
      integer(pair.items[0], at + "[0]", 0, static_cast<double>(c) - 1);
      integer(pair.items[1], at + "[1]", 0, static_cast<double>(c) - 1);
      if (pair.items[0].number == pair.items[1].number) fail(at, "a component paired with itself");
    }
    std::vector<std::pair<double, double>> unordered;  // each pair as (smaller, larger) index
    for (const Json& pair : pairs.items) {
      const double a = pair.items[0].number, b = pair.items[1].number;
      unordered.emplace_back(std::min(a, b), std::max(a, b));
    }
    if (const auto [k, m] = first_repeat(unordered); k != m) {
      fail("pairs[" + std::to_string(k) + "]",
           "the pair of pairs[" + std::to_string(m) + "] given twice");
    }
    const std::size_t p = pairs.items.size();
    const auto n = static_cast<std::size_t>(
        integer(member(root, "cycles", ""), "cycles", 1, limits::trajectory_samples.max));
    const std::vector<unsigned char> t = bytes(member(root, "t", ""), "t", 8 * n);
    double previous = -std::numeric_limits<double>::infinity();
    for (std::size_t k = 0; k < n; ++k) {
      double v;
      std::memcpy(&v, t.data() + 8 * k, 8);
      if (!std::isfinite(v) || !(v > previous)) {
        fail("t", "cycle " + std::to_string(k) + "'s time " + format_double(v) +
                      " is not finite and after the previous one");
      }
      previous = v;
    }
    const Json& geometry = member(root, "geometry", "");
    only_keys(geometry, "geometry", {"centre", "unit", "int16"});
    const Json& centre = sized(member(geometry, "centre", "geometry"), "geometry.centre", 3);
    for (std::size_t k = 0; k < 3; ++k) {
      const std::string at = "geometry.centre[" + std::to_string(k) + "]";
      if (!(std::abs(finite(centre.items[k], at, -kMaxCoordinate_m)) <= kMaxCoordinate_m)) {
        fail(at, "beyond the capsule domain, " + format_double(kMaxCoordinate_m) + " m");
      }
    }
    // The writer's unit is half the extent over 32000: at most that of the whole capsule domain.
    positive(member(geometry, "unit", "geometry"), "geometry.unit", kMaxCoordinate_m / 32000.0);
    bytes(member(geometry, "int16", "geometry"), "geometry.int16", n * c * 6 * 2);
    positive(member(root, "margin_unit", ""), "margin_unit", 1.0);
    const Json& runs = array(member(root, "runs", ""), "runs");
    if (runs.items.empty()) fail("runs", "no run");
    for (std::size_t r = 0; r < runs.items.size(); ++r) {
      run(runs.items[r], "runs[" + std::to_string(r) + "]", n, p);
    }
  }

 private:
  void run(const Json& run, const std::string& at, std::size_t n, std::size_t p) {
    object(run, at);
    only_keys(run, at, {"backend", "criterion", "skip_policy", "response_time", "safety", "summary",
                        "stop", "reason", "pair", "skipped", "distance", "margin", "kappa",
                        "critical", "velocity", "pair_margins"});
    text(member(run, "backend", at), at + ".backend");
    const std::string criterion = text(member(run, "criterion", at), at + ".criterion");
    if (!criterion_from_string(criterion)) fail(at + ".criterion", "unknown criterion " + quoted_excerpt(criterion));
    const std::string policy = text(member(run, "skip_policy", at), at + ".skip_policy");
    if (!skip_policy_from_string(policy)) fail(at + ".skip_policy", "unknown skip policy " + quoted_excerpt(policy));
    finite(member(run, "response_time", at), at + ".response_time", 0.0);
    finite(member(run, "safety", at), at + ".safety", 0.0);
    const Json& summary = member(run, "summary", at);
    object(summary, at + ".summary");
    for (const char* key : {"first_stop_t", "first_contact_t", "lead_time"}) {
      const Json& v = member(summary, key, at + ".summary");
      if (v.kind != Json::Kind::null) finite(v, at + ".summary." + key, -std::numeric_limits<double>::infinity());
    }
    for (const char* key : {"outcome", "first_stop_reason"}) {
      text(member(summary, key, at + ".summary"), at + ".summary." + key);
    }
    const Json& false_stop = member(summary, "false_stop", at + ".summary");
    if (false_stop.kind != Json::Kind::boolean && false_stop.kind != Json::Kind::null) {
      fail(at + ".summary.false_stop", "expected true, false or null");
    }
    const std::vector<unsigned char> stop = bytes(member(run, "stop", at), at + ".stop", n);
    const std::vector<unsigned char> reason = bytes(member(run, "reason", at), at + ".reason", n);
    const std::vector<unsigned char> pair = bytes(member(run, "pair", at), at + ".pair", 2 * n);
    for (std::size_t k = 0; k < n; ++k) {
      if (stop[k] > 1) fail(at + ".stop", "cycle " + std::to_string(k) + ": not 0 or 1");
      if (reason[k] >= std::size(kReasons)) {
        fail(at + ".reason", "cycle " + std::to_string(k) + ": reason " + std::to_string(reason[k]) +
                                 " is not one of the " + std::to_string(std::size(kReasons)));
      }
      // A verdict is STOP exactly when it has a reason (WatchdogVerdict): the page draws both.
      if ((stop[k] == 1) != (kReasons[reason[k]] != StopReason::none)) {
        fail(at + ".reason", "cycle " + std::to_string(k) + ": reason '" +
                                 std::string(to_string(kReasons[reason[k]])) + "' with " +
                                 (stop[k] == 1 ? "STOP" : "GO"));
      }
      std::int16_t dp;
      std::memcpy(&dp, pair.data() + 2 * k, 2);
      if (dp < -1 || dp >= static_cast<long>(p)) {
        fail(at + ".pair", "cycle " + std::to_string(k) + ": pair " + std::to_string(dp) +
                               " is not -1 or one of the " + std::to_string(p) + " pairs");
      }
    }
    bytes(member(run, "skipped", at), at + ".skipped", n);
    for (const char* key : {"distance", "margin", "kappa"}) {
      bytes(member(run, key, at), at + "." + key, 4 * n);
    }
    for (const char* key : {"critical", "velocity"}) bytes(member(run, key, at), at + "." + key, 24 * n);
    bytes(member(run, "pair_margins", at), at + ".pair_margins", 2 * n * p);
  }

  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw InputError(source_, 1, field, what);
  }
  // The first entry (in order) equal to an earlier one, and that earlier one: {k, m} with m < k;
  // {0, 0} when every entry is different. In n log n: views hold thousands of pairs.
  template <class T>
  static std::pair<std::size_t, std::size_t> first_repeat(const std::vector<T>& v) {
    std::vector<std::size_t> order(v.size());
    for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t x, std::size_t y) { return v[x] < v[y]; });
    std::pair<std::size_t, std::size_t> first{0, 0};
    for (std::size_t k = 1; k < order.size(); ++k) {
      // Equal entries are adjacent, the earliest first (stable): order[k] repeats order[k - 1].
      if (!(v[order[k - 1]] < v[order[k]]) && (first.first == first.second || order[k] < first.first)) {
        first = {order[k], order[k - 1]};
      }
    }
    return first;
  }
  static std::string kind_name(Json::Kind k) {
    switch (k) {
      case Json::Kind::null: return "null";
      case Json::Kind::boolean: return "a boolean";
      case Json::Kind::number: return "a number";
      case Json::Kind::string: return "a string";
      case Json::Kind::array: return "an array";
      case Json::Kind::object: return "an object";
    }
    return "?";
  }
  void expect(const Json& v, Json::Kind k, const std::string& at) const {
    if (v.kind != k) fail(at, "expected " + kind_name(k) + ", got " + kind_name(v.kind));
  }
  void object(const Json& v, const std::string& at) const { expect(v, Json::Kind::object, at); }
  const Json& array(const Json& v, const std::string& at) const {
    expect(v, Json::Kind::array, at);
    return v;
  }
  const Json& member(const Json& obj, const std::string& key, const std::string& at) const {
    const std::string where = at.empty() ? key : at + "." + key;
    object(obj, at.empty() ? "(document)" : at);
    const Json* found = nullptr;
    for (std::size_t k = 0; k < obj.keys.size(); ++k) {
      if (obj.keys[k] != key) continue;
      if (found != nullptr) fail(where, "given twice");
      found = &obj.items[k];
    }
    if (found == nullptr) fail(where, "missing");
    return *found;
  }
  // An object with a key the format does not have: a typo, or a file of another version; either way
  // not the view it looks like (the summary's keys are the replay's and are not listed here).
  void only_keys(const Json& obj, const std::string& at,
                 std::initializer_list<std::string_view> keys) const {
    object(obj, at.empty() ? "(document)" : at);
    for (const std::string& key : obj.keys) {
      if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
        fail(at.empty() ? key : at + "." + key, "unknown key (not a field of this view format)");
      }
    }
  }
  const Json& sized(const Json& v, const std::string& at, std::size_t size) const {
    array(v, at);
    if (v.items.size() != size) {
      fail(at, "has " + std::to_string(v.items.size()) + " entries, expected " + std::to_string(size));
    }
    return v;
  }
  std::string text(const Json& v, const std::string& at) const {
    expect(v, Json::Kind::string, at);
    return v.text;
  }
  std::vector<std::string> strings(const Json& v, const std::string& at) const {
    array(v, at);
    std::vector<std::string> out;
    for (std::size_t k = 0; k < v.items.size(); ++k) {
      out.push_back(text(v.items[k], at + "[" + std::to_string(k) + "]"));
    }
    return out;
  }
  double finite(const Json& v, const std::string& at, double lowest) const {
    expect(v, Json::Kind::number, at);
    if (!std::isfinite(v.number) || !(v.number >= lowest)) {
      fail(at, format_double(v.number) + (std::isfinite(lowest) ? " is not a finite number >= " + format_double(lowest)
                                                                 : " is not a finite number"));
    }
    return v.number;
  }
  void positive(const Json& v, const std::string& at, double most) const {
    const double x = finite(v, at, 0.0);
    if (!(x > 0.0 && x <= most)) fail(at, format_double(x) + " is not in (0, " + format_double(most) + "]");
  }
  double integer(const Json& v, const std::string& at, double lo, double hi) const {
    expect(v, Json::Kind::number, at);
    if (!(v.number >= lo && v.number <= hi) || v.number != std::floor(v.number)) {
      fail(at, format_double(v.number) + " is not an integer in [" + format_double(lo) + ", " +
                   format_double(hi) + "]");
    }
    return v.number;
  }
  // A base64 string of exactly `size` bytes, decoded.
  std::vector<unsigned char> bytes(const Json& v, const std::string& at, std::size_t size) const {
    const std::string& s = text(v, at);
    if (s.size() % 4 != 0) fail(at, "base64 of " + std::to_string(s.size()) + " characters, not a multiple of 4");
    const std::size_t pad = s.size() >= 1 && s.back() == '=' ? (s.size() >= 2 && s[s.size() - 2] == '=' ? 2 : 1) : 0;
    const std::size_t have = s.size() / 4 * 3 - pad;
    if (have != size) {
      fail(at, "holds " + std::to_string(have) + " bytes, expected " + std::to_string(size));
    }
    std::vector<unsigned char> out;
    out.reserve(size);
    unsigned acc = 0;
    int bits = 0;
    for (std::size_t k = 0; k < s.size() - pad; ++k) {
      const char ch = s[k];
      int d;
      if (ch >= 'A' && ch <= 'Z') d = ch - 'A';
      else if (ch >= 'a' && ch <= 'z') d = ch - 'a' + 26;
      else if (ch >= '0' && ch <= '9') d = ch - '0' + 52;
      else if (ch == '+') d = 62;
      else if (ch == '/') d = 63;
      else fail(at, "not base64 at character " + std::to_string(k));
      acc = (acc << 6) | static_cast<unsigned>(d);
      bits += 6;
      if (bits >= 8) {
        bits -= 8;
        out.push_back(static_cast<unsigned char>((acc >> bits) & 0xFF));
      }
    }
    return out;
  }

  const std::string& source_;
};

}  // namespace

void check_view_json(const std::string& text, const std::string& source) {
  const std::string head =
      "{\"format\":\"capwatch-view\",\"version\":" + std::to_string(kFormatVersion) + ",";
  if (text.compare(0, head.size(), head) != 0) {
    throw InputError(source, 1, "format",
                     "not a capwatch view of version " + std::to_string(kFormatVersion) +
                         " (it starts " + quoted_excerpt(text.substr(0, 60)) + ")");
  }
  std::string_view body(text);
  if (!body.empty() && body.back() == '\n') body.remove_suffix(1);
  const std::size_t bad = body.find_first_of("<\n\r");
  if (bad != std::string_view::npos) {
    throw InputError(source, 1, "text",
                     "holds a character a view never writes at byte " + std::to_string(bad));
  }
  ViewFields(source).check(JsonReader(body, source).read());
}

std::string three_js_path() { return CAPWATCH_THREE_JS; }
std::string three_js_license_path() { return CAPWATCH_THREE_LICENSE; }

void check_view_assets() {
  read_asset(three_js_path(), "three.js");
  read_asset(three_js_license_path(), "three.js license");
}

std::string view_html(std::string_view data, const std::string& title) {
  return view_html(data, title, three_js_path(), three_js_license_path());
}

std::string view_html(std::string_view data, const std::string& title, const std::string& three_js,
                      const std::string& three_js_license) {
  const std::string three = read_asset(three_js, "three.js");
  std::string license = read_asset(three_js_license, "three.js license");
  // The license goes into a /* */ comment: no "*/" may end it early.
  for (std::size_t p; (p = license.find("*/")) != std::string::npos;) license.replace(p, 2, "* /");
  std::string js_three = three;
  for (std::size_t p = 0; (p = js_three.find("</script", p)) != std::string::npos; p += 2) {
    js_three.replace(p, 2, "<\\/");
  }
  return fill(kViewerHtml, {{"TITLE", html_escape(title)},
                            {"THREE_LICENSE", license},
                            {"THREE_JS", js_three},
                            {"DATA", data},
                            {"VIEWER_JS", kViewerJs}});
}

std::string index_html(const std::string& title, const std::vector<std::string>& columns,
                       const std::vector<IndexRow>& rows) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>"
    << html_escape(title)
    << "</title><style>body{font:14px system-ui,sans-serif;margin:1.5em;background:#fafafa}"
       "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:3px 8px;"
       "text-align:left}th{background:#eee}.in_time{background:#d8f5d0}.late{background:#ffe3a8}"
       ".missed{background:#ffc4c4}.unavoidable{background:#e4d8f5}.no_contact{color:#555}"
       "</style></head><body><h1>"
    << html_escape(title) << "</h1>\n<table><tr><th>view</th><th>first contact (s)</th>";
  for (const std::string& c : columns) h << "<th>" << html_escape(c) << "</th>";
  h << "</tr>\n";
  for (const IndexRow& r : rows) {
    h << "<tr><td><a href=\"" << html_escape(r.href) << "\">" << html_escape(r.label)
      << "</a></td><td>";
    char buf[32];
    if (r.first_contact_t_s) {
      std::snprintf(buf, sizeof buf, "%.3f", *r.first_contact_t_s);
      h << buf;
    } else {
      h << "—";
    }
    h << "</td>";
    for (std::size_t c = 0; c < r.outcome.size(); ++c) {
      h << "<td class=\"" << html_escape(r.outcome[c]) << "\">" << html_escape(r.outcome[c]);
      if (std::isfinite(r.lead_time_s[c])) {
        std::snprintf(buf, sizeof buf, "%.3f", r.lead_time_s[c]);
        h << ", lead " << buf << " s";
      }
      if (r.false_stop[c]) h << ", false stop";
      h << "</td>";
    }
    h << "</tr>\n";
  }
  h << "</table>\n<p>Outcomes as in docs/watchdog.md (\"Outcomes\"): in_time, late, missed, "
       "unavoidable, no_contact; a false stop is a first stop with no contact within 2 t_r.</p>"
       "</body></html>\n";
  return h.str();
}

}  // namespace capwatch::viewer
