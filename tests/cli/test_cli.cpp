// The CLI contract of DESIGN §2 for backends, pair and pairs: output fields and order, full
// precision, and exit 2 with one line naming file, row and column for every class of bad input.
#include "capwatch/backends/all.hpp"
#include "capwatch/core/parse.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "capwatch/testing/temp_dir.hpp"
#include "capwatch/core/format.hpp"
#include "capwatch/core/pair_sets.hpp"
#include "capwatch/core/io/pairs_csv.hpp"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace capwatch {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::cli_run;
using testing::TempDir;



int count_lines(const std::string& s) {
  return static_cast<int>(std::count(s.begin(), s.end(), '\n'));
}

// A pairs CSV of `pairs`, every number in full precision.
std::string pairs_csv(const std::vector<CapsulePair>& pairs) {
  std::ostringstream in;
  in << kPairsInputHeader << "\n";
  for (const auto& p : pairs) {
    std::string row;
    for (const Capsule* c : {&p.a, &p.b}) {
      for (int i = 0; i < 3; ++i) row += format_double(c->p0_W[i]) + ",";
      for (int i = 0; i < 3; ++i) row += format_double(c->p1_W[i]) + ",";
      row += format_double(c->radius_m) + ",";
    }
    row.pop_back();
    in << row << "\n";
  }
  return in.str();
}

// The distance column of a `pairs` output.
std::vector<double> read_distances(const std::string& out) {
  std::vector<double> d;
  std::stringstream text(out);
  std::string line;
  std::getline(text, line);  // header
  while (std::getline(text, line)) d.push_back(parse_double(split(line, ',').at(1), {}));
  return d;
}

TEST(Cli, BackendsListsTheBuiltInOnes) {
  const CliRun r = cli_run({"backends"});
  ASSERT_EQ(r.rc, 0) << r.err;
  for (const char* name : {"paper\t", "exact\t", "reference\t"}) {
    EXPECT_NE(r.out.find(name), std::string::npos) << name;
  }
  // One line per backend and the SIMD line.
  EXPECT_EQ(count_lines(r.out), static_cast<int>(make_registry().names().size()) + 1);
}

// Runs the real executable with `env` prepended (the SIMD target is chosen once per process, so
// forcing it needs a process of its own); returns the exit status, stdout and stderr (kept in dir).
CliRun run_binary_with(const TempDir& dir, const std::string& env, const std::string& args) {
  const std::string out = dir.path("out.txt"), err = dir.path("err.txt");
  const std::string cmd = env + " " + std::string(CAPWATCH_CLI) + " " + args + " >" + out + " 2>" + err;
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::string& path) {
    std::ifstream in(path);
    std::stringstream text;
    text << in.rdbuf();
    return text.str();
  };
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

// The "# simd" line of `capwatch backends`: the target in use and the available ones.
std::vector<std::string> simd_line(const std::string& out) {
  const std::size_t at = out.find("# simd\t");
  if (at == std::string::npos) return {};
  std::vector<std::string> fields;
  std::stringstream line(out.substr(at, out.find('\n', at) - at));
  for (std::string f; std::getline(line, f, '\t');) fields.push_back(f);
  return fields;
}

