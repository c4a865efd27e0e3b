// The replay and evaluate commands on malformed input: exit 2 with file, row and column.
#include "capwatch/kinematics/cell.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "capwatch/testing/temp_dir.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <tuple>
#include <utility>

#include <sys/stat.h>
#include <unistd.h>

namespace capwatch {
namespace {

const std::string kRoot = CAPWATCH_SOURCE_DIR;
using testing::CliRun;
CliRun run(const std::vector<std::string>& args) { return testing::cli_run(args); }
using testing::slurp;

TEST(ReplayCli, MalformedTrajectoriesExitTwoWithFileRowAndColumn) {
  const auto dir = std::filesystem::temp_directory_path() / "capwatch_replay_cli";
  std::filesystem::create_directories(dir);
  const std::string header = "t,r1.q1,r1.q2,r1.q3,r1.q4,r1.q5,r1.q6,r2.q1,r2.q2,r2.q3,r2.q4,r2.q5,r2.q6\n";
  const std::string good = "0,0,0,0,0,0,0,0,0,0,0,0,0\n";
  const auto file = (dir / "bad.csv").string();
  std::ofstream(file) << header << good << "0.004,0,0,x,0,0,0,0,0,0,0,0,0\n";
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  CliRun r = run({"replay", "--cell", cell, "--trajectory", file});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(file + ":3: row 1, column r1.q3: 'x' is not a number"), std::string::npos)
      << r.err;
  std::ofstream(file) << "t,r1.q1\n";
  r = run({"replay", "--cell", cell, "--trajectory", file});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(file + ":1: header column 3"), std::string::npos) << r.err;
  r = run({"replay", "--cell", cell, "--trajectory", file, "--criterion", "psychic"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--criterion: unknown value 'psychic'"), std::string::npos) << r.err;
  std::filesystem::remove_all(dir);
}

TEST(ReplayCli, AnHtmlPathThatIsAFifoOrAFolderIsRefusedAndLeftAlone) {
  // Proves --html onto a name that is not a regular file is exit 2 naming the path and the flag,
  // and leaves it as it was: the atomic write's rename replaced a FIFO or device (/dev/null run as
  // root became an HTML file) and failed on a folder only after the temporary file was written.
  testing::TempDir dir;
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  const std::string fifo = dir.path("page.html");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string folder = dir.path("folder.html");
  std::filesystem::create_directories(folder);
  for (const std::string& out : {fifo, folder}) {
    const CliRun r = run({"replay", "--cell", cell, "--trajectory", traj, "--html", out});
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("capwatch replay: " + out + ": --html: "), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  }
  EXPECT_TRUE(std::filesystem::is_fifo(fifo));
  EXPECT_TRUE(std::filesystem::is_directory(folder));
  EXPECT_TRUE(std::filesystem::is_empty(folder));
  std::size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 2u);  // no temporary file left beside them
}

TEST(ReplayCli, EveryFileOutputFlagIsCheckedBeforeAnyWorkOrOutput) {
  // Proves every command that writes a file named by a flag refuses a bad name (a folder, a FIFO,
  // a path under a missing folder or under a file, /dev/full, an unwritable folder) up front: exit
  // 2, one line naming the path and the flag, nothing on standard output (replay printed its
  // summary JSON and only then refused) and the bad name left as it was.
  testing::TempDir dir;
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  const std::string saved = dir.path("saved");
  ASSERT_EQ(run({"replay", "--cell", cell, "--trajectory", traj, "--out", saved}).rc, 0);
  const std::string folder = dir.path("folder.out");
  std::filesystem::create_directories(folder);
  const std::string fifo = dir.path("fifo.out");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const std::string plain = dir.file("plain.txt", "keep\n");
  std::vector<std::string> bad{folder, fifo, dir.path("missing/x.out"), plain + "/x.out",
                               "/dev/full"};
  if (::geteuid() != 0) {  // root writes into any folder
    const std::string locked = dir.path("locked");
    std::filesystem::create_directories(locked);
    ::chmod(locked.c_str(), 0500);
    bad.push_back(locked + "/x.out");
  }
  const std::vector<std::pair<std::string, std::vector<std::string>>> commands{
      {"--html", {"replay", "--cell", cell, "--trajectory", traj, "--html"}},
      {"--html", {"view", "--in", saved, "--html"}},
      {"--out", {"trajectory", "--cell", cell, "--duration", "1", "--out"}},
      {"--out", {"candidates", "--cell", cell, "--out"}},
      {"--output", {"pairs", "--backend", "exact", "--input", kRoot + "/data/pairs/demo.csv",
                    "--output"}},
      {"--output", {"accuracy", "--pairs", "10", "--adversarial-pairs", "10", "--backends",
                    "exact", "--output"}},
  };
  for (const auto& [flag, args] : commands) {
    for (const std::string& path : bad) {
      std::vector<std::string> a = args;
      a.push_back(path);
      const CliRun r = run(a);
      EXPECT_EQ(r.rc, 2) << a[0] << " " << path << ": " << r.err;
      EXPECT_EQ(r.err.find("capwatch " + a[0] + ": " + path + ": " + flag + ": "), 0u)
          << a[0] << " " << path << ": " << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
      EXPECT_EQ(r.out, "") << a[0] << " " << path;
    }
  }
  EXPECT_TRUE(std::filesystem::is_fifo(fifo));
  EXPECT_TRUE(std::filesystem::is_empty(folder));
  EXPECT_FALSE(std::filesystem::exists(dir.path("missing")));
  std::size_t entries = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, ::geteuid() != 0 ? 5u : 4u);  // saved, folder, fifo, plain (, locked)
}

