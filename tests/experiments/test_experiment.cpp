// capwatch experiment and merge: config parsing (flags over the file, errors with file:line:key),
// the metrics on hand-worked inputs, determinism, and shards + merge == one run, byte for byte.
#include "capwatch/backends/all.hpp"
#include "capwatch/backends/paper.hpp"
#include "capwatch/core/error.hpp"
#include "capwatch/core/io/csv.hpp"
#include "capwatch/core/io/files.hpp"
#include "capwatch/watchdog/outcome.hpp"
#include "capwatch/testing/cli_run.hpp"
#include "capwatch/testing/temp_dir.hpp"
#include "capwatch/experiments/experiment.hpp"
#include "capwatch/experiments/experiment_config.hpp"
#include "capwatch/experiments/progress.hpp"
#include "capwatch/core/stats.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <utility>

namespace capwatch {
namespace {

namespace fs = std::filesystem;
using testing::CliRun;
using testing::cli_run;
using testing::TempDir;


using testing::slurp;


ParsedExperimentArgs parse(const std::vector<std::string>& args) {
  std::ostringstream help;
  return parse_experiment_args(args, make_registry().names(), help);
}

std::string error_of(const std::vector<std::string>& args) {
  try {
    parse(args);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

// A small experiment of every sweep on the repository's two-IRB 120 cell: seconds, also under ASan.
std::string tiny_config() {
  return std::string("[experiment]\nname = tiny\nseed = 5\nbackends = paper,exact\n") +
         "[cell]\nfile = " CAPWATCH_SOURCE_DIR "/data/cells/two_irb120.ini\n"
         "never_close_samples = 50\n"
         "[pairs]\nsets = random,near_parallel,zero_length\ncount = 7\n"
         "[configurations]\ncount = 5\n"
         "[grid]\njoints = r1.q2\nsteps = 3\n"
         "[trajectories]\ncount = 3\nduration_s = 0.2\nfigure6 = 1\n"
         "[watchdog]\nground_truth_substeps = 1\ncriteria = paper\n"
         "[latency]\npairs = 5\ncycles = 5\nwarmup = 1\n";
}

// Files whose bytes do not depend on the run (timings and run.txt do).
const std::vector<std::string> kDeterministicFiles{
    "config.ini",   "distances.csv", "kappa_trajectory.csv", "streaks.csv",
    "watchdog.csv", "pair_counts.csv", "summary.json",       "tables.md"};

TEST(ExperimentConfig, FlagsOverrideTheFile) {
  // Proves that a flag beats the file's value for the same key, and that keys set nowhere keep their
  // documented defaults.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", "[experiment]\nseed = 4\n[pairs]\ncount = 10\n");
  const auto p = parse({"--config", cfg, "--pairs.count", "3", "--out", dir.path("o")});
  EXPECT_EQ(p.config.pairs_per_set, 3u);
  EXPECT_EQ(p.config.seed, 4u);
  EXPECT_EQ(p.config.kappa_max, 1e6);
  EXPECT_EQ(p.config.out_dir, dir.path("o"));
  EXPECT_NE(p.config.resolved_text.find("count = 3\n"), std::string::npos);
  const auto b = parse({"--config", cfg, "--backend", "exact"});
  EXPECT_EQ(b.config.backends, std::vector<std::string>{"exact"});
  EXPECT_EQ(b.config.out_dir, "results/experiment");
}

TEST(ExperimentConfig, UnknownKeyNamesFileLineAndKey) {
  // Proves the pre-scan reports the line of an unknown key, which Program_options alone cannot.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", "# comment\n[pairs]\ncount = 3\nconut = 4\n");
  EXPECT_EQ(error_of({"--config", cfg}),
            cfg + ":4: pairs.conut: unknown key (capwatch experiment --help lists the keys)");
}

TEST(ExperimentConfig, BadValuesNameFileLineAndKeyOrTheFlag) {
  // Proves a bad value is reported where it came from: the file line, or the flag that overrode it.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", "[experiment]\nkappa_max = -1\n[pairs]\nsets = random,nope\n");
  EXPECT_EQ(error_of({"--config", cfg, "--pairs.sets", "random"}),
            cfg + ":2: experiment.kappa_max: -1 is outside the limit kappa_max = [1, 1e+300]");
  const std::string err = error_of({"--config", cfg, "--experiment.kappa_max", "2"});
  EXPECT_EQ(err.rfind(cfg + ":4: pairs.sets: unknown name 'nope'", 0), 0u) << err;
  EXPECT_EQ(error_of({"--config", cfg, "--experiment.kappa_max", "x"}),
            "--experiment.kappa_max: 'x' is not a number");
  EXPECT_EQ(error_of({"--config", cfg, "--experiment.kappa_max", "2", "--pairs.count", "-3",
                      "--pairs.sets", "random"}),
            "--pairs.count: '-3' is outside the limit sweep_count = [0, 100000000]");
  const std::string good = dir.file("good.ini", "[pairs]\ncount = 3\n");
  EXPECT_EQ(error_of({"--config", good, "--shard", "2/2"}), "--shard: expected 0 <= i < N, got '2/2'");
  // An empty list of the watchdog sweep is named at its own line (it was blamed on the backends).
  const std::string empty = dir.file("e.ini", "[trajectories]\ncount = 1\n[watchdog]\ncriteria =\n");
  EXPECT_EQ(error_of({"--config", empty}),
            empty + ":4: watchdog.criteria: is empty; the watchdog metric needs backends, criteria "
                    "and skip policies");
  // A run without a metric would compute its sweeps and report nothing ("(no rows)").
  const std::string none = dir.file("n.ini", "[metrics]\nnames =\n");
  EXPECT_EQ(error_of({"--config", none}).rfind(none + ":2: metrics.names: no metric named", 0), 0u)
      << error_of({"--config", none});
  // The cell axis names a cell by its file's stem: one file by two paths, or two files of one
  // stem, are refused at the key (they ran twice, or pooled in the tables as one cell).
  const std::string cells = std::string(CAPWATCH_SOURCE_DIR) + "/data/cells/";
  std::filesystem::create_directories(dir.path("alt"));
  std::filesystem::copy_file(cells + "two_irb120.ini", dir.path("alt/two_irb120.ini"));
  const std::string same_path = cells + "two_irb120.ini," + cells + "../cells/two_irb120.ini";
  std::string twice = error_of({"--config", good, "--cell.file", same_path});
  EXPECT_EQ(twice.rfind("--cell.file: '" + cells + "../cells/two_irb120.ini' is listed twice", 0), 0u)
      << twice;
  twice = error_of({"--config", good, "--cell.file",
                    cells + "two_irb120.ini," + dir.path("alt/two_irb120.ini")});
  EXPECT_NE(twice.find("have one name, 'two_irb120', which the rows name a cell by"),
            std::string::npos)
      << twice;
  // An empty --out names no folder (it wrote to results/<name>); a short flag's error names the
  // short flag (--backend was blamed on --experiment.backends); a grid base without a grid would
  // be neither used nor checked.
  EXPECT_EQ(error_of({"--config", good, "--out", ""}), "--out: empty folder name");
  EXPECT_EQ(error_of({"--config", good, "--backend", "nope"}).rfind("--backend: unknown name 'nope'", 0),
            0u);
  EXPECT_EQ(error_of({"--config", good, "--grid.base", "0,0,0,0,0,0,0,0,0,0,0,0"}),
            "--grid.base: has no effect without grid.joints");
  // A file's base with a grid the command line switched off is no error (--grid.joints "" is the
  // documented way to skip the grid).
  const std::string based = dir.file("g.ini", "[grid]\njoints = r1.q2\nbase = 0,0,0,0,0,0,0,0,0,0,0,0\n");
  EXPECT_EQ(error_of({"--config", based, "--grid.joints", ""}), "(no error)");
  // The name is the default output folder under results/: one folder name, nothing that leaves it.
  for (const std::string name : {"../../../tmp/evil", "/tmp/evil", "..", "a b"}) {
    EXPECT_EQ(error_of({"--config", good, "--experiment.name", name}),
              "--experiment.name: '" + name +
                  "' is not a folder name (letters, digits, '_', '-', '.'; at most 128)");
  }
}

TEST(ExperimentConfig, AxesAreCommaListsOfTheirKeys) {
  // The five axes of the trajectory sweep: each key takes a comma list, its first value is the
  // scalar every other sweep uses, and the set counts are the products. A bad, repeated or
  // out-of-limit item is an error at the key's line; keys that are not axes still take one value.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", std::string("[experiment]\nkappa_max = 1e3, 1e2\n") +
      "[cell]\nfile = ../a.ini,b.ini\n[trajectories]\nperiod_s = 0.004,0.1,0.05\n"
      "shared_bias = 0\n[watchdog]\nsafety_m = 0,0.05\n");
  const ExperimentConfig c = parse({"--config", cfg}).config;
  EXPECT_EQ(c.axes.kappa_max, (std::vector<double>{1e3, 1e2}));
  EXPECT_EQ(c.kappa_max, 1e3);
  ASSERT_EQ(c.axes.cell_files.size(), 2u);
  EXPECT_EQ(c.cell_file, c.axes.cell_files[0]);
  EXPECT_EQ(fs::path(c.axes.cell_files[1]).filename(), "b.ini");
  EXPECT_EQ(c.period_s, 0.004);
  EXPECT_EQ(c.axes.trajectory_sets(), 2u * 3u * 1u);
  EXPECT_EQ(c.axes.watchdog_settings(), 2u * 2u);
  EXPECT_EQ(c.safety_m, 0.0);
  const ExperimentConfig one = parse({"--config", dir.file("d.ini", "[experiment]\n")}).config;
  EXPECT_EQ(one.axes.trajectory_sets(), 1u);
  EXPECT_EQ(one.axes.watchdog_settings(), 1u);
  EXPECT_EQ(error_of({"--config", cfg, "--experiment.kappa_max", "1e2,x"}),
            "--experiment.kappa_max: 'x' is not a number");
  EXPECT_EQ(error_of({"--config", cfg, "--watchdog.safety_m", "0,0"}),
            "--watchdog.safety_m: '0' is listed twice");
  EXPECT_NE(error_of({"--config", cfg, "--trajectories.period_s", "0.004,20"}).find("period"),
            std::string::npos);
  EXPECT_NE(error_of({"--config", cfg, "--watchdog.response_time_s", "0.5,1"}).find("not a number"),
            std::string::npos);
}

TEST(ExperimentConfig, TheShippedSensitivitySuiteIsTheIssuesGrid) {
  // data/experiments/sensitivity.ini spans 5 kappa limits x 4 periods x 2 link-6 models x 2 biases
  // x 2 safety distances, for paper and exact under both criteria, and runs only trajectories.
  const ExperimentConfig c =
      parse({"--config", CAPWATCH_SOURCE_DIR "/data/experiments/sensitivity.ini"}).config;
  EXPECT_EQ(c.axes.kappa_max, (std::vector<double>{1e2, 1e3, 1e4, 1e5, 1e6}));
  EXPECT_EQ(c.axes.period_s, (std::vector<double>{0.004, 0.012, 0.05, 0.1}));
  ASSERT_EQ(c.axes.cell_files.size(), 2u);
  EXPECT_EQ(fs::path(c.axes.cell_files[1]).filename(), "two_irb120_tool.ini");
  EXPECT_EQ(c.axes.shared_bias, (std::vector<double>{0, 0.5}));
  EXPECT_EQ(c.axes.safety_m, (std::vector<double>{0, 0.05}));
  EXPECT_EQ(c.watchdog_backends, (std::vector<std::string>{"paper", "exact"}));
  EXPECT_EQ(c.criteria, (std::vector<std::string>{"paper", "bound"}));
  EXPECT_EQ(c.pairs_per_set * c.pair_sets.size() + c.configurations, 0u);
  EXPECT_TRUE(c.grid_joints.empty());
  EXPECT_FALSE(c.metric_latency);
}

TEST(ExperimentConfig, EveryNumberHasANamedLimit) {
  // Proves the numeric keys and run flags are range-checked against the named limits, at the line
  // of the file or the flag: a wrapped -1 seed, unbounded counts and substeps, a trajectory of one
  // sample or of more samples than the limit, and 0 or too many threads.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", "[experiment]\nseed = -1\n");
  EXPECT_EQ(error_of({"--config", cfg}),
            cfg + ":2: experiment.seed: '-1' is outside the limit seed = [0, 9007199254740991]");
  const std::string good = dir.file("good.ini", "[pairs]\ncount = 3\n");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases{
      {{"--trajectories.count", "1000000"},
       "--trajectories.count: '1000000' is outside the limit trajectory_count = [0, 100000]"},
      {{"--watchdog.ground_truth_substeps", "1e9"},
       "--watchdog.ground_truth_substeps: '1e9' is not an integer in the limit substeps"},
      {{"--trajectories.duration_s", "0.001"},
       "--trajectories.duration_s: duration 0.001 s at period 0.004 s gives 1 "
       "samples, outside the limit trajectory_samples = [2, 10000000]"},
      {{"--trajectories.duration_s", "3600", "--trajectories.period_s", "0.0001"},
       "outside the limit trajectory_samples"},
      {{"--trajectories.duration_s", "1e5"}, "--trajectories.duration_s: 100000 is outside"},
      {{"--latency.cycles", "-1"}, "--latency.cycles: '-1' is outside the limit sweep_count"},
      {{"--grid.joints", "r1.q1,r1.q2,r1.q3", "--grid.steps", "1000"},
       "--grid.steps: 1000 steps over 3 joints give 1000000000 grid points, outside the limit "
       "grid_points"},
      {{"--watchdog.response_time_s", "1e6"}, "--watchdog.response_time_s: 1000000 is outside"},
      {{"--threads", "0"}, "--threads: '0' is outside the limit threads = [1, 256]"},
      {{"--threads", "100000"}, "--threads: '100000' is outside the limit threads"},
      {{"--shard", "0/0"}, "--shard: '0' is outside the limit shards"},
      // A period beyond t_r: every watchdog cycle would have stale history.
      {{"--trajectories.count", "2", "--trajectories.period_s", "0.004,1"},
       "--trajectories.period_s: period 1 s is longer than the response time 0.5 s"},
  };
  for (const auto& [flags, needle] : cases) {
    std::vector<std::string> args{"--config", good};
    args.insert(args.end(), flags.begin(), flags.end());
    const std::string err = error_of(args);
    EXPECT_NE(err.find(needle), std::string::npos) << err;
  }
  // The sample count is duration over period: the key given most directly is named (the flag over
  // the file's line), not always the duration.
  const std::string short_run = dir.file("short.ini", "[trajectories]\nduration_s = 1\n");
  EXPECT_EQ(error_of({"--config", short_run, "--trajectories.period_s", "5"}),
            "--trajectories.period_s: duration 1 s at period 5 s gives 1 samples, outside the "
            "limit trajectory_samples = [2, 10000000] (the first sample only primes the watchdog)");
  const std::string long_period = dir.file("period.ini", "[trajectories]\nperiod_s = 5\n");
  EXPECT_NE(error_of({"--config", long_period, "--trajectories.duration_s", "1"})
                .find("--trajectories.duration_s: duration 1 s at period 5 s"),
            std::string::npos);
}

TEST(ExperimentConfig, AValueItsConfigIniWouldReadBackAsAnotherIsRefused) {
  // Proves a flag value that the results folder's config.ini would read back differently (a cell
  // path holding " #", which starts a comment there) is refused before the run, naming the flag:
  // the run could not be repeated from its folder, and its record would name another cell.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  const std::string cell = dir.file("two #x.ini", capwatch::testing::slurp(
                                                      CAPWATCH_SOURCE_DIR "/data/cells/two_irb120.ini"));
  const CliRun r = cli_run({"experiment", "--config", cfg, "--cell.file", cell, "--out",
                            dir.path("o")});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_EQ(r.err.find("capwatch experiment: --cell.file: '" + cell.substr(0, 10)), 0u) << r.err;
  EXPECT_NE(r.err.find("would be read back without its end ' #x.ini' (rename the file)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("o")));
}

TEST(ExperimentConfig, SomeoneElsesFolderIsRefusedBeforeTheRun) {
  // Proves a --out folder without a manifest that holds a file no experiment writes is refused
  // before any work (as by merge and the Dask sweep): it was refused at the commit, after the run.
  // The order is seen against the size estimate, which comes before the sweeps: the folder's error
  // comes first.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  const std::string theirs = dir.path("theirs");
  dir.file("theirs/notes.txt", "mine\n");
  const CliRun r = cli_run({"experiment", "--config", cfg, "--pairs.count", "100000000", "--out",
                            theirs});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find(theirs + ": output.dir: exists and is not a capwatch results folder (it "
                                "holds 'notes.txt'"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(slurp(theirs + "/notes.txt"), "mine\n");
  // The names the folder is judged by are the files a run writes (with latency: every one).
  const CliRun run = cli_run({"experiment", "--config", cfg, "--out", dir.path("mine")});
  ASSERT_EQ(run.rc, 0) << run.err;
  std::vector<std::string> written;
  for (const auto& e : std::filesystem::directory_iterator(dir.path("mine"))) {
    if (e.path().filename() != "manifest.csv") written.push_back(e.path().filename().string());
  }
  std::sort(written.begin(), written.end());
  EXPECT_EQ(written, experiment_file_names());
}

TEST(ExperimentConfig, NoPairsToWatchAndOversizedResultsAreRefusedBeforeTheRun) {
  // Proves an experiment whose cell scope leaves no pair of two robots (or no pair of two robots
  // that can meet) for its watchdog sweep stops before any sweep with the keys named, and that results estimated above output_bytes
  // need --force (the estimate counts the distance rows of the pair sets).
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  const std::string robots = CAPWATCH_SOURCE_DIR "/data/robots/";
  const std::string one_robot = dir.file(
      "one.ini", "[robot]\nname = r1\nmodel = " + robots + "irb120.urdf\ncapsules = " + robots +
                     "irb120.capsules.ini\nbase_xyz_m = 0, 0, 0\nbase_rpy_rad = 0, 0, 0\n");
  const CliRun none = cli_run({"experiment", "--config", cfg, "--cell.file", one_robot,
                               "--cell.scope", "between_robots", "--out", dir.path("o")});
  EXPECT_EQ(none.rc, 2) << none.err;
  EXPECT_NE(none.err.find("--cell.scope: no pairs to watch: cell.candidates = reachable under "
                          "cell.scope = between_robots leaves 0 pairs"),
            std::string::npos)
      << none.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("o") + "/distances.csv"));
  // The sampled stage of a ring of four keeps no pair of two robots across the ring, whose reach
  // bounds meet: their collision would be neither watched nor judged (no_contact), so the
  // experiment is refused, naming the stage and both robots.
  const CliRun ring = cli_run({"experiment", "--config", cfg, "--cell.file",
                               CAPWATCH_SOURCE_DIR "/data/cells/irb120_ring4.ini",
                               "--cell.candidates", "never_close", "--cell.never_close_samples",
                               "300", "--out", dir.path("ring")});
  EXPECT_EQ(ring.rc, 2) << ring.err;
  EXPECT_NE(ring.err.find("cell.scope: cell.candidates = never_close under cell.scope = "
                          "between_robots: robots 'r"),
            std::string::npos)
      << ring.err;
  EXPECT_NE(ring.err.find("are not watched against each other: their reach bounds meet"),
            std::string::npos)
      << ring.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("ring")));
  const CliRun big = cli_run({"experiment", "--config", cfg, "--pairs.count", "100000000",
                              "--out", dir.path("big")});
  EXPECT_EQ(big.rc, 2) << big.err;
  EXPECT_NE(big.err.find("output.dir: the output is estimated at"), std::string::npos) << big.err;
  EXPECT_NE(big.err.find("--force"), std::string::npos) << big.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("big") + "/distances.csv"));
}

