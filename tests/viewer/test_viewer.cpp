// The viewer's data and pages: what a page carries is what the replay decided, the files it needs
// are named when missing, and `replay --html`, `view` and `evaluate --html` write them.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "capwatch/testing/temp_dir.hpp"
#include "capwatch/viewer/view.hpp"
#include "capwatch/watchdog/trajectory.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace capwatch {
namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;
const std::string kCell = kRoot + "/data/cells/two_irb120.ini";
// "The ground truth is known: no contact", so that the library tests do not compute it.
const std::optional<std::optional<double>> kNoContact{std::optional<double>{}};

using testing::slurp;

// The JSON between the page's data tags.
std::string page_data(const std::string& html) {
  const std::string open = "<script type=\"application/json\" id=\"capwatch-data\">";
  const std::size_t a = html.find(open);
  const std::size_t b = html.find("</script>", a);
  if (a == std::string::npos || b == std::string::npos) return {};
  return html.substr(a + open.size(), b - a - open.size());
}

struct Fixture {
  kinematics::Cell cell = kinematics::Cell::load(kCell);
  std::vector<PairIndex> pairs;
  Registry registry = make_registry();
  Trajectory traj;
  Fixture() {
    for (std::uint32_t a = 0; a < cell.num_components(); ++a) {
      for (std::uint32_t b = a + 1; b < cell.num_components(); ++b) {
        if (cell.robot_of(a) != cell.robot_of(b)) pairs.push_back({a, b});
      }
    }
    traj = read_trajectory_csv(kRoot + "/data/trajectories/collide_fast_s5.csv", cell.robot_names(),
                               cell.joints_per_robot());
  }
};

// Every recorded cycle carries the replay's own verdict, reason, deciding pair and margin, and the
// pair margins the core watchdog computed: their minimum is the verdict's margin of eq. (3).
TEST(Viewer, ARecordedRunIsTheReplaysDecisionCycleByCycle) {
  Fixture f;
  viewer::ViewBuilder b(f.cell, f.pairs, {"cell", "traj", "inter", "rev"});
  ReplayOptions o;
  o.backend = "exact";
  const ReplayResult r = b.add_run(f.traj, o, f.registry, kNoContact);
  const viewer::View& v = b.view();
  ASSERT_EQ(v.runs.size(), 1u);
  const viewer::ViewRun& run = v.runs[0];
  ASSERT_EQ(v.t_s.size(), r.cycles.size());
  ASSERT_EQ(v.capsules_W.size(), r.cycles.size() * f.cell.num_components() * 6);
  ASSERT_EQ(run.pair_margins_m.size(), r.cycles.size() * f.pairs.size());
  std::size_t with_margin = 0;
  for (std::size_t i = 0; i < r.cycles.size(); ++i) {
    const WatchdogVerdict& w = r.cycles[i].verdict;
    EXPECT_EQ(v.t_s[i], r.cycles[i].t_s);
    EXPECT_EQ(run.stop[i] == 1, w.stop);
    EXPECT_EQ(run.reason[i], static_cast<std::uint8_t>(w.reason));
    EXPECT_EQ(run.deciding_pair[i], w.deciding_pair);
    if (std::isnan(w.margin_m)) continue;
    ++with_margin;
    float lowest = INFINITY;
    for (std::size_t p = 0; p < f.pairs.size(); ++p) {
      const float m = run.pair_margins_m[i * f.pairs.size() + p];
      if (!std::isnan(m)) lowest = std::fmin(lowest, m);
    }
    EXPECT_EQ(lowest, static_cast<float>(w.margin_m)) << "cycle " << i;
    EXPECT_EQ(run.pair_margins_m[i * f.pairs.size() + static_cast<std::size_t>(w.deciding_pair)],
              static_cast<float>(w.margin_m));
  }
  EXPECT_GT(with_margin, r.cycles.size() / 2);
  EXPECT_EQ(run.summary.first_stop_t_s, r.summary.first_stop_t_s);
}