TEST(ReplayCli, AnOutputOntoAnInputOfTheSameCommandIsRefusedAndTheInputKept) {
  // Proves that a file output naming one of the command's own inputs (by the same or another path)
  // is exit 2 with one line naming the output, its flag and the input, and that the input is
  // unchanged: before, each of these replaced the input with the output.
  testing::TempDir dir;
  std::filesystem::copy(kRoot + "/data", dir.path("data"), std::filesystem::copy_options::recursive);
  const std::string cell = dir.path("data/cells/two_irb120.ini");
  const std::string traj = dir.path("data/trajectories/collide_s5.csv");
  const std::string saved = dir.path("saved");
  ASSERT_EQ(run({"replay", "--cell", cell, "--trajectory", traj, "--out", saved}).rc, 0);
  const std::string pairs = dir.path("data/pairs/demo.csv");
  const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> cases{
      {cell, "--out", {"trajectory", "--cell", cell, "--duration", "1", "--out", cell}},
      {cell, "--out", {"trajectory", "--cell", cell, "--duration", "1", "--out",
                       dir.path("data/cells/../cells/two_irb120.ini")}},
      {saved + "/view.json", "--html", {"view", "--in", saved, "--html", saved + "/view.json"}},
      {pairs, "--output", {"pairs", "--backend", "exact", "--input", pairs, "--output", pairs}},
      {traj, "--html", {"replay", "--cell", cell, "--trajectory", traj, "--html", traj}},
      // The service's log is streamed (opened, so truncated, at start): refused before that.
      {cell, "--log", {"watchdog", "--cell", cell, "--listen", "0", "--log", cell}},
      {cell, "--latency-report",
       {"watchdog", "--cell", cell, "--listen", "0", "--latency-report", cell}},
  };
  // A folder of someone else's files as --out is refused before the replay (nothing printed).
  {
    const std::string theirs = dir.file("theirs/notes.txt", "keep\n");
    const CliRun r = run({"replay", "--cell", cell, "--trajectory", traj, "--out",
                          dir.path("theirs")});
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_NE(r.err.find("is not a capwatch results folder"), std::string::npos) << r.err;
    EXPECT_EQ(slurp(theirs), "keep\n");
  }
  // Both outputs are checked against the inputs before any is written: --out is not committed
  // when --html names the trajectory.
  {
    const CliRun r = run({"replay", "--cell", cell, "--trajectory", traj, "--out",
                          dir.path("fresh"), "--html", traj});
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_EQ(r.out, "");
    EXPECT_FALSE(std::filesystem::exists(dir.path("fresh")));
  }
  for (const auto& [input, flag, args] : cases) {
    const std::string before = slurp(input);
    const CliRun r = run(args);
    EXPECT_EQ(r.rc, 2) << args.back() << ": " << r.err;
    EXPECT_NE(r.err.find(": " + flag + ": is an input of this command (read as "), std::string::npos)
        << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(slurp(input), before) << input;
  }
}

TEST(ReplayCli, SummaryAndCyclesFiles) {
  const auto dir = std::filesystem::temp_directory_path() / "capwatch_replay_out";
  std::filesystem::remove_all(dir);
  const CliRun r = run({"replay", "--cell", kRoot + "/data/cells/two_irb120.ini", "--trajectory",
                        kRoot + "/data/trajectories/collide_fast_s5.csv", "--backend", "paper",
                        "--out", dir.string()});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("\"stopped_in_time\":true"), std::string::npos);
  // The paper backend's condition number is infinite for a degenerate pair (the URDF model's link6
  // is a zero-length segment at the flange, a candidate against r2's links): written as 1e999, which
  // JSON readers take as infinity, not as null, which would read as "not computed".
  EXPECT_NE(r.out.find("\"condition_max\":1e999,"), std::string::npos) << r.out;
  std::ifstream cycles(dir / "cycles.csv");
  std::string line;
  std::getline(cycles, line);
  EXPECT_EQ(line, "t,verdict,min_margin,pair,skipped,condition_max,reason,escalated,detail");
  std::size_t rows = 0;
  while (std::getline(cycles, line)) ++rows;
  EXPECT_EQ(rows, 750u);
  EXPECT_TRUE(std::filesystem::exists(dir / "summary.json"));
  std::filesystem::remove_all(dir);
}