TEST(Cli, BackendsPrintsTheSimdTargetAndCapwatchSimdForcesEachOne) {
  // Proves `capwatch backends` names the SIMD target in use and the available ones, that
  // CAPWATCH_SIMD forces each printed name (and `scalar`, the last), and that `pairs` with exact
  // gives the same distances on every target (its output is the batch kernel's, within 1e-12 m).
  TempDir dir;
  const CliRun best = run_binary_with(dir, "", "backends");
  ASSERT_EQ(best.rc, 0) << best.err;
  const std::vector<std::string> f = simd_line(best.out);
  ASSERT_EQ(f.size(), 3u) << best.out;
  const std::string input = dir.file("in.csv", pairs_csv(pair_set("random", 50, 3)));
  const CliRun reference = cli_run({"pairs", "--backend", "reference", "--input", input});
  ASSERT_EQ(reference.rc, 0) << reference.err;
  const auto truth = read_distances(reference.out);
  if (f[1] == "none") {  // a build without SIMD: only scalar
    EXPECT_EQ(f[2], "none");
    EXPECT_EQ(run_binary_with(dir, "CAPWATCH_SIMD=scalar", "backends").rc, 0);
    return;
  }
  std::vector<std::string> available;
  std::stringstream list(f[2]);
  for (std::string t; std::getline(list, t, ',');) available.push_back(t);
  ASSERT_FALSE(available.empty());
  EXPECT_EQ(f[1], available.front()) << "the best target by default";
  available.push_back("scalar");
  for (const std::string& t : available) {
    SCOPED_TRACE(t);
    const CliRun forced = run_binary_with(dir, "CAPWATCH_SIMD=" + t, "backends");
    ASSERT_EQ(forced.rc, 0) << forced.err;
    const std::vector<std::string> g = simd_line(forced.out);
    ASSERT_EQ(g.size(), 3u);
    EXPECT_EQ(g[1], t == "scalar" ? available[available.size() - 2] : t);
    EXPECT_EQ(g[2], f[2]) << "the available targets do not change";
    const CliRun pairs =
        run_binary_with(dir, "CAPWATCH_SIMD=" + t, "pairs --backend exact --input " + input);
    ASSERT_EQ(pairs.rc, 0) << pairs.err;
    const auto d = read_distances(pairs.out);
    ASSERT_EQ(d.size(), truth.size());
    for (std::size_t i = 0; i < d.size(); ++i) EXPECT_NEAR(d[i], truth[i], 1e-12) << i;
  }
}

TEST(Cli, AnUnknownCapwatchSimdIsOneErrorLineAndExitTwo) {
  // Proves a CAPWATCH_SIMD that names no available target is refused by every command with one
  // line naming the variable and the value, exit 2, nothing on stdout.
  TempDir dir;
  for (const std::string& args :
       {std::string("backends"), std::string("pair --backend paper --a 0,0,0,1,0,0,0 --b 0,1,0,1,1,0,0"),
        std::string("pair --backend exact --a 0,0,0,1,0,0,0 --b 0,1,0,1,1,0,0")}) {
    const CliRun r = run_binary_with(dir, "CAPWATCH_SIMD=avx9000", args);
    EXPECT_EQ(r.rc, 2) << args;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("CAPWATCH_SIMD: 'avx9000' is not a SIMD target"), std::string::npos)
        << r.err;
    EXPECT_EQ(r.out, "") << args;
  }
}