// The capsules of a cycle are the cell's forward kinematics of that cycle's sample.
TEST(Viewer, TheGeometryIsTheCellsForwardKinematics) {
  Fixture f;
  viewer::ViewBuilder b(f.cell, f.pairs, {"cell", "traj", "inter", "rev"});
  b.add_run(f.traj, ReplayOptions{}, f.registry, kNoContact);
  const viewer::View& v = b.view();
  kinematics::CellState state = f.cell.make_state();
  std::vector<Capsule> caps = f.cell.make_capsule_buffer();
  const std::size_t n = f.cell.num_components();
  for (std::size_t i : {std::size_t{0}, v.t_s.size() / 2, v.t_s.size() - 1}) {
    f.cell.capsules_W(f.traj.q_rad[i + 1], state, caps);  // sample 0 primes: cycle i is sample i+1
    for (std::size_t c = 0; c < n; ++c) {
      for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(v.capsules_W[(i * n + c) * 6 + static_cast<std::size_t>(k)], caps[c].p0_W[k]);
        EXPECT_EQ(v.capsules_W[(i * n + c) * 6 + 3 + static_cast<std::size_t>(k)], caps[c].p1_W[k]);
      }
      EXPECT_EQ(v.radii_m[c], caps[c].radius_m);
    }
  }
}

// view_json stays within its estimate, starts with the header check_view_json demands, holds no
// '<' (it is embedded in a script tag), and check_view_json refuses anything else, naming the file.
TEST(Viewer, ViewJsonIsCheckedAndWithinItsEstimate) {
  Fixture f;
  viewer::ViewBuilder b(f.cell, f.pairs, {"<cell>", "traj</script>", "inter", "rev"});
  b.add_run(f.traj, ReplayOptions{}, f.registry, kNoContact);
  ReplayOptions o;
  o.backend = "paper";
  b.add_run(f.traj, o, f.registry, kNoContact);
  const std::string j = viewer::view_json(b.view());
  EXPECT_EQ(j.find('<'), std::string::npos);
  EXPECT_NO_THROW(viewer::check_view_json(j, "v.json"));
  EXPECT_LE(static_cast<double>(j.size()),
            viewer::estimated_view_bytes(b.view().t_s.size(), f.cell.num_components(),
                                         f.pairs.size(), 2));
  try {
    viewer::check_view_json("{\"format\":\"something else\"}", "v.json");
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("v.json"), std::string::npos) << e.what();
  }
  EXPECT_THROW(viewer::check_view_json(j.substr(0, 60) + "</script>", "v.json"), InputError);
}

// Without three.js the page cannot be written: InputError naming the missing file.
TEST(Viewer, AMissingThreeJsIsNamed) {
  testing::TempDir dir;
  const std::string missing = dir.path("no/three.min.js");
  try {
    viewer::view_html("{}", "t", missing, viewer::three_js_license_path());
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("libjs-three"), std::string::npos) << e.what();
  }
}

bool have_three() { return std::filesystem::exists(viewer::three_js_path()); }

// replay --html writes one page with three.js, its license, the data and the viewer script
// inlined (no external reference); view --in of the --out folder writes the same data; --compare
// puts one run per backend into the page and prints one summary per backend.
TEST(ViewerCli, ReplayHtmlViewAndCompareWriteSelfContainedPages) {
  if (!have_three()) GTEST_SKIP() << viewer::three_js_path() << " missing (libjs-three)";
  testing::TempDir dir;
  const std::string traj = kRoot + "/data/trajectories/collide_fast_s5.csv";
  auto r = testing::cli_run({"replay", "--cell", kCell, "--trajectory", traj, "--out",
                             dir.path("out"), "--html", dir.path("a.html")});
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string page = slurp(dir.path("a.html"));
  EXPECT_NE(page.find("Copyright"), std::string::npos);  // the license comment
  EXPECT_EQ(page.find("src=\"http"), std::string::npos);
  EXPECT_EQ(page.find("<script src"), std::string::npos);
  EXPECT_NE(page.find("data-capwatch=\"loading\""), std::string::npos);
  const std::string data = page_data(page);
  ASSERT_FALSE(data.empty());
  EXPECT_NO_THROW(viewer::check_view_json(data, "page"));
  r = testing::cli_run({"view", "--in", dir.path("out"), "--html", dir.path("b.html")});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(page_data(slurp(dir.path("b.html"))), data);

  r = testing::cli_run({"replay", "--cell", kCell, "--trajectory", traj, "--compare",
                        "exact,paper", "--html", dir.path("c.html")});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("{\"backend\":\"exact\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\n{\"backend\":\"paper\""), std::string::npos) << r.out;
  const std::string c = page_data(slurp(dir.path("c.html")));
  EXPECT_NE(c.find("\"runs\":[{\"backend\":\"exact\""), std::string::npos);
  EXPECT_NE(c.find("},{\"backend\":\"paper\""), std::string::npos);
}