TEST(ReplayCli, ARunWhoseGroundTruthEndsBeforeAnyContactIsUnjudged) {
  // collide_s5.csv with r1.q1 = nan from 0.4 s on: the watchdog stops on the bad samples, and the
  // summary says that the ground truth cannot tell (it had said no_contact and a false stop).
  const testing::TempDir dir;
  std::ifstream in(kRoot + "/data/trajectories/collide_s5.csv");
  std::string line, body;
  for (int row = 0; std::getline(in, line); ++row) {
    if (row > 100) line = line.substr(0, line.find(',')) + ",nan" + line.substr(line.find(',', line.find(',') + 1));
    body += line + "\n";
  }
  const std::string traj = dir.file("nan.csv", body);
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const CliRun r = run({"replay", "--cell", cell, "--trajectory", traj, "--backend", "exact"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("\"outcome\":\"unjudged\""), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"unjudged_sample\":\"r1.q1=nan at t=0.40"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"judged_until_t\":0.39"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"stopped_in_time\":null"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"false_stop\":null"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"first_stop_reason\":\"invalid_input\""), std::string::npos) << r.out;
  // The clean file is judged throughout.
  const CliRun c =
      run({"replay", "--cell", cell, "--trajectory", kRoot + "/data/trajectories/collide_s5.csv"});
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_NE(c.out.find("\"judged_until_t\":null,\"unjudged_sample\":null"), std::string::npos)
      << c.out;
}

TEST(ReplayCli, TwoOutputsOfOneCommandNeverShareAPathAndAListedFileIsNotReplacedAlone) {
  // Proves that an output that is another output of the same command, lies in the folder another
  // writes whole, or is a file a results folder's manifest lists, is exit 2 with one line naming
  // both flags, before any work: before, --log and --latency-report on one file left neither valid,
  // `replay --out D --html D/view.json` put the page in place of view.json (the folder then failed
  // its own manifest), `evaluate --out S --html S` blamed "another capwatch", and `evaluate --out
  // ev --html ev/pages` ran every trajectory first.
  testing::TempDir dir;
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  const std::string saved = dir.path("saved");
  ASSERT_EQ(run({"replay", "--cell", cell, "--trajectory", traj, "--out", saved}).rc, 0);
  const std::string view_before = slurp(saved + "/view.json");
  const std::string cycles_before = slurp(saved + "/cycles.csv");
  const std::vector<std::string> evaluate{"evaluate", "--cell", cell, "--trajectories", "1",
                                          "--duration", "0.5", "--backends", "exact",
                                          "--criteria", "paper", "--skip-policies", "previous"};
  const std::string theirs = dir.path("theirs");
  dir.file("theirs/notes.txt", "keep\n");
  const auto with = [&](std::vector<std::string> args, const std::vector<std::string>& more) {
    args.insert(args.end(), more.begin(), more.end());
    return args;
  };
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"watchdog", "--cell", cell, "--listen", "0", "--log", dir.path("same.jsonl"),
        "--latency-report", dir.path("same.jsonl")},
       "--latency-report: is also the output of --log"},
      {{"replay", "--cell", cell, "--trajectory", traj, "--out", saved, "--html",
        saved + "/view.json"},
       "--html: is listed in " + saved + "/manifest.csv"},
      {with(evaluate, {"--out", dir.path("S"), "--html", dir.path("S")}),
       "--html: is also the output of --out"},
      {with(evaluate, {"--out", dir.path("ev"), "--html", dir.path("ev/pages")}),
       "--html: lies in " + dir.path("ev") + ", the folder --out writes whole"},
      {{"view", "--in", saved, "--html", saved + "/cycles.csv"},
       "--html: is listed in " + saved + "/manifest.csv"},
      // Someone else's folder as --html: refused before the first trajectory (one line, no
      // progress), as --out is.
      {with(evaluate, {"--html", theirs}), "--html: exists and is not a capwatch results folder"},
  };
  for (const auto& [args, needle] : cases) {
    const CliRun r = run(args);
    EXPECT_EQ(r.rc, 2) << args.front() << ": " << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_EQ(r.out, "") << r.out;
  }
  EXPECT_EQ(slurp(saved + "/view.json"), view_before);
  EXPECT_EQ(slurp(saved + "/cycles.csv"), cycles_before);
  EXPECT_FALSE(std::filesystem::exists(dir.path("same.jsonl")));
  EXPECT_FALSE(std::filesystem::exists(dir.path("S")));
  EXPECT_FALSE(std::filesystem::exists(dir.path("ev")));
  // A page beside a results folder's files that the manifest does not list is still written.
  EXPECT_EQ(run({"view", "--in", saved, "--html", saved + "/page.html"}).rc, 0);
}

TEST(ReplayCli, EvaluateRefusesAPeriodLongerThanTheResponseTime) {
  // Every cycle of such a run would have stale history (STOP no_history): refused before the run.
  const CliRun r = run({"evaluate", "--cell", kRoot + "/data/cells/two_irb120.ini",
                        "--trajectories", "1", "--duration", "5", "--period", "1"});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("--period: 1 s is longer than the response time 0.5 s (--response-time)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(run({"evaluate", "--cell", kRoot + "/data/cells/two_irb120.ini", "--trajectories",
                 "1", "--duration", "5", "--period", "1", "--response-time", "1"})
                .rc,
            0);
}