TEST(Experiment, PairsThatCanComeWithinTheLargestSafetyReserveButAreNotWatchedAreNoted) {
  // Proves the runner says which pairs its watchdog sweep cannot stop for: the reachable stage
  // prunes at cell.reach_margin_m, so with watchdog.safety_m = 0.1 it leaves out the two pairs of
  // two robots whose reach bounds come within 0.1 m but never meet (a sweep finds r1.link2 and
  // r2.link3 8.4 cm apart). The note names them and the key that watches them; it is silent at
  // S = 0 and 0.05 and at S = 0.1 with cell.reach_margin_m = 0.1, and the results are written either
  // way (the ground truth still judges every pair).
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  const std::string note = "capwatch experiment: note: two_irb120: cell.candidates = reachable "
                           "under cell.scope = between_robots leaves out 2 pairs of two robots "
                           "whose reach bounds come within the safety reserve S = 0.1 m (the "
                           "first: r1.link2-r2.link3)";
  // sensitivity.ini's S axis, 0 and 0.05 m: the reach bounds at 0.05 m keep the same pairs as at 0.
  const CliRun quiet = cli_run({"experiment", "--config", cfg, "--watchdog.safety_m", "0,0.05",
                                "--out", dir.path("s0")});
  EXPECT_EQ(quiet.rc, 0) << quiet.err;
  EXPECT_EQ(quiet.err.find("note:"), std::string::npos) << quiet.err;
  const CliRun noted = cli_run({"experiment", "--config", cfg, "--watchdog.safety_m", "0,0.1",
                                "--out", dir.path("s01")});
  EXPECT_EQ(noted.rc, 0) << noted.err;
  EXPECT_NE(noted.err.find(note), std::string::npos) << noted.err;
  EXPECT_NE(noted.err.find("cell.candidates = reachable with cell.reach_margin_m = 0.1 watches "
                           "them"),
            std::string::npos)
      << noted.err;
  EXPECT_TRUE(fs::exists(dir.path("s01") + "/watchdog.csv"));
  const CliRun kept = cli_run({"experiment", "--config", cfg, "--watchdog.safety_m", "0.1",
                               "--cell.reach_margin_m", "0.1", "--out", dir.path("m01")});
  EXPECT_EQ(kept.rc, 0) << kept.err;
  EXPECT_EQ(kept.err.find("note:"), std::string::npos) << kept.err;
}