TEST(Cli, PairPrintsTheContractFieldsInOrder) {
  const CliRun r = cli_run({"pair", "--backend", "paper", "--a", "0,0,0,1,0,0,0.1", "--b",
                     "0.5,-0.5,1,0.5,0.5,1,0.2"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out,
            "{\"backend\":\"paper\",\"distance\":0.69999999999999996,\"axis_distance\":1,"
            "\"status\":\"ok\",\"case\":1,\"condition\":1,\"point_a\":[0.5,0,0],"
            "\"point_b\":[0.5,0,1]}\n");
}

TEST(Cli, PairReportsUndefinedAsNull) {
  const CliRun r = cli_run({"pair", "--backend", "paper", "--a", "0,0,0,1,0,0,0", "--b", "0,1,0,1,1,0,0"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("\"status\":\"parallel\""), std::string::npos);
  EXPECT_NE(r.out.find("\"distance\":null"), std::string::npos);
  EXPECT_NE(r.out.find("\"case\":0"), std::string::npos);
}

TEST(Cli, PairsRoundTripIsBitExact) {
  // Every output number parses back to exactly what the backend's distance_batch computed (%.17g):
  // `pairs` answers a file through the batch path.
  TempDir dir;
  const auto pairs = random_pairs(50, 3);
  const std::string input = dir.file("in.csv", pairs_csv(pairs));
  const std::string output = dir.path("out.csv");
  for (const std::string backend : {"paper", "exact"}) {
    const CliRun r = cli_run({"pairs", "--backend", backend, "--input", input, "--output", output,
                       "--kappa-max", "1e6"});
    ASSERT_EQ(r.rc, 0) << r.err;
    std::ifstream f(output);
    std::string line;
    std::getline(f, line);
    EXPECT_EQ(line, kPairsOutputHeader);
    BackendOptions options;
    options.kappa_max = 1e6;
    auto be = make_registry().create(backend, options);
    std::vector<Capsule> capsules;
    std::vector<PairIndex> index;
    for (const auto& p : pairs) {
      index.push_back({static_cast<std::uint32_t>(capsules.size()),
                       static_cast<std::uint32_t>(capsules.size() + 1)});
      capsules.push_back(p.a);
      capsules.push_back(p.b);
    }
    std::vector<DistanceResult> batch(pairs.size());
    be->distance_batch(capsules, index, batch);
    for (std::size_t i = 0; i < pairs.size(); ++i) {
      ASSERT_TRUE(std::getline(f, line));
      EXPECT_EQ(line, format_pair_row(i, batch[i]));
      const auto fields = split(line, ',');
      ASSERT_EQ(fields.size(), 12u);
      const DistanceResult& direct = batch[i];
      if (direct.ok()) {
        // The batch is the per-pair answer up to rounding (exact's kernel may fuse a*b + c).
        EXPECT_NEAR(direct.distance_m, be->distance(pairs[i].a, pairs[i].b).distance_m, 1e-12);
        EXPECT_EQ(parse_double(fields[1], {}), direct.distance_m);
      } else {
        EXPECT_EQ(fields[1], "nan");
      }
    }
    EXPECT_FALSE(std::getline(f, line));
  }
}

TEST(Cli, PairsWritesToStdoutWithoutOutput) {
  const CliRun r = cli_run({"pairs", "--backend", "exact", "--input",
                     std::string(CAPWATCH_SOURCE_DIR) + "/data/pairs/demo.csv"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out.substr(0, r.out.find('\n')), kPairsOutputHeader);
  EXPECT_GT(count_lines(r.out), 5);
}

struct BadInput {
  const char* what;
  const char* row;       // the data row appended after the header ("" for none)
  const char* expect;    // substring the error line must contain
};

void PrintTo(const BadInput& b, std::ostream* os) { *os << b.what; }

class CliBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(CliBadInput, ExitsTwoWithOneLineAndWritesNothing) {
  TempDir dir;
  const BadInput& b = GetParam();
  const std::string good = "0,0,0,1,0,0,0.1,0,1,0,1,1,0,0.1";
  const std::string input =
      dir.file("in.csv", std::string(kPairsInputHeader) + "\n" + good + "\n" + b.row + "\n");
  const std::string output = dir.path("out.csv");
  const CliRun r = cli_run({"pairs", "--backend", "exact", "--input", input, "--output", output});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_NE(r.err.find(input + ":3"), std::string::npos) << r.err;  // file and line
  EXPECT_NE(r.err.find("row 1"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(b.expect), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(output)) << "nothing may be written on error";
}

INSTANTIATE_TEST_SUITE_P(
    Rows, CliBadInput,
    ::testing::Values(BadInput{"few_columns", "0,0,0,1,0,0,0.1", "expected 14 columns, got 7"},
                      BadInput{"many_columns", "0,0,0,1,0,0,0.1,0,1,0,1,1,0,0.1,9",
                               "expected 14 columns, got 15"},
                      BadInput{"not_a_number", "0,0,0,1,0,zero,0.1,0,1,0,1,1,0,0.1",
                               "column az1: 'zero' is not a number"},
                      BadInput{"nan", "0,0,0,1,0,0,0.1,nan,1,0,1,1,0,0.1",
                               "column bx0: 'nan' is not finite"},
                      BadInput{"inf", "0,0,0,1,0,0,0.1,0,1,0,1,-inf,0,0.1",
                               "column by1: '-inf' is not finite"},
                      BadInput{"negative_radius", "0,0,0,1,0,0,-0.1,0,1,0,1,1,0,0.1",
                               "column ar: radius -0.10000000000000001 is negative"},
                      BadInput{"empty_field", "0,0,0,1,0,0,0.1,0,1,0,1,1,,0.1",
                               "column bz1: empty value"},
                      BadInput{"coordinate_outside_domain", "0,0,0,1,0,0,0.1,0,1,0,1e308,1,0,0.1",
                               "column bx1: coordinate 1e+308 is outside [-1000000, 1000000] m"},
                      BadInput{"radius_outside_domain", "0,0,0,1,0,0,0.1,0,1,0,1,1,0,2e6",
                               "column br: radius 2000000 is outside [0, 1000000] m"}),
    [](const auto& p) { return std::string(p.param.what); });

TEST(Cli, BadHeaderUnknownBackendAndMissingFile) {
  TempDir dir;
  const std::string output = dir.path("out.csv");
  const std::string bad_header = dir.file("h.csv", "a,b,c\n");
  CliRun r = cli_run({"pairs", "--backend", "exact", "--input", bad_header, "--output", output});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find(bad_header + ":1: header"), std::string::npos) << r.err;

  r = cli_run({"pairs", "--backend", "nope", "--input", bad_header, "--output", output});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("unknown backend 'nope' (known: paper, exact, reference"), std::string::npos)
      << r.err;

  r = cli_run({"pairs", "--backend", "exact", "--input", dir.path("missing.csv"), "--output", output});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("missing.csv: cannot open file"), std::string::npos) << r.err;
  EXPECT_EQ(count_lines(r.err), 1);
  EXPECT_FALSE(fs::exists(output));
}

TEST(Cli, BadFlags) {
  CliRun r = cli_run({"pair", "--backend", "exact", "--a", "0,0,0,1,0,0", "--b", "0,0,0,1,0,0,1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--a: expected 7 comma-separated values, got 6"), std::string::npos) << r.err;
  r = cli_run({"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,-1", "--b", "0,0,0,1,0,0,1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--a[6]: radius -1 is negative"), std::string::npos) << r.err;
  r = cli_run({"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,1", "--b", "0,0,0,1,0,-1e100,1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--b[5]: coordinate -1e+100 is outside [-1000000, 1000000] m"),
            std::string::npos)
      << r.err;
  r = cli_run({"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,1", "--b", "0,nan,0,1,0,0,1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--b[1]: 'nan' is not finite"), std::string::npos) << r.err;
  r = cli_run({"pair", "--backend", "paper", "--kappa-max", "-3", "--a", "0,0,0,1,0,0,1", "--b",
           "0,0,0,1,0,0,1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("--kappa-max"), std::string::npos) << r.err;
  r = cli_run({"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("'--b' is required"), std::string::npos) << r.err;
  r = cli_run({"pairs", "--bogus"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(count_lines(r.err), 1);
  r = cli_run({"frobnicate"});
  EXPECT_EQ(r.rc, 2);
}

// Proves the Boost.Program_options placeholder loop (the fuzz finding
// tests/fuzz/corpus/cli/po_placeholder_hang.txt) is refused before the library sees it, for the
// commands' parser, the experiment's and merge's; and that a long unknown option is cut in the
// message. Before the fix each of these calls never returned.
TEST(Cli, ArgumentsHoldingOptionPlaceholdersAreRefusedNotLoopedOn) {
  const std::vector<std::vector<std::string>> calls = {
      {"pair", "--backend=paper", "--k%canonical_option%s0.1", "--a", "0,0,0,1,0,0,1"},
      {"experiment", "--config", "x.ini", "--x%value%"},
      {"merge", "--out", "o", "a%option%b"},
  };
  for (const auto& args : calls) {
    const CliRun r = cli_run(args);
    EXPECT_EQ(r.rc, 2) << args[0];
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find("which capwatch does not accept in arguments"), std::string::npos)
        << r.err;
  }
  // A percent sign that is no placeholder is an ordinary character.
  const CliRun ok = cli_run({"pair", "--backend", "exact", "--a", "0,0,0,1,0,0,1", "--b",
                             "0,0,3,1,0,3,1", "--kappa-max", "1e6"});
  EXPECT_EQ(ok.rc, 0) << ok.err;
  const CliRun pct = cli_run({"pair", "--backend", "100%"});
  EXPECT_EQ(pct.rc, 2);
  EXPECT_EQ(pct.err.find("does not accept"), std::string::npos) << pct.err;
  const CliRun long_option = cli_run({"pair", "--" + std::string(5000, 'y')});
  EXPECT_EQ(long_option.rc, 2);
  EXPECT_LT(long_option.err.size(), 400u) << long_option.err;
}

// Proves that a flag is spelt in full in every parser (the commands', the experiment's, merge's):
// Boost took an abbreviation for the one flag it matched (--back for --backend, --experiment.nam
// for --experiment.name, --pairs.c for --pairs.count), and the experiment dropped a stray plain
// argument; each is now exit 2 with one line naming it.
TEST(Cli, AnEmptyFileFlagAndAFolderAsACellsModelAreNamed) {
  // Proves an input flag given as "" is exit 2 naming the flag (before: "cannot open file: No such
  // file or directory", no flag), and a cell's model that is a folder is named at the cell's line
  // and key (before: "/tmp: is a directory, not a file").
  const std::string cell = testing::data_path("cells/two_irb120.ini");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"pairs", "--backend", "exact", "--input", ""}, "capwatch pairs: --input: empty file name"},
      {{"replay", "--cell", cell, "--trajectory", ""}, "capwatch replay: --trajectory: empty file name"},
      {{"candidates", "--cell", ""}, "capwatch candidates: --cell: empty file name"},
      {{"fk", "--robot", "", "--q", "0"}, "capwatch fk: --robot: empty file name"},
      // merge's --out as experiment's (it was exit 1, "cannot make absolute path").
      {{"merge", "a", "b", "--out", ""}, "capwatch merge: --out: empty folder name"},
      // stream's --robot is a robot's name, not a file.
      {{"stream", "--robot", "", "--trajectory", cell, "--connect", "1"},
       "capwatch stream: --robot: empty name"},
  };
  for (const auto& [args, line] : cases) {
    const CliRun r = cli_run(args);
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_EQ(r.err, line + "\n");
  }
  TempDir dir;
  const std::string folder_model = dir.file(
      "d.ini", "[robot]\nname = r1\nmodel = " + dir.path() + "\ncapsules = " +
                   testing::data_path("robots/irb120.capsules.ini") + "\nbase_xyz_m = 0, 0, 0\n");
  const CliRun r = cli_run({"candidates", "--cell", folder_model});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find(folder_model + ":3: [robot] model: '" + dir.path() +
                       "' is a directory, not a file"),
            std::string::npos)
      << r.err;
  // A device as a cell's model, and a device or a folder as an experiment's cell.file: at the
  // line and key too (the reader named only the path: "/dev/zero: is not a regular file").
  const std::string device_model = dir.file(
      "z.ini", "[robot]\nname = r1\nmodel = /dev/zero\ncapsules = " +
                   testing::data_path("robots/irb120.capsules.ini") + "\nbase_xyz_m = 0, 0, 0\n");
  const CliRun z = cli_run({"candidates", "--cell", device_model});
  EXPECT_EQ(z.err.rfind("capwatch candidates: " + device_model +
                            ":3: [robot] model: '/dev/zero' is not a regular file",
                        0),
            0u)
      << z.err;
  for (const std::string& file : {std::string("/dev/zero"), dir.path()}) {
    const std::string cfg = dir.file("e.ini", "[cell]\nfile = " + file + "\n");
    const CliRun e = cli_run({"experiment", "--config", cfg, "--out", dir.path("o")});
    EXPECT_EQ(e.rc, 2);
    EXPECT_EQ(e.err.rfind("capwatch experiment: " + cfg + ":2: cell.file: '" + file + "' is ", 0),
              0u)
        << e.err;
  }
}

TEST(Cli, AbbreviatedFlagsAndStrayArgumentsAreRefused) {
  const std::string config = std::string(CAPWATCH_SOURCE_DIR) + "/data/experiments/quick.ini";
  const std::vector<std::pair<std::vector<std::string>, std::string>> calls = {
      {{"pair", "--back", "exact", "--a", "0,0,0,1,0,0,1", "--b", "0,0,3,1,0,3,1"}, "--back"},
      {{"experiment", "--config", config, "--experiment.nam", "x"}, "--experiment.nam"},
      {{"experiment", "--config", config, "--pairs.c", "5"}, "--pairs.c"},
      {{"experiment", "--config", config, "stray"}, "unexpected argument 'stray'"},
      {{"merge", "--o", "out", "a", "b"}, "--o"},
  };
  for (const auto& [args, needle] : calls) {
    const CliRun r = cli_run(args);
    EXPECT_EQ(r.rc, 2) << args[0] << " " << needle << ": " << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << r.err;
    EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  }
}

TEST(Cli, HelpExplainsEveryCommand) {
  CliRun r = cli_run({"--help"});
  EXPECT_EQ(r.rc, 0);
  for (const auto& c : cli::commands()) {
    EXPECT_NE(r.out.find(c.name), std::string::npos);
    const CliRun h = cli_run({c.name, "--help"});
    EXPECT_EQ(h.rc, 0) << c.name;
    EXPECT_NE(h.out.find("usage: capwatch"), std::string::npos) << c.name;
  }
}

TEST(Cli, TheInstalledBinaryExitsTwoOnBadInput) {
  // main() wiring: the real executable, not only the in-process entry point.
  const std::string cmd = std::string(CAPWATCH_CLI) +
                          " pair --backend nope --a 0,0,0,1,0,0,0 --b 0,0,0,1,0,0,0 2>/dev/null";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 2);
}

TEST(Cli, AFullOrClosedStandardOutputExitsOneWithOneMessage) {
  // Proves write errors are not swallowed: the real executable writing to /dev/full (disk full) or
  // to a closed stdout exits 1 with one line naming standard output, for a command that prints
  // (backends, pairs) and for the top-level --help.
  if (!fs::exists("/dev/full")) GTEST_SKIP() << "no /dev/full";
  TempDir dir;
  const std::string input = dir.file(
      "in.csv", std::string(kPairsInputHeader) + "\n0,0,0,1,0,0,0.1,0,1,0,1,1,0,0.1\n");
  const std::string err = dir.path("err.txt");
  for (const std::string& args :
       {std::string(" backends >/dev/full"),
        " pairs --backend exact --input " + input + " >/dev/full",
        std::string(" --help >/dev/full"), std::string(" backends >&-")}) {
    const std::string cmd = std::string(CAPWATCH_CLI) + args + " 2>" + err;
    const int status = std::system(cmd.c_str());
    ASSERT_TRUE(WIFEXITED(status)) << args;
    EXPECT_EQ(WEXITSTATUS(status), 1) << args;
    std::ifstream in(err);
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(count_lines(text.str()), 1) << args << ": " << text.str();
    EXPECT_NE(text.str().find("standard output: write failed"), std::string::npos)
        << args << ": " << text.str();
  }
}

TEST(Cli, PairsReadsAFileWithAByteOrderMark) {
  // Proves a pair CSV saved with a UTF-8 BOM reads like the same file without it (the header used
  // to fail as "expected 'ax0,...', got 'ax0,...'" with the BOM invisible in the message).
  TempDir dir;
  const std::string body = std::string(kPairsInputHeader) + "\n0,0,0,1,0,0,0.1,0,1,0,1,1,0,0.1\n";
  const CliRun plain = cli_run({"pairs", "--backend", "exact", "--input", dir.file("a.csv", body)});
  const CliRun bom =
      cli_run({"pairs", "--backend", "exact", "--input", dir.file("b.csv", "\xef\xbb\xbf" + body)});
  ASSERT_EQ(bom.rc, 0) << bom.err;
  EXPECT_EQ(bom.out, plain.out);
  const CliRun folder = cli_run({"pairs", "--backend", "exact", "--input", dir.path()});
  EXPECT_EQ(folder.rc, 2);
  EXPECT_NE(folder.err.find("is a directory, not a file"), std::string::npos) << folder.err;
}

}  // namespace
}  // namespace capwatch