TEST(ReplayCli, ASampleWhoseCapsulesLeaveTheDomainEndsTheGroundTruth) {
  // A slide of +-1e9 m (a URDF's limits are not bounded) puts r1's link through r2 at 1e8 m, where
  // the capsule leaves the coordinate domain: the watchdog stops (invalid_input), and the ground
  // truth, which took the sample as clear (no_contact, false_stop: true), now ends before it
  // (unjudged). The same contact with a shorter slide (1e5 m) is judged: unavoidable. `fk` refuses
  // the configuration instead of printing the out-of-domain capsule.
  const testing::TempDir dir;
  const std::string urdf = dir.file(
      "slide.urdf",
      "<robot name=\"slide\"><link name=\"a\"/><link name=\"b\"/><link name=\"c\"/>\n"
      "<joint name=\"j1\" type=\"prismatic\"><parent link=\"a\"/><child link=\"b\"/>"
      "<origin xyz=\"0 0 0\"/><axis xyz=\"0 0 1\"/>"
      "<limit lower=\"-1e9\" upper=\"1e9\" effort=\"0\" velocity=\"1\"/></joint>\n"
      "<joint name=\"j2\" type=\"revolute\"><parent link=\"b\"/><child link=\"c\"/>"
      "<origin xyz=\"0 0 0.3\"/><axis xyz=\"0 1 0\"/>"
      "<limit lower=\"-1\" upper=\"1\" effort=\"0\" velocity=\"1\"/></joint></robot>\n");
  const std::string caps =
      dir.file("slide.capsules.ini", "[links]\nlink1_radius_m = 0.05\nlink2_radius_m = 0.05\n");
  const std::string robot = "model = " + urdf + "\ncapsules = " + caps + "\n";
  const std::string cell = dir.file("cell.ini", "[robot]\nname = r1\n" + robot +
                                                    "base_xyz_m = 0, 0, 0\n[robot]\nname = r2\n" +
                                                    robot + "base_xyz_m = 0, 0, 2\n");
  EXPECT_FALSE(kinematics::Cell::load(cell).capsules_stay_in_domain());
  EXPECT_TRUE(kinematics::Cell::load(kRoot + "/data/cells/two_irb120.ini").capsules_stay_in_domain());
  for (const std::string q : {"1e5", "1e8"}) {
    const std::string traj = dir.file("slide_" + q + ".csv",
                                      "t,r1.q1,r1.q2,r2.q1,r2.q2\n0,0,0,0,0\n0.004,0,0,0,0\n"
                                      "0.008," + q + ",0,0,0\n0.012," + q + ",0,0,0\n");
    const CliRun r = run({"replay", "--cell", cell, "--trajectory", traj, "--backend", "exact"});
    ASSERT_EQ(r.rc, 0) << r.err;
    if (q == "1e5") {
      EXPECT_NE(r.out.find("\"outcome\":\"unavoidable\""), std::string::npos) << r.out;
    } else {
      EXPECT_NE(r.out.find("\"outcome\":\"unjudged\""), std::string::npos) << r.out;
      EXPECT_NE(r.out.find("\"unjudged_sample\":\"r1.link1 outside the capsule domain at t=0.008"),
                std::string::npos)
          << r.out;
      EXPECT_NE(r.out.find("\"false_stop\":null"), std::string::npos) << r.out;
    }
  }
  const CliRun fk = run({"fk", "--robot", urdf, "--capsules", caps, "--q", "1e8,0"});
  EXPECT_EQ(fk.rc, 2) << fk.out;
  EXPECT_NE(fk.err.find("--q: places capsule link1 outside the capsule domain"), std::string::npos)
      << fk.err;
}

// The cell's shipped candidates without the pairs that involve r2: only r1's own pairs are left.
std::string r1_only_candidates(const testing::TempDir& dir) {
  std::ifstream in(kRoot + "/data/cells/two_irb120.candidates.csv");
  std::string line, body;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#' || line.find("r2.") != std::string::npos) continue;
    body += line + "\n";
  }
  return dir.file("r1_only.csv", body);
}

// Exit 2, one line on stderr, and `needle` in it.
void expect_refused(const std::vector<std::string>& args, const std::string& needle) {
  const CliRun r = run(args);
  std::string cmd;
  for (const auto& a : args) cmd += a + " ";
  EXPECT_EQ(r.rc, 2) << cmd << r.err << r.out;
  EXPECT_NE(r.err.find(needle), std::string::npos) << cmd << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << cmd << r.err;
}

TEST(ReplayCli, NoPairsToWatchIsRefusedByReplayEvaluateAndTheService) {
  // Proves a watchdog that would watch nothing never starts: a header-only candidate file, or one
  // holding only one robot's own pairs (under --pairs inter and --pairs all), is bad input naming
  // the file and the scope for replay, evaluate and the watchdog service (which refuses before it
  // listens), instead of a summary with "pairs":0 or GO to every cycle.
  testing::TempDir dir;
  const std::string empty = dir.file("empty.csv", "a,b\n");
  const std::string r1_only = r1_only_candidates(dir);
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  for (const std::string& file : {empty, r1_only}) {
    for (const std::string scope : {"inter", "all"}) {
      // The file name is quoted (and cut at 80 characters, quoted_excerpt).
      const std::string needle = "no pairs to watch: the candidate file '" + file.substr(0, 20);
      const std::string named_scope = "under --pairs " + scope;
      for (const std::vector<std::string>& args :
           {std::vector<std::string>{"replay", "--cell", cell, "--candidates", file, "--pairs",
                                     scope, "--trajectory", traj},
            std::vector<std::string>{"evaluate", "--cell", cell, "--candidates", file, "--pairs",
                                     scope, "--trajectories", "1", "--duration", "0.1"},
            std::vector<std::string>{"watchdog", "--cell", cell, "--candidates", file, "--pairs",
                                     scope, "--backend", "exact", "--listen", "0"}}) {
        expect_refused(args, needle);
        expect_refused(args, named_scope);
        EXPECT_EQ(run(args).out, "") << args[0];  // nothing printed: no summary, no "listening"
      }
    }
  }
}