TEST(ExperimentConfig, ABackendThatAbortsOnThePairSetsIsRefusedUnlessExcluded) {
  // fcl-gjk aborts the process (FCL's EPA assertion) on some touching and near-parallel pairs, and
  // the experiment calls backends unguarded: on the pair sets it must be excluded, which the error
  // says at the key's line, before the output folder exists. Excluded, or without pair sets, the
  // same config is accepted.
  TempDir dir;
  const std::string cfg = dir.file("g.ini", tiny_config() + "[pairs]\nexclude_backends =\n");
  const CliRun refused = cli_run({"experiment", "--config", cfg, "--experiment.backends",
                                  "exact,fcl-gjk", "--out", dir.path("o")});
  EXPECT_EQ(refused.rc, 2) << refused.err;
  EXPECT_NE(refused.err.find("g.ini:28: pairs.exclude_backends: fcl-gjk aborts the process on "
                             "some of the pair sets"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(std::count(refused.err.begin(), refused.err.end(), '\n'), 1) << refused.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("o")));
  const CliRun excluded = cli_run({"experiment", "--config", cfg, "--experiment.backends",
                                   "exact,fcl-gjk", "--pairs.exclude_backends", "fcl-gjk",
                                   "--trajectories.count", "0", "--out", dir.path("ok")});
  EXPECT_EQ(excluded.rc, 0) << excluded.err;
}

TEST(ExperimentConfig, ATrajectorySweepOfTooManyReplaysIsRefusedEvenWithForce) {
  // Proves the product of the trajectory sweep's axes is held to trajectory_runs when the config
  // is read, --force or not, with one line naming the key and no output folder: 100000
  // trajectories over 101 shared biases and 2000 kappa limits (2e10 replays) allocated a result
  // per trajectory item and ran past 4 GB with --force.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  std::string biases, kappas;
  for (int i = 0; i <= 100; ++i) biases += (i ? "," : "") + std::to_string(i / 100.0);
  for (int i = 1; i <= 2000; ++i) kappas += (i > 1 ? "," : "") + std::to_string(i * 100);
  const CliRun r = cli_run({"experiment", "--config", cfg, "--trajectories.count", "100000",
                            "--trajectories.shared_bias", biases, "--experiment.kappa_max", kappas,
                            "--force", "--out", dir.path("h")});
  EXPECT_EQ(r.rc, 2) << r.err;
  EXPECT_NE(r.err.find("capwatch experiment: --trajectories.count: 100000 trajectories over the "
                       "axes of the trajectory sweep give "),
            std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("replays, outside the limit trajectory_runs = [0, 10000000]\n"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.path("h")));
  // The shipped sensitivity suite, the largest sweep (64000 replays), reads with ten times its
  // trajectories.
  EXPECT_EQ(error_of({"--config", CAPWATCH_SOURCE_DIR "/data/experiments/sensitivity.ini",
                      "--trajectories.count", "1000"}),
            "(no error)");
}

TEST(ExperimentConfig, MissingFileAndUnknownFlagExitTwo) {
  // Proves the CLI turns config errors into exit code 2 with one line on stderr.
  const CliRun missing = cli_run({"experiment", "--config", "/nonexistent/x.ini"});
  EXPECT_EQ(missing.rc, 2);
  EXPECT_EQ(missing.err, "capwatch experiment: /nonexistent/x.ini: cannot open file: No such file "
                         "or directory\n");
  const CliRun flag = cli_run({"experiment", "--config", "x.ini", "--pairs.nope", "1"});
  EXPECT_EQ(flag.rc, 2);
  EXPECT_NE(flag.err.find("pairs.nope"), std::string::npos);
}

TEST(ExperimentConfig, HelpListsEveryKey) {
  // Proves the documented key list is complete: every key of the table appears in --help.
  const CliRun r = cli_run({"experiment", "--help"});
  ASSERT_EQ(r.rc, 0);
  for (const ConfigKey& k : experiment_config_keys()) {
    EXPECT_NE(r.out.find(std::string("  ") + k.name + " = "), std::string::npos) << k.name;
  }
}

TEST(Stats, PercentileIsNearestRank) {
  // Hand-checked: for 1..10, p50 is the 5th value, p90 the 9th, p91 rounds up to the 10th; for
  // 1..1000, p99.9 is the 999th (the floating-point product must not round it up to 1000).
  std::vector<double> v{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(stats::percentile_sorted(v, 50), 5);
  EXPECT_EQ(stats::percentile_sorted(v, 90), 9);
  EXPECT_EQ(stats::percentile_sorted(v, 91), 10);
  EXPECT_EQ(stats::percentile_sorted(v, 100), 10);
  EXPECT_EQ(stats::percentile_sorted(v, 1), 1);
  std::vector<double> w(1000);
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = static_cast<double>(i + 1);
  EXPECT_EQ(stats::percentile_sorted(w, 99.9), 999);
  EXPECT_TRUE(std::isnan(stats::percentile_sorted({}, 50)));
  const stats::Distribution d = stats::describe(v);
  EXPECT_EQ(d.count, 10u);
  EXPECT_EQ(d.max, 10);
}

TEST(Stats, ErrorSplitSeparatesSidesAndCountsOverlapsCalledClear) {
  // Hand-worked: errors -0.2 (under), +0.3 from an overlap to clear (over, overlap -> clear),
  // +1e-13 (within tolerance: agreement), +0.1 on a clear pair (over, not an overlap), NaN
  // (unanswered).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> distance{0.3, 0.2, 0.5 + 1e-13, 1.1, nan};
  const std::vector<double> reference{0.5, -0.1, 0.5, 1.0, 0.0};
  const stats::ErrorSplit s = stats::split_errors(distance, reference, 1e-12);
  EXPECT_EQ(s.pairs, 5u);
  EXPECT_EQ(s.unanswered, 1u);
  EXPECT_EQ(s.compared, 4u);
  EXPECT_EQ(s.under, 1u);
  EXPECT_EQ(s.over, 2u);
  EXPECT_EQ(s.overlap_called_clear, 1u);
  EXPECT_NEAR(s.under_max_m, 0.2, 1e-15);
  EXPECT_NEAR(s.over_max_m, 0.3, 1e-15);
  EXPECT_NEAR(s.abs_max_m, 0.3, 1e-15);
  // Sorted |errors|: 1e-13, 0.1, 0.2, 0.3 -> nearest-rank median is the 2nd.
  EXPECT_NEAR(s.abs_median_m, 0.1, 1e-15);
}

TEST(Stats, RunsAreMaximalAndBinned) {
  // Hand-worked flags: runs at 1 (length 2), 4 (length 1), 6 (length 3, to the end).
  const bool flags[] = {false, true, true, false, true, false, true, true, true};
  const std::vector<stats::Run> r = stats::runs(flags);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], (stats::Run{1, 2}));
  EXPECT_EQ(r[1], (stats::Run{4, 1}));
  EXPECT_EQ(r[2], (stats::Run{6, 3}));
  EXPECT_TRUE(stats::runs(std::span<const bool>{}).empty());
  EXPECT_EQ(stats::streak_bin(1), 0u);
  EXPECT_EQ(stats::streak_bin(2), 1u);
  EXPECT_EQ(stats::streak_bin(4), 2u);
  EXPECT_EQ(stats::streak_bin(5), 3u);
  EXPECT_EQ(stats::streak_bin(100), 5u);
  EXPECT_EQ(stats::streak_bin(1000), 6u);
  EXPECT_THROW(stats::streak_bin(0), std::invalid_argument);
}