// A view.json that starts right but is not JSON further on (truncated, a bracket missing or extra,
// a string not closed, a bad number or escape, text after the end) is refused by view with one
// line naming the file and the byte, exit 2, and no page: it used to give a blank page. Every JSON
// form (escapes, exponents, empty containers) passes the grammar, and a deep nesting is refused by
// its depth without overflowing the stack.
// The view.json of a replay of collide_fast_s5.csv into dir/out.
std::string saved_view(const testing::TempDir& dir) {
  const auto r = testing::cli_run({"replay", "--cell", kCell, "--trajectory",
                                   kRoot + "/data/trajectories/collide_fast_s5.csv", "--out",
                                   dir.path("out")});
  EXPECT_EQ(r.rc, 0) << r.err;
  return slurp(dir.path("out/view.json"));
}

TEST(ViewerCli, MalformedViewJsonIsRefusedNamingTheFile) {
  if (!have_three()) GTEST_SKIP() << viewer::three_js_path() << " missing (libjs-three)";
  testing::TempDir dir;
  std::string good = saved_view(dir);
  ASSERT_FALSE(good.empty());
  testing::CliRun r;
  ASSERT_EQ(good.back(), '\n');
  good.pop_back();
  ASSERT_EQ(good.back(), '}');
  const std::size_t comma = good.find(',', good.size() / 2);
  const std::size_t quote = good.find('"', good.size() / 2);
  const std::size_t colon = good.find(':', good.size() / 2);
  ASSERT_NE(comma, std::string::npos);
  const std::vector<std::string> bad{
      good.substr(0, good.size() - 1),                        // truncated: '}' missing
      good.substr(0, good.size() / 2),                        // cut in the middle
      good + "}",                                             // one '}' too many
      good + " x",                                            // text after the end
      good.substr(0, comma) + ";" + good.substr(comma + 1),   // a separator replaced
      good.substr(0, quote) + good.substr(quote + 1),         // a quote dropped
      good.substr(0, colon + 1) + "01" + good.substr(colon + 1),  // a number with a leading 0
      good.substr(0, colon + 1) + "[1,]," + good.substr(colon + 1),
      good.substr(0, colon + 1) + "\"\\q\"," + good.substr(colon + 1),
      good.substr(0, colon + 1) + "tru," + good.substr(colon + 1)};
  const std::string file = dir.path("bad/view.json");
  for (const std::string& text : bad) {
    dir.file("bad/view.json", text + "\n");
    r = testing::cli_run({"view", "--in", dir.path("bad"), "--html", dir.path("a.html")});
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_EQ(r.err.find("capwatch view: " + file + ":1: json: malformed JSON at byte "), 0u)
        << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.path("a.html")));
  }
  // Grammatical JSON that is no view: refused by its fields, and a hostile nesting by its depth
  // (without overflowing the stack).
  const std::string head = good.substr(0, good.find(",", good.find(",") + 1) + 1);  // format, version
  const std::vector<std::pair<std::string, std::string>> tails{
      {R"("a":[],"b":{},"c":[true,false,null,-0.5e+3,1E2,0],"d":"\u00e9\"\\\/"})",
       ":1: a: unknown key"},
      {"\"a\":" + std::string(100000, '[') + std::string(100000, ']') + "}",
       ":1: json: nested deeper than 16 levels"}};
  for (const auto& [tail, message] : tails) {
    try {
      viewer::check_view_json(head + tail, "v.json");
      ADD_FAILURE() << "accepted " << tail.substr(0, 80);
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()).find("v.json" + message), 0u) << e.what();
    }
  }
}