TEST(ReplayCli, TwoRobotsThatCanMeetButNoPairJoinsAreRefused) {
  // Proves a cell of four robots whose candidate file leaves two robots that can reach each other
  // without a pair between them (r2 and r3 of the ring: their reach bounds meet) is refused by
  // replay, evaluate and the service, naming both robots: before, only a file without any pair
  // of two robots was, and a collision of r2 with r3 would have been answered GO. The shipped file,
  // which joins every robot pair whose reach bounds meet, runs.
  testing::TempDir dir;
  const std::string cell = kRoot + "/data/cells/irb120_ring4.ini";
  const std::string shipped = kRoot + "/data/cells/irb120_ring4.candidates.csv";
  std::ifstream in(shipped);
  std::string text, line;
  std::size_t dropped = 0;
  while (std::getline(in, line)) {
    const bool r2_r3 = (line.rfind("r2.", 0) == 0 && line.find(",r3.") != std::string::npos) ||
                       (line.rfind("r3.", 0) == 0 && line.find(",r2.") != std::string::npos);
    dropped += r2_r3 ? 1 : 0;
    if (!r2_r3) text += line + "\n";
  }
  ASSERT_GT(dropped, 0u) << "the shipped ring4 candidates join r2 and r3";
  const std::string file = dir.file("no_r2_r3.csv", text);
  const std::string traj = dir.path("t.csv");
  ASSERT_EQ(run({"trajectory", "--cell", cell, "--duration", "0.1", "--seed", "3", "--out", traj})
                .rc,
            0);
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"replay", "--cell", cell, "--candidates", file, "--trajectory",
                                 traj},
        std::vector<std::string>{"evaluate", "--cell", cell, "--candidates", file,
                                 "--trajectories", "1", "--duration", "0.1"},
        std::vector<std::string>{"watchdog", "--cell", cell, "--candidates", file, "--backend",
                                 "exact", "--listen", "0"}}) {
    expect_refused(args, "robots 'r2' and 'r3' are not watched against each other: their reach "
                         "bounds meet, but none of the");
    expect_refused(args, "the candidate file '");
    EXPECT_EQ(run(args).out, "") << args[0];
  }
  const CliRun ok = run({"replay", "--cell", cell, "--candidates", shipped, "--trajectory", traj});
  EXPECT_EQ(ok.rc, 0) << ok.err;
  EXPECT_EQ(ok.err, "") << "the shipped file keeps every pair that can touch";
}

TEST(ReplayCli, WithASafetyReserveTheDefaultCandidatesKeepThePairsThatComeWithinIt) {
  // Proves that under --safety S the default candidates are pruned at the reach margin S, so that
  // eq. (3) keeps S for every pair that can come within it: at S = 0.1 m the two-robot cell
  // watches 24 pairs, not the 22 of margin 0 (r1.link2-r2.link3 comes within 0.084 m and was
  // unwatched: GO inside the reserve), and the shipped file, pruned at 0, is noted.
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  const CliRun plain = run({"replay", "--cell", cell, "--trajectory", traj, "--backend", "exact"});
  ASSERT_EQ(plain.rc, 0) << plain.err;
  EXPECT_NE(plain.out.find("\"pairs\":22,"), std::string::npos) << plain.out;
  const CliRun reserve = run({"replay", "--cell", cell, "--trajectory", traj, "--backend", "exact",
                              "--safety", "0.1"});
  ASSERT_EQ(reserve.rc, 0) << reserve.err;
  EXPECT_NE(reserve.out.find("\"pairs\":24,"), std::string::npos) << reserve.out;
  EXPECT_EQ(reserve.err, "");
  const CliRun file = run({"replay", "--cell", cell, "--candidates",
                           kRoot + "/data/cells/two_irb120.candidates.csv", "--trajectory", traj,
                           "--backend", "exact", "--safety", "0.1"});
  ASSERT_EQ(file.rc, 0) << file.err;
  EXPECT_NE(file.err.find(" leaves out 2 pairs of two robots whose reach bounds come within the "
                          "safety reserve S = 0.1 m (the first: r1.link2-r2.link3)"),
            std::string::npos)
      << file.err;
}