TEST(Progress, LineShowsCountRateAndEta) {
  // Hand-checked: 25 of 100 in 5 s is 5/s, 75 left -> 15 s.
  EXPECT_EQ(Progress::line("x", 25, 100, 5.0), "x: 25/100 (25%), 5/s, ETA 0:15");
}

TEST(Experiment, SameSeedGivesIdenticalFilesWhateverTheThreadCount) {
  // Proves determinism: two runs with one and with two threads write the same bytes, and another
  // seed changes the rows (so the comparison could fail).
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("a")}).rc, 0);
  const CliRun b = cli_run({"experiment", "--config", cfg, "--out", dir.path("b"), "--threads", "2"});
  ASSERT_EQ(b.rc, 0) << b.err;
  for (const auto& f : kDeterministicFiles) {
    EXPECT_EQ(slurp(dir.path("a/" + f)), slurp(dir.path("b/" + f))) << f;
  }
  EXPECT_GT(slurp(dir.path("a/distances.csv")).size(), 1000u);
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("c"), "--experiment.seed", "6"}).rc, 0);
  EXPECT_NE(slurp(dir.path("a/distances.csv")), slurp(dir.path("c/distances.csv")));
}

TEST(Experiment, ShardsMergeIntoExactlyTheSingleRun) {
  // Proves the contract of --shard and merge: the merged folder equals one run byte for byte in
  // every file that does not hold timings; each shard alone holds only part of the rows.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("one")}).rc, 0);
  for (const char* s : {"0/3", "1/3", "2/3"}) {
    const std::string out = dir.path(std::string("s") + s[0]);
    const CliRun r = cli_run({"experiment", "--config", cfg, "--out", out, "--shard", s});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  EXPECT_NE(slurp(dir.path("s0/distances.csv")), slurp(dir.path("one/distances.csv")));
  const CliRun m = cli_run({"merge", dir.path("s2"), dir.path("s0"), dir.path("s1"), "--out",
                            dir.path("merged")});
  ASSERT_EQ(m.rc, 0) << m.err;
  for (const auto& f : kDeterministicFiles) {
    EXPECT_EQ(slurp(dir.path("one/" + f)), slurp(dir.path("merged/" + f))) << f;
  }
  // The timings merge too: as many latency rows as the single run has.
  auto lines = [](const std::string& s) { return std::count(s.begin(), s.end(), '\n'); };
  EXPECT_EQ(lines(slurp(dir.path("one/latency.csv"))), lines(slurp(dir.path("merged/latency.csv"))));

  const CliRun missing = cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m2")});
  EXPECT_EQ(missing.rc, 2);
  // The missing shard is named: which run is still to do.
  EXPECT_NE(missing.err.find("have 2 of 3 shards; missing 2/3\n"), std::string::npos) << missing.err;
  const CliRun twice = cli_run({"merge", dir.path("s0"), dir.path("s0"), dir.path("s1"), "--out",
                                dir.path("m3")});
  EXPECT_EQ(twice.rc, 2);
  EXPECT_NE(twice.err.find("given twice"), std::string::npos) << twice.err;
  // Merged onto one of its own shards: refused (the shard was about to be replaced by the merge),
  // and the shard still verifies.
  const std::string s0_rows = slurp(dir.path("s0/distances.csv"));
  const CliRun onto = cli_run({"merge", dir.path("s0"), dir.path("s1"), dir.path("s2"), "--out",
                               dir.path("s0")});
  EXPECT_EQ(onto.rc, 2);
  EXPECT_NE(onto.err.find("--out: holds " + dir.path("s0") + "/"), std::string::npos) << onto.err;
  EXPECT_NE(onto.err.find("an input of this command"), std::string::npos) << onto.err;
  EXPECT_EQ(slurp(dir.path("s0/distances.csv")), s0_rows);
  verify_manifest(dir.path("s0"));
}

TEST(Experiment, MergeRefusesShardsOfOtherCellContentsExtraFilesAndAnOutInsideAShard) {
  // Proves config.ini fingerprints the files a run read its cell from, so that two shards run on
  // cells that differ under one path (another checkout: r2's base 0.1 mm further out) are refused,
  // naming the first line that differs; before, they merged with exit 0 into changed tables. A
  // shard holding a file its manifest does not list, and an --out inside a shard, are refused too.
  TempDir dir;
  const std::string root = CAPWATCH_SOURCE_DIR;
  const std::string cell_text = slurp(root + "/data/cells/two_irb120.ini");
  dir.file("robots/irb120.urdf", slurp(root + "/data/robots/irb120.urdf"));
  dir.file("robots/irb120.capsules.ini", slurp(root + "/data/robots/irb120.capsules.ini"));
  const std::string cell = dir.file("cells/two_irb120.ini", cell_text);
  std::string cfg_text = tiny_config();
  cfg_text.replace(cfg_text.find(root + "/data/cells/two_irb120.ini"),
                   (root + "/data/cells/two_irb120.ini").size(), cell);
  const std::string cfg = dir.file("c.ini", cfg_text);
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("s0"), "--shard", "0/2"}).rc, 0);
  const std::string config0 = slurp(dir.path("s0/config.ini"));
  EXPECT_NE(config0.find("\n# cell two_irb120 read:\n#   two_irb120.ini: " +
                         std::to_string(cell_text.size()) + " bytes, FNV-1a "),
            std::string::npos)
      << config0;
  EXPECT_NE(config0.find("\n#   ../robots/irb120.urdf: "), std::string::npos) << config0;
  EXPECT_NE(config0.find("\n#   ../robots/irb120.capsules.ini: "), std::string::npos) << config0;

  std::string moved = cell_text;
  moved.replace(moved.find("base_xyz_m = 1.0, 0, 0"), 22, "base_xyz_m = 1.0001, 0, 0");
  dir.file("cells/two_irb120.ini", moved);
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("s1"), "--shard", "1/2"}).rc, 0);
  const CliRun m = cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m")});
  EXPECT_EQ(m.rc, 2);
  EXPECT_NE(m.err.find(dir.path("s1") + "/config.ini:"), std::string::npos) << m.err;
  EXPECT_NE(m.err.find("'#   two_irb120.ini: "), std::string::npos) << m.err;
  EXPECT_NE(m.err.find("(another config, build or input file)"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(dir.path("m")));

  dir.file("cells/two_irb120.ini", cell_text);  // the same contents again: the shards merge
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("s1"), "--shard", "1/2"}).rc, 0);
  const CliRun inside = cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("s0/m")});
  EXPECT_EQ(inside.rc, 2);
  EXPECT_NE(inside.err.find("lies inside the shard " + dir.path("s0")), std::string::npos)
      << inside.err;
  dir.file("s1/notes.txt", "mine\n");
  const CliRun extra = cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m")});
  EXPECT_EQ(extra.rc, 2);
  EXPECT_NE(extra.err.find(dir.path("s1/notes.txt") + ": is not listed in the shard's manifest.csv"),
            std::string::npos)
      << extra.err;
  fs::remove(dir.path("s1/notes.txt"));
  const CliRun ok = cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m")});
  EXPECT_EQ(ok.rc, 0) << ok.err;
}

TEST(Experiment, AGridOfAxesRunsEveryCombinationAndShardsMerge) {
  // A tiny sensitivity grid: 2 cells (flange point, tool segment) x 2 periods x 2 kappa limits x 2
  // safety distances, 2 trajectories of 0.2 s. Every (cell, period, kappa, S, backend) combination
  // has one watchdog row per trajectory with both ground-truth outcomes; streaks of degenerate
  // (zero-length link 6) pairs occur only in the flange-point cell; two shards merge into the run.
  TempDir dir;
  const std::string cfg = dir.file("g.ini", std::string("[experiment]\nname = g\nseed = 3\n") +
      "backends = paper,exact\nkappa_max = 1e2,1e6\n[cell]\nfile = " CAPWATCH_SOURCE_DIR
      "/data/cells/two_irb120.ini," CAPWATCH_SOURCE_DIR "/data/cells/two_irb120_tool.ini\n"
      "never_close_samples = 0\n[pairs]\nsets =\ncount = 0\n"
      "[trajectories]\ncount = 2\nduration_s = 0.2\nperiod_s = 0.004,0.05\n"
      "[watchdog]\nbackends = paper,exact\ncriteria = paper\nsafety_m = 0,0.05\n"
      "ground_truth_substeps = 1\n[metrics]\nnames = conditioning,watchdog\n");
  const CliRun one = cli_run({"experiment", "--config", cfg, "--out", dir.path("one")});
  ASSERT_EQ(one.rc, 0) << one.err;
  const CsvTable w = read_csv_table(dir.path("one/watchdog.csv"));
  ASSERT_EQ(w.rows.size(), 2u * 2u * 2u * 2u * 2u * 2u);  // trajectories x cells x periods x kappa x S x backends
  std::map<std::string, int> combos;
  for (std::size_t r = 0; r < w.rows.size(); ++r) {
    const auto& row = w.rows[r];
    ++combos[row[w.column("cell")] + "/" + row[w.column("period_s")] + "/" +
             row[w.column("kappa_max")] + "/" + row[w.column("safety_m")] + "/" +
             row[w.column("backend")]];
    EXPECT_TRUE(outcome_from_string(row[w.column("braking_outcome")]).has_value());
  }
  EXPECT_EQ(combos.size(), 32u);
  for (const auto& [k, n] : combos) EXPECT_EQ(n, 2) << k;
  const CsvTable st = read_csv_table(dir.path("one/streaks.csv"));
  std::map<std::string, int> degenerate;
  for (std::size_t r = 0; r < st.rows.size(); ++r) {
    if (st.rows[r][st.column("pair_kind")] == "degenerate") ++degenerate[st.rows[r][st.column("cell")]];
  }
  EXPECT_GT(degenerate["two_irb120"], 0);
  EXPECT_EQ(degenerate.count("two_irb120_tool"), 0u);
  const CsvTable k = read_csv_table(dir.path("one/kappa_trajectory.csv"));
  std::set<std::string> figure6_cells;
  for (const auto& row : k.rows) figure6_cells.insert(row[k.column("cell")]);
  EXPECT_EQ(figure6_cells, (std::set<std::string>{"two_irb120", "two_irb120_tool"}));
  for (const char* s : {"0/2", "1/2"}) {
    const CliRun r = cli_run({"experiment", "--config", cfg, "--out",
                              dir.path(std::string("s") + s[0]), "--shard", s});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  ASSERT_EQ(cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m")}).rc, 0);
  for (const char* f : {"streaks.csv", "watchdog.csv", "kappa_trajectory.csv"}) {
    EXPECT_EQ(slurp(dir.path(std::string("one/") + f)), slurp(dir.path(std::string("m/") + f))) << f;
  }
}

// Every file of a results folder, name -> bytes: to prove a failed command left it untouched.
std::map<std::string, std::string> snapshot(const std::string& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    files[e.path().filename().string()] = slurp(e.path());
  }
  return files;
}

// Entries of `parent` other than `keep`: temporary folders or lock files left behind.
std::vector<std::string> leftovers(const std::string& parent, const std::string& stem) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(parent)) {
    const std::string n = e.path().filename().string();
    if (n != stem && n.rfind(stem, 0) == 0) out.push_back(n);
  }
  return out;
}