TEST(ViewerCli, AViewJsonWithWrongFieldsIsRefusedNamingTheField) {
  // Proves that check_view_json reads the fields as the page does: a view.json that is good JSON
  // but misses a field, has an array of the wrong size, an index or a reason out of range, an
  // unknown criterion, a non-positive scale, a damaged base64 string, a key given twice, a key the
  // format does not have (a typo: it was ignored) or a component paired with itself is
  // exit 2 with one line naming the file and the field's path; before, `capwatch view` wrote a
  // page that failed in the browser. The unchanged file passes.
  if (!have_three()) GTEST_SKIP() << viewer::three_js_path() << " missing (libjs-three)";
  testing::TempDir dir;
  const std::string good = saved_view(dir);
  ASSERT_FALSE(good.empty());
  EXPECT_NO_THROW(viewer::check_view_json(good, "v.json"));
  testing::CliRun r;
  // `good` with the first `from` after `after` replaced by `to`.
  auto edit = [&](const std::string& after, const std::string& from, const std::string& to) {
    const std::size_t at = good.find(from, good.find(after));
    EXPECT_NE(at, std::string::npos) << from;
    return good.substr(0, at) + to + good.substr(at + from.size());
  };
  const std::string cycles = "\"cycles\":" + std::to_string(std::stoi(good.substr(good.find("\"cycles\":") + 9)));
  // `good` with the number after the first `key` replaced by `value`.
  auto with_value = [&](const std::string& key, const std::string& value) {
    const std::size_t at = good.find(key) + key.size();
    return good.substr(0, at) + value + good.substr(good.find_first_of(",}", at));
  };
  const std::size_t pairs_at = good.find("\"pairs\":[") + 9;
  const std::string first_pair = good.substr(pairs_at, good.find(']', pairs_at) + 1 - pairs_at);
  // The first run's stop flags all 0 (base64 'A'), its reasons kept: its STOP cycles say GO.
  std::string all_go = good;
  const std::size_t flags_at = all_go.find("\"stop\":\"") + 8;
  for (std::size_t k = flags_at; all_go[k] != '"' && all_go[k] != '='; ++k) all_go[k] = 'A';
  const std::string stop_field = "\"stop\":\"";
  const std::vector<std::pair<std::string, std::string>> cases{
      {edit("", ",\"runs\":[", ",\"ruins\":["), "ruins: unknown key"},
      {edit("", cycles + ",", ""), "cycles: missing"},
      {edit("", "\"revision\":", "\"revison\":"), "settings.revison: unknown key"},
      {edit("", "\"backend\":", "\"colour\":1,\"backend\":"), "runs[0].colour: unknown key"},
      {edit("", "\"pairs\":[[", "\"pairs\":[[0,0],["), "pairs[0]: a component paired with itself"},
      {edit("", cycles, cycles + "1"), "t: holds "},
      {edit("", "\"pairs\":[[", "\"pairs\":[[9999,"), "pairs[0]: has 3 entries, expected 2"},
      {edit("", "\"pairs\":[[", "\"pairs\":[[9999],["), "pairs[0]: has 1 entries, expected 2"},
      {edit("", "\"criterion\":\"paper\"", "\"criterion\":\"nope\""), "runs[0].criterion: unknown criterion"},
      {edit("", "\"unit\":", "\"unit\":-"), "geometry.unit: -"},
      {edit("", "\"margin_unit\":", "\"margin_unit\":0,\"was\":"), "was: unknown key"},
      {edit("", "\"predicted_contact\"", "\"predicted\""), "reasons[1]: "},
      {edit("", stop_field, stop_field + "*"), "runs[0].stop: "},
      {edit("", "\"robots\":[", "\"robots\":[],\"robots\":["), "robots: given twice"},
      {edit("", "\"radius\":[", "\"radius\":[-1,"), "components.radius: has "},
      // A second format or version (the page's parser takes the last), a unit far beyond the
      // capsule domain, no cycle (its page said GO), a pair or a robot name given twice, a robot
      // without a component, and a cycle whose stop flag and reason disagree: each was accepted,
      // and the page failed or drew what no replay says.
      {edit("", "\"version\":1,", "\"version\":1,\"version\":2,"), "version: given twice"},
      {with_value("\"unit\":", "1e308"), "geometry.unit: 1e+308 is not in (0, 31.25]"},
      {with_value("\"cycles\":", "0"), "cycles: 0 is not an integer in [1, "},
      {edit("", "\"pairs\":[", "\"pairs\":[" + first_pair + ","), "pairs[1]: the pair of pairs[0] given twice"},
      {edit("", "\"robots\":[", "\"robots\":[\"r1\","), "robots[1]: 'r1' given twice"},
      {edit("", "\"robots\":[", "\"robots\":[\"extra\","), "robots[2]: a robot without a component"},
      {all_go, "runs[0].reason: cycle "},
  };
  const std::string file = dir.path("bad/view.json");
  for (const auto& [text, field] : cases) {
    dir.file("bad/view.json", text);
    r = testing::cli_run({"view", "--in", dir.path("bad"), "--html", dir.path("a.html")});
    EXPECT_EQ(r.rc, 2) << field << ": " << r.err;
    EXPECT_EQ(r.err.find("capwatch view: " + file + ":1: " + field), 0u) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir.path("a.html")));
  }
}