TEST(ReplayCli, ACandidateFileThatLeavesOutPairsThatCanTouchIsNoted) {
  // Proves that a candidate file which joins the two robots by one pair that can never touch, and
  // so leaves every pair that can unwatched, is said in a note by replay and evaluate, with the
  // count and the first pair left out: before, it ran without a word, and replay of a colliding
  // trajectory had no stop at all (outcome missed). The run itself is kept, as it measures such a
  // file.
  testing::TempDir dir;
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string file = dir.file("one_pair.csv", "a,b\nr1.link1,r2.link1\n");
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"replay", "--cell", cell, "--candidates", file, "--trajectory",
                                 traj},
        std::vector<std::string>{"evaluate", "--cell", cell, "--candidates", file,
                                 "--trajectories", "1", "--duration", "0.1"}}) {
    const CliRun r = run(args);
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(r.err.rfind("capwatch " + args[0] + ": note: the candidate file '", 0), 0u) << r.err;
    EXPECT_NE(r.err.find(" leaves out 22 pairs of two robots whose reach bounds meet (the "
                         "first: r1.link2-r2.link4): they are not watched"),
              std::string::npos)
        << r.err;
  }
}

TEST(ReplayCli, TheDefaultCellOutsideTheRepositoryIsNamedAsTheDefault) {
  // Proves a command run outside the repository's root without --cell says that the default of
  // --cell is relative to the current folder (it said only "cannot open file" of a path the user
  // never typed); a --cell that is given and missing is still the reader's error.
  testing::TempDir dir;
  const std::filesystem::path before = std::filesystem::current_path();
  std::filesystem::current_path(dir.path());
  const CliRun r = run({"trajectory", "--duration", "1", "--out", dir.path("t.csv")});
  const CliRun given = run({"replay", "--cell", "mine.ini", "--trajectory", "t.csv"});
  std::filesystem::current_path(before);
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_EQ(r.err, "capwatch trajectory: --cell: not given, and its default "
                   "data/cells/two_irb120.ini is not below the current folder (run from the "
                   "repository's root, or give --cell)\n");
  EXPECT_EQ(given.rc, 2) << given.err;
  EXPECT_NE(given.err.find("mine.ini: cannot open file"), std::string::npos) << given.err;
}

TEST(ReplayCli, AFlagTheChoicesLeaveWithoutEffectIsNoted) {
  // Proves a flag that does nothing under the command's other choices is said on stderr, in one
  // note line, and the command still runs (a script may give every backend the same flags): it
  // was accepted without a word. Where it has an effect, nothing is said.
  const std::string traj = kRoot + "/data/trajectories/safe_s6.csv";
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string kappa = "note: --kappa-max has no effect: it is the paper backend's condition "
                            "limit, and no paper backend runs (";
  const std::string speeds = "note: --bound-speeds has no effect: it chooses the bound criterion's";
  const std::vector<std::tuple<std::vector<std::string>, std::string>> noted{
      {{"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,0.1", "--b", "0,1,0,1,1,0,0.1",
        "--kappa-max", "100"},
       "capwatch pair: " + kappa + "exact)\n"},
      {{"replay", "--cell", cell, "--trajectory", traj, "--backend", "exact", "--kappa-max", "100"},
       "capwatch replay: " + kappa + "exact)\n"},
      {{"replay", "--cell", cell, "--trajectory", traj, "--bound-speeds", "limits"}, "capwatch replay: " + speeds},
      {{"evaluate", "--cell", cell, "--trajectories", "1", "--duration", "0.1", "--backends", "exact,fcl",
        "--kappa-max", "100"},
       "capwatch evaluate: " + kappa + "exact,fcl)\n"},
      {{"evaluate", "--cell", cell, "--trajectories", "1", "--duration", "0.1", "--criteria", "paper",
        "--bound-speeds", "limits"},
       "capwatch evaluate: " + speeds},
  };
  for (const auto& [args, expected] : noted) {
    const CliRun r = run(args);
    EXPECT_EQ(r.rc, 0) << args[0] << ": " << r.err;
    EXPECT_EQ(r.err.rfind(expected, 0), 0u) << r.err;
    EXPECT_EQ(r.err.find("note:", r.err.find("note:") + 1), std::string::npos) << r.err;
  }
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"replay", "--cell", cell, "--trajectory", traj, "--backend", "paper",
                                 "--kappa-max", "100"},
        std::vector<std::string>{"replay", "--cell", cell, "--trajectory", traj, "--criterion", "bound",
                                 "--bound-speeds", "limits"},
        std::vector<std::string>{"evaluate", "--cell", cell, "--trajectories", "1", "--duration", "0.1",
                                 "--kappa-max", "100", "--bound-speeds", "limits"}}) {
    const CliRun r = run(args);
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_EQ(r.err.find("note:"), std::string::npos) << r.err;
  }
}

TEST(ReplayCli, TrajectoriesOfFewerThanTwoSamplesAreBadInput) {
  // Proves a header-only or one-row trajectory file is refused by replay (it gave 0 cycles and
  // "stopped_in_time": true), and that the generator refuses a duration that gives one sample.
  testing::TempDir dir;
  std::ifstream in(kRoot + "/data/trajectories/collide_s5.csv");
  std::string header, row;
  std::getline(in, header);
  std::getline(in, row);
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string none = dir.file("none.csv", header + "\n");
  const std::string one = dir.file("one.csv", header + "\n" + row + "\n");
  expect_refused({"replay", "--cell", cell, "--trajectory", none},
                 none + ":1: rows: a trajectory needs at least 2 samples");
  expect_refused({"replay", "--cell", cell, "--trajectory", one},
                 one + ":2: rows: a trajectory needs at least 2 samples");
  expect_refused({"trajectory", "--cell", cell, "--duration", "0.001", "--out", dir.path("t.csv")},
                 "outside the limit trajectory_samples = [2, 10000000]");
  EXPECT_FALSE(std::filesystem::exists(dir.path("t.csv")));
  // Two samples are the least a trajectory can have.
  const CliRun two = run({"trajectory", "--cell", cell, "--duration", "0.004", "--out",
                          dir.path("t.csv")});
  EXPECT_EQ(two.rc, 0) << two.err;
  EXPECT_NE(two.out.find("wrote 2 samples"), std::string::npos) << two.out;
}