TEST(Experiment, ASecondWriterOfOneOutIsRefusedAndTheFirstStaysIntact) {
  // Proves two experiments into one --out cannot interleave: while a writer holds the folder (the
  // lock of an OutputFolder, as a running experiment holds it), experiment and merge into it exit 2
  // with one line, and the first run's folder is left byte for byte, its manifest intact.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  const std::string out = dir.path("o");
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", out}).rc, 0);
  const auto before = snapshot(out);
  ASSERT_TRUE(before.count("manifest.csv"));
  {
    OutputFolder running(out, "--out");
    const CliRun second = cli_run({"experiment", "--config", cfg, "--out", out,
                                   "--experiment.seed", "9"});
    EXPECT_EQ(second.rc, 2);
    EXPECT_EQ(std::count(second.err.begin(), second.err.end(), '\n'), 1) << second.err;
    EXPECT_NE(second.err.find("another capwatch is writing this folder"), std::string::npos)
        << second.err;
    const CliRun merge = cli_run({"merge", out, "--out", out});
    EXPECT_EQ(merge.rc, 2) << merge.err;
  }
  EXPECT_EQ(snapshot(out), before);
  verify_manifest(out);
  EXPECT_TRUE(leftovers(dir.path(), "o").empty());
  // And once free, a second run replaces the folder as a whole.
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", out, "--experiment.seed", "9"}).rc, 0);
  EXPECT_NE(slurp(out + "/distances.csv"), before.at("distances.csv"));
}

TEST(Experiment, OutIntoAFolderOfOtherFilesIsRefused) {
  // Proves a results folder replaces only an earlier results folder: a folder of other files is
  // refused with exit 2 and keeps its files.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  const std::string mine = dir.file("mine/notes.txt", "keep\n");
  const CliRun r = cli_run({"experiment", "--config", cfg, "--out", dir.path("mine")});
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("is not a capwatch results folder"), std::string::npos) << r.err;
  EXPECT_EQ(slurp(mine), "keep\n");
}

std::vector<std::vector<std::string>> csv_rows(const std::string& path);  // below

// Rewrites dir/manifest.csv for the files it lists as they are now: a shard edited on purpose,
// whose manifest no longer tells.
void rewrite_manifest(const std::string& dir) {
  std::ifstream in(dir + "/manifest.csv");
  std::string line, out;
  std::getline(in, line);
  out = line + "\n";
  while (std::getline(in, line)) {
    const std::string name = line.substr(0, line.find(','));
    const std::string bytes = slurp(dir + "/" + name);
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(fnv1a64(bytes)));
    out += name + "," + std::to_string(bytes.size()) + "," +
           std::to_string(std::count(bytes.begin(), bytes.end(), '\n')) + "," + hex + "\n";
  }
  std::ofstream(dir + "/manifest.csv", std::ios::binary | std::ios::trunc) << out;
}