// Bad input to the viewer's commands is one line and exit 2: --compare with --backend, an unknown
// backend in --compare, a folder without view.json, a view.json that is not ours.
TEST(ViewerCli, BadInputExitsTwoNamingIt) {
  testing::TempDir dir;
  const std::string traj = kRoot + "/data/trajectories/collide_fast_s5.csv";
  auto r = testing::cli_run({"replay", "--cell", kCell, "--trajectory", traj, "--backend", "paper",
                             "--compare", "exact,paper", "--html", dir.path("a.html")});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--compare"), std::string::npos) << r.err;
  r = testing::cli_run({"replay", "--cell", kCell, "--trajectory", traj, "--compare",
                        "exact,psychic", "--html", dir.path("a.html")});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("psychic"), std::string::npos) << r.err;
  if (!have_three()) GTEST_SKIP() << viewer::three_js_path() << " missing (libjs-three)";
  r = testing::cli_run({"view", "--in", dir.path("nothing"), "--html", dir.path("a.html")});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("view.json"), std::string::npos) << r.err;
  dir.file("fake/view.json", "{\"format\":\"capwatch-view\",\"version\":99}\n");
  r = testing::cli_run({"view", "--in", dir.path("fake"), "--html", dir.path("a.html")});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not a capwatch view"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("a.html")));
}

// evaluate --html writes index.html linking one page per trajectory, each with every combination.
TEST(ViewerCli, EvaluateHtmlWritesAnIndexAndOnePagePerTrajectory) {
  if (!have_three()) GTEST_SKIP() << viewer::three_js_path() << " missing (libjs-three)";
  testing::TempDir dir;
  const auto r = testing::cli_run({"evaluate", "--cell", kCell, "--trajectories", "2", "--seed",
                                   "3", "--duration", "0.4", "--backends", "exact,paper",
                                   "--criteria", "paper", "--skip-policies", "previous", "--html",
                                   dir.path("views")});
  ASSERT_EQ(r.rc, 0) << r.err;
  const std::string index = slurp(dir.path("views/index.html"));
  EXPECT_NE(index.find("href=\"trajectory_000.html\""), std::string::npos);
  EXPECT_NE(index.find("href=\"trajectory_001.html\""), std::string::npos);
  EXPECT_NE(index.find("exact / paper"), std::string::npos);
  const std::string data = page_data(slurp(dir.path("views/trajectory_001.html")));
  EXPECT_NO_THROW(viewer::check_view_json(data, "page"));
  EXPECT_NE(data.find("seed 4"), std::string::npos);
  EXPECT_NE(data.find("},{\"backend\":\"paper\""), std::string::npos);
}

}  // namespace
}  // namespace capwatch