TEST(ReplayCli, EveryProbedFlagIsRangeCheckedNamingFlagAndLimit) {
  // Proves each value that used to crash, hang, wrap or be accepted is bad input naming the flag
  // and the limit, before any work: threads -1/100000/0 (terminate), substeps 1e9 (hang), duration
  // 1e5 (6.4 GB), seed -1 (2^64-1), max-cycles -1 (forever), zero trajectories, duplicate and
  // empty backend list entries, a stray plain argument, a number below the smallest double.
  testing::TempDir dir;
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  const std::string traj = kRoot + "/data/trajectories/collide_s5.csv";
  const std::string out = dir.path("t.csv");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"evaluate", "--threads", "-1"}, "--threads: '-1' is outside the limit threads = [1, 256]"},
      {{"evaluate", "--threads", "100000"}, "--threads: '100000' is outside the limit threads"},
      {{"evaluate", "--threads", "0"}, "--threads: '0' is outside the limit threads"},
      {{"evaluate", "--trajectories", "0"},
       "--trajectories: '0' is outside the limit trajectories"},
      {{"evaluate", "--trajectories", "1e3"}, "--trajectories: '1e3' is not an integer"},
      {{"evaluate", "--seed", "-1"}, "--seed: '-1' is outside the limit seed"},
      // Trajectory i uses seed + i: the last one's seed must be in the limit too.
      {{"evaluate", "--seed", "9007199254740991", "--trajectories", "3"},
       "--seed: 9007199254740991 + 2 (the last trajectory's seed) is outside the limit seed"},
      {{"evaluate", "--backends", "exact,exact"}, "--backends: 'exact' given twice"},
      {{"evaluate", "--backends", "exact,"}, "--backends: empty entry"},
      {{"evaluate", "--backends", "nope"}, "--backends: unknown backend 'nope'"},
      {{"evaluate", "--duration", "1e5"}, "--duration: 100000 is outside the limit duration"},
      {{"evaluate", "--response-time", "1e9"}, "--response-time: 1000000000 is outside the limit"},
      {{"replay", "--trajectory", traj, "--substeps", "1e9"},
       "--substeps: '1e9' is not an integer in the limit substeps = [1, 1000]"},
      {{"replay", "--trajectory", traj, "--substeps", "1000000000"},
       "--substeps: '1000000000' is outside the limit substeps = [1, 1000]"},
      {{"replay", "--trajectory", traj, "--safety", "-0.1"},
       "--safety: -0.1 is outside the limit distance = [0, 100] m"},
      {{"replay", "--trajectory", traj, "--kappa-max", "nan"}, "--kappa-max: nan is outside"},
      // Below the smallest double: Boost's conversion made it 0, and replay ran with t_r = 0.
      {{"replay", "--trajectory", traj, "--response-time", "1e-400"},
       "--response-time: '1e-400' is out of the range of a double"},
      {{"evaluate", "--safety", "-1e-999"}, "--safety: '-1e-999' is out of the range of a double"},
      {{"trajectory", "--duration", "1e5", "--out", out}, "--duration: 100000 is outside"},
      {{"trajectory", "--seed", "-1", "--out", out},
       "--seed: '-1' is outside the limit seed = [0, 9007199254740991]"},
      {{"trajectory", "--period", "0", "--out", out}, "--period: 0 is outside the limit period"},
      {{"trajectory", "--speed-scale", "0", "--out", out}, "--speed-scale: 0 is outside"},
      {{"trajectory", "--shared-bias", "2", "--out", out}, "--shared-bias: 2 is outside"},
      {{"trajectory", "--cell", cell, "--duration", "3600", "--period", "0.0004", "--out", out},
       "--out: the output is estimated at"},
      {{"watchdog", "--backend", "exact", "--listen", "0", "--max-cycles", "-1"},
       "--max-cycles: '-1' is outside the limit max_cycles"},
      {{"watchdog", "--backend", "exact", "--listen", "0", "--stale-after", "1e9"},
       "--stale-after: 1000000000 is outside"},
      {{"stream", "--trajectory", traj, "--connect", "1", "--robot", "r1", "--drain", "1e9"},
       "--drain: 1000000000 is outside"},
      // A schedule more than a day long would overflow the client's nanosecond clock (it sent
      // nothing, or everything at once, with exit 0).
      {{"stream", "--trajectory", traj, "--connect", "1", "--robot", "r1", "--start-at", "1e12"},
       "--start-at: 1000000000000 is more than a day from now"},
      {{"stream", "--trajectory", traj, "--connect", "1", "--robot", "r1", "--rate", "1e-300"},
       "--rate: 1e-300 Hz spreads the"},
      {{"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,1", "--b", "0,0,3,1,0,3,1", "stray"},
       "unexpected argument 'stray'"},
      {{"candidates", "--cell", cell, "--samples", "-1"}, "--samples: '-1' is outside"},
      {{"candidates", "--cell", cell, "--seed", "-1"}, "--seed: '-1' is outside"},
      {{"candidates", "--cell", cell, "--margin", "1e6"}, "--margin: 1000000 is outside"},
      {{"candidates", "--cell", cell, "--backend", "nope"}, "--backend: unknown backend 'nope'"},
      {{"accuracy", "--pairs", "0"}, "--pairs: '0' is outside the limit pair_count"},
      {{"accuracy", "--seed", "-1"}, "--seed: '-1' is outside the limit seed"},
      {{"accuracy", "--backends", "exact,exact"}, "--backends: 'exact' given twice"},
      {{"accuracy", "--sets", "random,bogus"}, "--sets: unknown pair set 'bogus' (known: random,"},
  };
  for (const auto& [args, needle] : cases) {
    expect_refused(args, needle);
    // Every flag is checked before any work: nothing on stdout (candidates printed counts first).
    EXPECT_EQ(run(args).out, "") << args[0] << " " << needle;
  }
  EXPECT_FALSE(std::filesystem::exists(out));
}