TEST(Experiment, MergeChecksEveryRowOfAShardWhoseManifestWasRewritten) {
  // Proves that merge does not take a shard's rows on its manifest's word: values the runner
  // never writes (an unknown status, a clear flag of 7, an unlisted backend, an outcome, flag or
  // lead time its own times contradict, shard 5 of 2, a row one column wider in a file merged by id
  // alone) are
  // exit 2 naming the shard's own file, line and column,
  // even when the manifest was rewritten to match; before, an unknown status counted as a paper
  // skip and a row of an unlisted backend was silently left out of the tables.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  for (const char* s : {"0/2", "1/2"}) {
    ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path(std::string("s") + s[0]),
                       "--shard", s}).rc, 0);
  }
  // `file` of shard 1 with the first `from` after its header replaced by `to`.
  struct Edit {
    std::string file, from, to, expect;
  };
  const std::vector<Edit> edits{
      {"distances.csv", ",ok,", ",bogus,", "distances.csv:2: paper:status: unknown status 'bogus'"},
      {"distances.csv", ",ok,1,", ",ok,7,", ":clear: unexpected value '7' (expected one of: 0, 1)"},
      {"watchdog.csv", ",paper,paper,", ",nope,paper,", "watchdog.csv:2: backend: unexpected value 'nope'"},
      {"run.txt", "shard = 1/2", "shard = 5/2", "run.txt:1: shard: expected 'shard = i/N', i < N"},
      // A row one column wider, in each file that is merged by row id alone.
      {"kappa_trajectory.csv", ",", ",,", "kappa_trajectory.csv:2: expected "},
      {"streaks.csv", ",", ",,", "streaks.csv:2: expected "},
      {"latency.csv", ",", ",,", "latency.csv:2: expected "},
  };
  // The merge of the other shard with "bad": a copy of shard `from` that `alter` changed, its
  // manifest rewritten to match (it agrees: only the rows can tell).
  const auto merge_altered = [&](const std::string& from, const std::function<void()>& alter) {
    fs::remove_all(dir.path("bad"));
    fs::copy(dir.path(from), dir.path("bad"));
    alter();
    rewrite_manifest(dir.path("bad"));
    verify_manifest(dir.path("bad"));
    return cli_run({"merge", dir.path(from == "s1" ? "s0" : "s1"), dir.path("bad"), "--out",
                    dir.path("m")});
  };
  const auto write_table = [](const std::string& path, const std::vector<std::vector<std::string>>& table) {
    std::string text;
    for (const auto& row : table) {
      for (std::size_t k = 0; k < row.size(); ++k) text += (k ? "," : "") + row[k];
      text += "\n";
    }
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  };
  // merge_altered with the rows of `file` (header first) as `edit` leaves them.
  using Table = std::vector<std::vector<std::string>>;
  const auto merge_edited = [&](const std::string& from, const std::string& file,
                                const std::function<void(Table&)>& edit) {
    return merge_altered(from, [&] {
      Table table = csv_rows(dir.path("bad/" + file));
      edit(table);
      write_table(dir.path("bad/" + file), table);
    });
  };
  for (const Edit& e : edits) {
    const CliRun r = merge_altered("s1", [&] {
      std::string text = slurp(dir.path("bad/" + e.file));
      const std::size_t at = text.find(e.from, e.file == "run.txt" ? 0 : text.find('\n'));
      ASSERT_NE(at, std::string::npos) << e.from;
      text.replace(at, e.from.size(), e.to);
      std::ofstream(dir.path("bad/" + e.file), std::ios::binary | std::ios::trunc) << text;
    });
    EXPECT_EQ(r.rc, 2) << e.to << ": " << r.err;
    EXPECT_NE(r.err.find(dir.path("bad") + "/"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(e.expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.path("m")));
  }
  // Rows whose outcomes, flags or lead time are not what the one classification makes of their own
  // times (t_r = 0.5 s): before, only an outcome beside a contact time that it contradicts in kind
  // (no_contact with a contact) was caught, and a "late" beside times that say in time changed the
  // tables; an unknown outcome was named at the temporary merged file, not the shard's.
  struct RowEdit {
    std::map<std::string, std::string> set;
    std::string expect;
  };
  const std::vector<RowEdit> row_edits{
      {{{"outcome", "in_time"}, {"first_contact_t_s", "nan"}, {"first_stop_t_s", "nan"}},
       "watchdog.csv:2: outcome: 'in_time' disagrees with the row's first_stop_t_s 'nan' and "
       "first_contact_t_s 'nan' (t_r = 0.5 s): they give no_contact"},
      {{{"first_stop_t_s", "0.1"}, {"first_contact_t_s", "5"}, {"lead_time_s", "4.9"},
        {"outcome", "late"}},
       "watchdog.csv:2: outcome: 'late' disagrees with the row's first_stop_t_s '0.1' and "
       "first_contact_t_s '5' (t_r = 0.5 s): they give in_time"},
      {{{"first_stop_t_s", "4.8"}, {"first_contact_t_s", "5"}, {"outcome", "in_time"}},
       "outcome: 'in_time' disagrees with the row's first_stop_t_s '4.8' and first_contact_t_s "
       "'5' (t_r = 0.5 s): they give late"},
      {{{"first_stop_t_s", "nan"}, {"first_contact_t_s", "0.3"}, {"outcome", "missed"}},
       "they give unavoidable"},
      {{{"first_stop_t_s", "0.1"}, {"first_contact_t_s", "5"}, {"outcome", "in_time"},
        {"stopped_in_time", "1"}, {"false_stop", "1"}, {"lead_time_s", "4"}},
       "lead_time_s: '4' disagrees"},
      {{{"first_stop_t_s", "0.1"}, {"first_contact_t_s", "5"}, {"outcome", "in_time"},
        {"stopped_in_time", "0"}},
       "stopped_in_time: '0' disagrees"},
      {{{"first_stop_t_s", "-1"}}, "first_stop_t_s: '-1' is not a time of the run"},
      {{{"outcome", "bogus"}}, "watchdog.csv:2: outcome: unknown outcome 'bogus'"},
      {{{"braking_outcome", "bogus"}}, "watchdog.csv:2: braking_outcome: unknown outcome 'bogus'"},
      {{{"braking_outcome", "late"}}, "braking_outcome: 'late' disagrees"},
      {{{"first_stop_t_s", "nan"}, {"first_contact_t_s", "nan"}, {"outcome", "no_contact"},
        {"stopped_in_time", "1"}, {"false_stop", "0"}, {"lead_time_s", "nan"},
        {"braking_outcome", "no_contact"}, {"braking_contact_t_s", "1"}},
       "braking_contact_t_s: '1' disagrees with the row's first_stop_t_s 'nan' (no stop"},
      {{{"first_stop_t_s", "0.1"}, {"first_contact_t_s", "nan"}, {"outcome", "no_contact"},
        {"stopped_in_time", "1"}, {"false_stop", "0"}, {"lead_time_s", "nan"}},
       "false_stop: '0' disagrees with the row's first_stop_t_s '0.1' and first_contact_t_s 'nan', "
       "false-stop window 1 s (t_r = 0.5 s): they give 1"},
  };
  // Shard 1's `file` with its first row's columns set as given.
  const auto merge_with_first_row = [&](const std::string& file,
                                        const std::map<std::string, std::string>& set) {
    return merge_edited("s1", file, [&](Table& table) {
      EXPECT_GE(table.size(), 2u) << file;
      for (const auto& [name, value] : set) {
        const auto column = static_cast<std::size_t>(
            std::find(table[0].begin(), table[0].end(), name) - table[0].begin());
        EXPECT_LT(column, table[0].size()) << name;
        if (column < table[0].size() && table.size() > 1) table[1][column] = value;
      }
    });
  };
  for (const RowEdit& e : row_edits) {
    const CliRun r = merge_with_first_row("watchdog.csv", e.set);
    EXPECT_EQ(r.rc, 2) << e.expect << ": " << r.err;
    EXPECT_NE(r.err.find(dir.path("bad") + "/watchdog.csv:2: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(e.expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.path("m")));
  }
  // Any file's row, a column set to a value the runner never writes there: an id or label of
  // another shard's item or of no item, a number outside its domain, or text; before, each of these
  // merged with exit 0 and changed the tables (a pair dropped out of "answered", "stop cycles
  // 543%", a new "pairs: far" row), and a bad number was named at the temporary merged file.
  struct CellEdit {
    std::string file;
    std::string column, value, expect;
  };
  const std::vector<CellEdit> cell_edits{
      {"distances.csv", "sweep", "bogus", "distances.csv:2: sweep: unexpected value 'bogus'"},
      {"distances.csv", "group", "far", "distances.csv:2: group: unexpected value 'far' (expected one of: random)"},
      {"distances.csv", "row", "0", "distances.csv:2: row: '0' is not a row of shard 1/2"},
      {"distances.csv", "case", "42", "distances.csv:2: case: '42' is not a paper case id (0 to 9)"},
      {"distances.csv", "kappa_si", "-5", "distances.csv:2: kappa_si: '-5' is not a condition number"},
      {"distances.csv", "exact:distance_m", "nan",
       "distances.csv:2: exact:distance_m: 'nan' is not a distance of the capsule domain, with status ok"},
      {"distances.csv", "exact:distance_m", "inf", "distances.csv:2: exact:distance_m: 'inf' is not a distance"},
      {"distances.csv", "exact:distance_m", "abc", "distances.csv:2: exact:distance_m: 'abc' is not a number"},
      {"watchdog.csv", "trajectory", "99", "watchdog.csv:2: trajectory: '99' is not the trajectory of row"},
      {"watchdog.csv", "kappa_max", "5", "watchdog.csv:2: kappa_max: unexpected value '5'"},
      {"watchdog.csv", "cell", "other", "watchdog.csv:2: cell: unexpected value 'other'"},
      {"watchdog.csv", "stop_cycles", "5000", "watchdog.csv:2: stop_cycles: '5000' is more than the row's cycles"},
      {"watchdog.csv", "longest_skip_streak", "99999", "watchdog.csv:2: longest_skip_streak: '99999' is more than the row's cycles"},
      {"kappa_trajectory.csv", "t_s", "-1", "kappa_trajectory.csv:2: t_s: '-1' is not a time of the trajectory"},
      {"latency.csv", "ns", "-99999999", "latency.csv:2: ns: '-99999999' is not a count"},
  };
  for (const CellEdit& e : cell_edits) {
    const CliRun r = merge_with_first_row(e.file, {{e.column, e.value}});
    EXPECT_EQ(r.rc, 2) << e.expect << ": " << r.err;
    EXPECT_NE(r.err.find(dir.path("bad") + "/" + e.expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(dir.path("m")));
  }
  // A streak in the wrong unit, in whichever shard has streaks.
  const std::string with_streaks = csv_rows(dir.path("s1/streaks.csv")).size() > 1 ? "s1" : "s0";
  ASSERT_GT(csv_rows(dir.path(with_streaks + "/streaks.csv")).size(), 1u);
  {
    const CliRun r =
        merge_edited(with_streaks, "streaks.csv", [](Table& table) { table[1][3] = "km"; });  // unit
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("streaks.csv:2: unit: unexpected value 'km'"), std::string::npos) << r.err;
  }
  // A row deleted, and a pair-set row added under an id no item has: the totals tell.
  {
    const CliRun r = merge_edited("s1", "watchdog.csv", [](Table& table) { table.pop_back(); });
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("merge: the shards' watchdog.csv rows: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(" rows, the config gives "), std::string::npos) << r.err;
  }
  {
    const CliRun r = merge_edited("s1", "distances.csv", [](Table& table) {
      auto added = table[1];
      added[0] = "21";  // 3 sets x 7 pairs: ids 0 to 20
      table.insert(table.begin() + 2, added);
    });
    EXPECT_EQ(r.rc, 2) << r.err;
    EXPECT_NE(r.err.find("distances.csv:3: row: '21' is not a row of the pair sets (21 rows)"),
              std::string::npos)
        << r.err;
  }
  // A configuration row's pair index or pair name that is not its id's, every configuration
  // short of one pair, and the last grid point gone: each merged before (only contiguity and
  // "as many rows as the first item" were checked).
  {
    const auto table = csv_rows(dir.path("s1/distances.csv"));
    const auto col = [&](const std::string& name) {
      return static_cast<std::size_t>(std::find(table[0].begin(), table[0].end(), name) -
                                      table[0].begin());
    };
    std::size_t config_row = 0, grid_row = 0;
    for (std::size_t r = 1; r < table.size(); ++r) {
      if (config_row == 0 && table[r][col("sweep")] == "configurations") config_row = r;
      if (table[r][col("sweep")] == "grid") grid_row = r;
    }
    ASSERT_GT(config_row, 0u);
    ASSERT_GT(grid_row, 0u);
    const auto edited = [&](const std::function<void(Table&)>& edit) {
      return merge_edited("s1", "distances.csv", edit);
    };
    const std::string line = std::to_string(config_row + 1);
    CliRun r = edited([&](auto& t) { t[config_row][col("group")] = "bogus-pair"; });
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.err.find("distances.csv:" + line + ": group: unexpected value 'bogus-pair'"),
              std::string::npos)
        << r.err;
    r = edited([&](auto& t) { t[config_row][col("pair")] = "999"; });
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.err.find("distances.csv:" + line + ": pair: '999' is not a pair of the sweeps"),
              std::string::npos)
        << r.err;
    // The last pair row of every configuration item of the shard, ids and all: the totals tell.
    r = edited([&](auto& t) {
      std::vector<std::vector<std::string>> kept{t[0]};
      for (std::size_t k = 1; k < t.size(); ++k) {
        const bool last_pair = t[k][col("sweep")] == "configurations" &&
                               (k + 1 == t.size() || t[k + 1][col("item")] != t[k][col("item")]);
        if (!last_pair) kept.push_back(t[k]);
      }
      t = kept;
    });
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.err.find("merge: the shards' distances.csv rows: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(" rows of the configurations sweep, the config gives 5 x "), std::string::npos)
        << r.err;
    r = edited([&](auto& t) {
      const std::string last_item = t[grid_row][col("item")];
      std::vector<std::vector<std::string>> kept;
      for (const auto& row : t) {
        if (row[col("sweep")] != "grid" || row[col("item")] != last_item) kept.push_back(row);
      }
      t = kept;
    });
    EXPECT_EQ(r.rc, 2);
    EXPECT_NE(r.err.find(" rows of the grid sweep, the config gives 3 x "), std::string::npos) << r.err;
  }
  // The shards as written merge.
  EXPECT_EQ(cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m")}).rc, 0);
}

TEST(Experiment, ShardsThatARunWroteMergeAtEveryDurationAndWithoutCellPairs) {
  // Proves the row checks refuse nothing a run writes: a last sample stamped a hair past the
  // duration (0.7 s at 0.1 s is 0.7000000000000001), and a cell of one robot under between_robots,
  // which has no pair (its configurations have no rows); both were refused as edited shards.
  TempDir dir;
  std::string text = tiny_config();
  const std::string cfg = dir.file("c.ini", text);
  for (const char* s : {"0/2", "1/2"}) {
    const CliRun r = cli_run({"experiment", "--config", cfg, "--out", dir.path(std::string("s") + s[0]),
                              "--shard", s, "--trajectories.duration_s", "0.7",
                              "--trajectories.period_s", "0.1", "--watchdog.ground_truth_substeps", "1",
                              "--metrics.names", "conditioning,watchdog"});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  const CliRun m = cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", dir.path("m")});
  EXPECT_EQ(m.rc, 0) << m.err;
  EXPECT_NE(slurp(dir.path("m/kappa_trajectory.csv")).find(",0.70000000000000007,"), std::string::npos);

  const std::string root = CAPWATCH_SOURCE_DIR;
  std::string one = slurp(root + "/data/cells/two_irb120.ini");
  one = one.substr(0, one.find("[robot]", one.find("[robot]") + 1));  // r1 alone
  const std::string cell = dir.file("cells/one.ini", one);
  dir.file("robots/irb120.urdf", slurp(root + "/data/robots/irb120.urdf"));
  dir.file("robots/irb120.capsules.ini", slurp(root + "/data/robots/irb120.capsules.ini"));
  const std::string solo = dir.file(
      "solo.ini", "[experiment]\nname = solo\nbackends = exact\n[cell]\nfile = " + cell +
                      "\nnever_close_samples = 0\n[pairs]\nsets =\ncount = 0\n[configurations]\n"
                      "count = 3\n[metrics]\nnames = accuracy,conditioning\n");
  for (const char* s : {"0/2", "1/2"}) {
    const CliRun r = cli_run({"experiment", "--config", solo, "--out",
                              dir.path(std::string("o") + s[0]), "--shard", s});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  const CliRun m2 = cli_run({"merge", dir.path("o0"), dir.path("o1"), "--out", dir.path("m2")});
  EXPECT_EQ(m2.rc, 0) << m2.err;
}

TEST(Experiment, MergeOfADamagedShardFailsAndLeavesTheOutputUntouched) {
  // Proves merge checks every shard against its manifest: a deleted row, a truncated file and an
  // altered byte (same size and rows, another checksum) each exit 2 naming the file, and the
  // existing merged folder stays byte for byte, with no temporary folder left.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  for (const char* s : {"0/2", "1/2"}) {
    const CliRun r = cli_run({"experiment", "--config", cfg, "--out",
                              dir.path(std::string("s") + s[0]), "--shard", s});
    ASSERT_EQ(r.rc, 0) << r.err;
  }
  const std::string merged = dir.path("m");
  ASSERT_EQ(cli_run({"merge", dir.path("s0"), dir.path("s1"), "--out", merged}).rc, 0);
  const auto before = snapshot(merged);
  const std::string distances = slurp(dir.path("s1/distances.csv"));
  const std::size_t second_row = distances.find('\n', distances.find('\n') + 1) + 1;
  const std::size_t third_row = distances.find('\n', second_row) + 1;
  std::string altered = distances;
  altered[second_row] = altered[second_row] == '9' ? '8' : '9';  // the row id of one row
  struct Damage {
    const char* what;
    std::string file, content, expect;
  };
  const std::vector<Damage> damages{
      {"deleted row", "distances.csv",
       distances.substr(0, second_row) + distances.substr(third_row), "(rows deleted or added)"},
      {"truncated", "watchdog.csv", slurp(dir.path("s1/watchdog.csv")).substr(0, 40),
       "manifest.csv says"},
      {"bad checksum", "distances.csv", altered, "checksum differs from manifest.csv"}};
  for (const Damage& d : damages) {
    fs::remove_all(dir.path("bad"));
    fs::copy(dir.path("s1"), dir.path("bad"));
    std::ofstream(dir.path("bad/" + d.file), std::ios::binary | std::ios::trunc) << d.content;
    const CliRun r = cli_run({"merge", dir.path("s0"), dir.path("bad"), "--out", merged});
    EXPECT_EQ(r.rc, 2) << d.what;
    EXPECT_NE(r.err.find("bad/" + d.file), std::string::npos) << d.what << ": " << r.err;
    EXPECT_NE(r.err.find(d.expect), std::string::npos) << d.what << ": " << r.err;
    EXPECT_EQ(snapshot(merged), before) << d.what;
    EXPECT_TRUE(leftovers(dir.path(), "m").empty()) << d.what;
  }
}

TEST(Experiment, ReportsCarryProvenanceAndThePairCounts) {
  // Proves every output records the config, seed, revision and compiler, and that the pair-count
  // table puts the paper's (n-1)! beside the 66 pairs of 12 components.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("o")}).rc, 0);
  const std::string summary = slurp(dir.path("o/summary.json"));
  for (const char* key : {"\"seed\":5", "\"git_revision\":", "\"compiler\":", "\"compiler_flags\":",
                          "\"config\":"}) {
    EXPECT_NE(summary.find(key), std::string::npos) << key;
  }
  const std::string tables = slurp(dir.path("o/tables.md"));
  EXPECT_NE(tables.find("| paper_claim | 39916800 |"), std::string::npos);
  EXPECT_NE(tables.find("| all | 66 |"), std::string::npos);
  EXPECT_NE(slurp(dir.path("o/config.ini")).find("# git revision: "), std::string::npos);
  EXPECT_NE(slurp(dir.path("o/timing.md")).find("| paper |"), std::string::npos);
  // The library versions are of every backend the run used: a watchdog-only backend too.
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("w"), "--watchdog.backends",
                     "paper,reference"}).rc, 0);
  const std::string config = slurp(dir.path("w/config.ini"));
  const std::string versions = config.substr(config.find("# backends:"));
  EXPECT_NE(versions.find(" reference ("), std::string::npos) << versions.substr(0, 200);
  EXPECT_NE(versions.find(" exact ("), std::string::npos) << versions.substr(0, 200);
}

// The lines of a CSV file split at commas (the experiment's files quote nothing).
std::vector<std::vector<std::string>> csv_rows(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::istringstream in(slurp(path));
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::istringstream fields(line);
    for (std::string cell; std::getline(fields, cell, ',');) cells.push_back(cell);
    rows.push_back(std::move(cells));
  }
  return rows;
}