// Proves replay runs a backend that is not crash-safe in its guarded worker by default and that the
// guard changes no decision: the summary of collide_s5.csv with --guard on equals --guard off, for
// the library backend fcl-gjk (skipped visibly when this build has no FCL).
TEST(ReplayCli, AGuardedBackendDecidesAsTheBackendItself) {
  const CliRun backends = run({"backends"});
  if (backends.out.find("fcl-gjk") == std::string::npos) GTEST_SKIP() << "no fcl-gjk in this build";
  const std::vector<std::string> base = {"replay", "--cell", kRoot + "/data/cells/two_irb120.ini",
                                         "--trajectory",
                                         kRoot + "/data/trajectories/collide_s5.csv",
                                         "--backend", "fcl-gjk", "--guard"};
  std::vector<std::string> on = base, off = base;
  on.push_back("on");
  off.push_back("off");
  const CliRun guarded = run(on), direct = run(off);
  ASSERT_EQ(guarded.rc, 0) << guarded.err;
  ASSERT_EQ(direct.rc, 0) << direct.err;
  EXPECT_NE(guarded.out.find("\"first_stop_t\""), std::string::npos) << guarded.out;
  EXPECT_EQ(guarded.out, direct.out);
  std::vector<std::string> bad = base;
  bad.push_back("sometimes");
  const CliRun refused = run(bad);
  EXPECT_EQ(refused.rc, 2);
  EXPECT_NE(refused.err.find("--guard: must be auto, on or off"), std::string::npos) << refused.err;
}

TEST(ReplayCli, ASpeedScaleAboveOneIsNotedAsMotionsTheJointSpeedRuleRefuses) {
  // Proves evaluate and trajectory say that --speed-scale above 1 makes motions faster than the
  // velocity limits, whose faster samples the joint speed rule calls invalid input (the runs then
  // measure the rule), and say nothing at 1; the runs themselves go ahead.
  const std::string cell = kRoot + "/data/cells/two_irb120.ini";
  testing::TempDir dir;
  for (const char* scale : {"2", "1"}) {
    const CliRun e = run({"evaluate", "--cell", cell, "--trajectories", "2", "--seed", "1",
                          "--duration", "1", "--speed-scale", scale, "--backends", "exact",
                          "--criteria", "bound", "--skip-policies", "previous"});
    EXPECT_EQ(e.rc, 0) << e.err;
    const CliRun t = run({"trajectory", "--cell", cell, "--duration", "1", "--seed", "1",
                          "--speed-scale", scale, "--out", dir.path(std::string("t") + scale)});
    EXPECT_EQ(t.rc, 0) << t.err;
    for (const CliRun* r : {&e, &t}) {
      const bool noted = r->err.find("note: --speed-scale 2 moves the joints faster than their "
                                     "velocity limits") != std::string::npos;
      EXPECT_EQ(noted, std::string(scale) == "2") << r->err;
    }
  }
}

TEST(ReplayCli, HelpStatesTheLimits) {
  // Proves --help shows the named limits of the flags it bounds and the --force override.
  const CliRun r = run({"evaluate", "--help"});
  ASSERT_EQ(r.rc, 0);
  std::string text;  // the help wraps its lines: compare with the blanks collapsed
  for (const char c : r.out) {
    if (std::isspace(static_cast<unsigned char>(c))) {
      if (text.empty() || text.back() != ' ') text += ' ';
    } else {
      text += c;
    }
  }
  EXPECT_NE(text.find("(limit threads = [1, 256])"), std::string::npos) << text;
  EXPECT_NE(text.find("(limit trajectories = [1, 100000])"), std::string::npos) << text;
  EXPECT_NE(text.find("--force"), std::string::npos) << text;
}

}  // namespace
}  // namespace capwatch