TEST(Experiment, StreaksOfDegeneratePairsAreCountedApartFromMovingPairs) {
  // Proves that streaks.csv marks exactly the pairs with the zero-length link 6 of the flange-point
  // cell as degenerate (each one streak of the whole trajectory), every other pair as moving, and
  // that the streaks table's all row is the sum of its moving and degenerate rows.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config() + "[experiment]\nkappa_max = 100\n");
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("o")}).rc, 0);
  const auto rows = csv_rows(dir.path("o/streaks.csv"));
  ASSERT_FALSE(rows.empty());
  ASSERT_EQ(rows[0].back(), "pair_kind");
  std::map<std::string, std::size_t> streaks;  // "si:moving" -> count
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const auto& row = rows[r];  // row,trajectory,pair,unit,start,length,cycles,...,pair_kind
    ASSERT_EQ(row.size(), rows[0].size());
    const bool link6 = row[2].find("link6") != std::string::npos;
    EXPECT_EQ(row.back(), link6 ? "degenerate" : "moving") << row[2];
    if (link6) {
      EXPECT_EQ(row[5], row[6]) << row[2];
    }
    ++streaks[row[3] + ":" + row.back()];
  }
  EXPECT_GT(streaks["si:degenerate"], 0u);
  const std::string tables = slurp(dir.path("o/tables.md"));
  for (const auto& [unit, label] : {std::pair{"si", "m (SI)"}, std::pair{"mm", "mm"}}) {
    const std::size_t moving = streaks[std::string(unit) + ":moving"];
    const std::size_t degenerate = streaks[std::string(unit) + ":degenerate"];
    for (const auto& [kind, n] : {std::pair{"moving", moving}, std::pair{"degenerate", degenerate},
                                  std::pair{"all", moving + degenerate}}) {
      const std::string cells = std::string("| ") + label + " | " + kind + " | " + std::to_string(n) + " |";
      EXPECT_NE(tables.find(cells), std::string::npos) << cells;
    }
  }
}

TEST(Experiment, DistancesCarryTheParametersThatDecideThePaperCase) {
  // Proves that distances.csv's mu_n, mu_m give back its case through the paper backend's own
  // paper_case_id (the case-region figure reads them), and are nan exactly for singular pairs.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config());
  ASSERT_EQ(cli_run({"experiment", "--config", cfg, "--out", dir.path("o")}).rc, 0);
  const auto rows = csv_rows(dir.path("o/distances.csv"));
  ASSERT_GT(rows.size(), 1u);
  ASSERT_EQ(rows[0][5], "case");
  ASSERT_EQ(rows[0][6], "mu_n");
  ASSERT_EQ(rows[0][7], "mu_m");
  std::size_t decided = 0;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    const int case_id = std::stoi(rows[r][5]);
    const double mu_n = std::stod(rows[r][6]), mu_m = std::stod(rows[r][7]);
    if (case_id == 0) {
      EXPECT_TRUE(std::isnan(mu_n) && std::isnan(mu_m)) << "row " << r;
      continue;
    }
    EXPECT_EQ(paper_case_id(mu_n, mu_m), case_id) << "row " << r;
    ++decided;
  }
  EXPECT_GT(decided, 0u);
}

TEST(Experiment, UnknownGridJointNamesTheConfigLine) {
  // Proves errors found only once the cell is loaded still point at the config line.
  TempDir dir;
  const std::string cfg = dir.file("c.ini", tiny_config() + "[output]\ndir = " + dir.path("o") + "\n");
  const CliRun r = cli_run({"experiment", "--config", cfg, "--grid.joints", "r3.q1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(r.err, "capwatch experiment: --grid.joints: 'r3.q1' is not a joint of the cell "
                   "(<robot>.q<k>)\n");
  // A cell file that is not there, and a grid base outside a joint's limits, at their lines (the
  // first was "nope.ini: cannot open file", the second named the config without a line).
  const std::string missing = dir.file("m.ini", "[cell]\nfile = nope.ini\n");
  const CliRun m = cli_run({"experiment", "--config", missing, "--out", dir.path("o2")});
  EXPECT_EQ(m.rc, 2);
  EXPECT_EQ(m.err.rfind("capwatch experiment: " + missing + ":2: cell.file: no such file '", 0), 0u)
      << m.err;
  const std::string base = dir.file(
      "b.ini", "[cell]\nfile = " CAPWATCH_SOURCE_DIR "/data/cells/two_irb120.ini\n[grid]\n"
               "joints = r1.q2\nbase = 0,0,0,0,0,0,0,0,0,0,0,99\n");
  const CliRun b = cli_run({"experiment", "--config", base, "--out", dir.path("o3")});
  EXPECT_EQ(b.rc, 2);
  EXPECT_EQ(b.err.rfind("capwatch experiment: " + base + ":5: grid.base[11] (r2.joint_6): 99 is "
                        "outside the joint limits", 0),
            0u)
      << b.err;
  // The same value given as a flag is named at the flag (it was blamed on the config file).
  const CliRun bf = cli_run({"experiment", "--config", base, "--out", dir.path("o4"), "--grid.base",
                             "0,0,0,0,0,0,0,0,0,0,0,99"});
  EXPECT_EQ(bf.err.rfind("capwatch experiment: --grid.base: grid.base[11] (r2.joint_6): 99 is "
                         "outside the joint limits", 0),
            0u)
      << bf.err;
  // An --out that is a symbolic link to a folder: replacing it would replace the link.
  fs::create_directories(dir.path("real"));
  fs::create_directory_symlink(dir.path("real"), dir.path("link"));
  const CliRun l = cli_run({"experiment", "--config", cfg, "--out", dir.path("link")});
  EXPECT_EQ(l.rc, 2);
  EXPECT_NE(l.err.find("is a symbolic link: give the folder itself"), std::string::npos) << l.err;
}

// The value of "key" in a one-line JSON object of flat fields, as text ("" when missing).
std::string json_field(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\":";
  const std::size_t at = json.find(tag);
  if (at == std::string::npos) return "";
  const std::size_t from = at + tag.size();
  if (json[from] == '"') return json.substr(from + 1, json.find('"', from + 1) - from - 1);
  return json.substr(from, json.find_first_of(",}", from) - from);
}

// A number of watchdog.csv ("nan" for none) against the replay's JSON (null for none): equal bits,
// or both none.
bool same_number(const std::string& csv, const std::string& json) {
  const double a = std::strtod(csv.c_str(), nullptr);
  if (json == "null") return std::isnan(a);
  const double b = std::strtod(json.c_str(), nullptr);
  return a == b || (std::isnan(a) && std::isnan(b));
}

// Two trajectory sets (shared bias 0.5 and 0.9) of three 2-second trajectories, watched by the
// paper solver with the paper criterion and the previous policy: seconds.
std::string export_config(const std::string& extra = "") {
  return std::string("[experiment]\nname = export\nseed = 11\nbackends = paper\nkappa_max = 1e6\n") +
         "[cell]\nfile = " CAPWATCH_SOURCE_DIR "/data/cells/two_irb120.ini\n"
         "never_close_samples = 0\n[pairs]\nsets =\ncount = 0\n"
         "[trajectories]\ncount = 3\nduration_s = 2\nshared_bias = 0.5,0.9\n" + extra +
         "[watchdog]\nbackends = paper\ncriteria = paper\nskip_policies = previous\n"
         "response_time_s = 0.5\nground_truth_substeps = 2\n[metrics]\nnames = watchdog\n";
}

TEST(Experiment, AnExportedTrajectoryReplaysToItsWatchdogRow) {
  // Proves `trajectory --experiment CFG --index I` writes exactly the trajectory the experiment
  // replays: replaying the file with the experiment's watchdog settings (capwatch replay, the
  // cell's default candidates = the reachable stage, --pairs inter = between_robots) gives the
  // summary of its watchdog.csv row, field for field, for every trajectory of the first set and,
  // with the axis key overridden (--trajectories.shared_bias 0.9), of the second set.
  TempDir dir;
  const std::string cfg = dir.file("e.ini", export_config());
  const CliRun run = cli_run({"experiment", "--config", cfg, "--out", dir.path("out")});
  ASSERT_EQ(run.rc, 0) << run.err;
  const CsvTable w = read_csv_table(dir.path("out/watchdog.csv"));
  ASSERT_EQ(w.rows.size(), 6u);
  int stops = 0, contacts = 0, checked = 0;
  for (const char* bias : {"0.5", "0.9"}) {
    for (std::size_t index = 0; index < 3; ++index) {
      const std::string csv = dir.path("t_" + std::string(bias) + "_" + std::to_string(index) + ".csv");
      std::vector<std::string> args{"trajectory", "--experiment", cfg,
                                    "--index",    std::to_string(index), "--out", csv};
      if (std::string(bias) == "0.9") {
        args.insert(args.end(), {"--trajectories.shared_bias", bias});
      }
      const CliRun t = cli_run(args);
      ASSERT_EQ(t.rc, 0) << t.err;
      EXPECT_NE(t.out.find("shared bias " + std::string(bias)), std::string::npos) << t.out;
      const CliRun r = cli_run({"replay", "--cell", CAPWATCH_SOURCE_DIR "/data/cells/two_irb120.ini",
                                "--trajectory", csv, "--backend", "paper", "--criterion", "paper",
                                "--skip-policy", "previous", "--response-time", "0.5",
                                "--kappa-max", "1e6", "--safety", "0", "--substeps", "2"});
      ASSERT_EQ(r.rc, 0) << r.err;
      const std::vector<std::string>* row = nullptr;
      for (const auto& candidate : w.rows) {
        if (candidate[w.column("trajectory")] == std::to_string(index) &&
            std::strtod(candidate[w.column("shared_bias")].c_str(), nullptr) ==
                std::strtod(bias, nullptr)) {
          row = &candidate;
        }
      }
      ASSERT_NE(row, nullptr) << bias << " " << index;
      auto col = [&](const char* name) { return (*row)[w.column(name)]; };
      const std::string& j = r.out;
      EXPECT_EQ(col("cycles"), json_field(j, "cycles"));
      EXPECT_TRUE(same_number(col("first_contact_t_s"), json_field(j, "first_contact_t"))) << j;
      EXPECT_TRUE(same_number(col("first_stop_t_s"), json_field(j, "first_stop_t"))) << j;
      EXPECT_TRUE(same_number(col("lead_time_s"), json_field(j, "lead_time"))) << j;
      EXPECT_EQ(col("outcome"), json_field(j, "outcome"));
      EXPECT_EQ(col("stopped_in_time") == "1", json_field(j, "stopped_in_time") == "true");
      EXPECT_EQ(col("false_stop") == "1", json_field(j, "false_stop") == "true");
      const std::string reason = json_field(j, "first_stop_reason");
      const std::string pair = json_field(j, "first_stop_pair");
      EXPECT_EQ(col("first_stop_reason"), reason.empty() ? "-" : reason);
      EXPECT_EQ(col("first_stop_pair"), pair.empty() ? "-" : pair);
      for (const char* n : {"stop_cycles", "skipped_pair_cycles", "escalated_pair_cycles",
                            "longest_skip_streak"}) {
        EXPECT_EQ(col(n), json_field(j, n)) << n;
      }
      stops += col("first_stop_t_s") != "nan";
      contacts += col("first_contact_t_s") != "nan";
      ++checked;
    }
  }
  EXPECT_EQ(checked, 6);
  // The comparison covers trajectories that stop and that reach a contact, not only quiet ones.
  EXPECT_GT(stops, 0);
  EXPECT_GT(contacts, 0);
}

TEST(Experiment, TrajectoryExportRefusesBadInputWithOneLine) {
  // Proves the bad inputs of `trajectory --experiment` exit 2 with one line naming the problem and
  // write nothing: an index past trajectories.count, a config without trajectories, a generator
  // flag beside --experiment, --index or a config key without --experiment, no --index, a bad key.
  TempDir dir;
  const std::string cfg = dir.file("e.ini", export_config());
  const std::string none = dir.file("n.ini", "[experiment]\nname = none\n[pairs]\ncount = 0\n");
  const std::string out = dir.path("t.csv");
  struct Case {
    std::vector<std::string> args;
    std::string error;
  };
  const std::vector<Case> cases{
      {{"--experiment", cfg, "--index", "3"},
       "capwatch trajectory: --index: 3 is not a trajectory of the experiment 'export': "
       "trajectories.count = 3 (indices 0 to 2)\n"},
      {{"--experiment", cfg, "--index", "-1"}, "--index"},
      {{"--experiment", none, "--index", "0"},
       "capwatch trajectory: trajectories.count: the experiment 'none' has no trajectories "
       "(trajectories.count = 0)\n"},
      {{"--experiment", cfg, "--index", "0", "--seed", "5"},
       "capwatch trajectory: --seed: not with --experiment: the experiment's config decides the "
       "trajectory (override one of its keys with --section.key)\n"},
      {{"--experiment", cfg, "--index", "0", "--unchecked"}, "--unchecked: not with --experiment"},
      {{"--experiment", cfg}, "capwatch trajectory: --index: required with --experiment\n"},
      {{"--index", "0"}, "capwatch trajectory: --index: needs --experiment\n"},
      {{"--trajectories.count", "5"},
       "capwatch trajectory: --trajectories.count: a key of an experiment config: needs "
       "--experiment\n"},
      {{"--experiment", cfg, "--index", "0", "--trajectories.shared_bias", "2"},
       "trajectories.shared_bias"},
      {{"--experiment", dir.path("missing.ini"), "--index", "0"}, "missing.ini"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args{"trajectory", "--out", out};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CliRun r = cli_run(args);
    EXPECT_EQ(r.rc, 2) << c.error;
    if (c.error.back() == '\n') {
      EXPECT_EQ(r.err, c.error);
    } else {
      EXPECT_NE(r.err.find(c.error), std::string::npos) << r.err;
    }
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.error;
  }
}

}  // namespace
}  // namespace capwatch
