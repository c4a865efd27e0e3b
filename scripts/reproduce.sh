#!/usr/bin/env bash
# The one command that regenerates docs/results/ and docs/figures/: it runs the suites and writes
# every results file with the command that produced it and the revision of the build. How it works
# and how to add a step: docs/results/README.md.
#
#   bash scripts/reproduce.sh                  # every default step (minutes on 2 cores; each step prints its wall time)
#   bash scripts/reproduce.sh --list           # the steps, their group and the files they write
#   bash scripts/reproduce.sh --only paper,evaluate          # just these steps
#   bash scripts/reproduce.sh --with bench,accuracy          # the default steps and these groups
#   bash scripts/reproduce.sh --with all                     # every step (the soak takes 10 min)
#
# Needs a Release build (bash scripts/setup.sh; the bench and conformance steps build their
# targets). Each step prints its wall time on stderr; the total is printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${CAPWATCH_BUILD:-build}
BIN=${CAPWATCH:-$BUILD/cli/capwatch}
OUT=${CAPWATCH_RESULTS:-$BUILD/results}
DOCS=docs/results
FIGURES=docs/figures
PYTHON=${PYTHON:-/usr/bin/python3}

# ---------------------------------------------------------------------------------------------
# The steps. One line per step: name, group, the docs/results files (and figures) it writes.
# Group `default` runs without flags; the others need --with GROUP (or --only NAME).
# scripts/check_doc_numbers.py (ctest Docs.QuotedNumbersMatchTheirSources) reads this list: every docs/results/*.md must be named here.
STEPS=(
  "paper               default   paper_tables.md paper_watchdog.md paper_pair_counts.md paper_timing.md paper_accuracy_by_case.md paper_accuracy_adversarial.md paper_conditioning.md paper_streaks.md"
  "paper_kappa100      default   paper_kappa100_tables.md paper_streaks_kappa100.md"
  "evaluate            default   evaluate_speed03.md evaluate_speed1.md evaluate_speed1_tr002.md evaluate_pairs_all.md evaluate_line2_measured.md evaluate_line2_limits.md"
  "conformance         default   conformance_deviations.md"
  "candidates          default   candidate_pairs.md"
  "trajectories        default   shipped_trajectories.md"
  "unit_accuracy       default   exact_accuracy.md paper_backend_cases.md"
  "bench               bench     distance_latency.md bench.md cycle_latency.md fk_benchmark.md"
  "sensitivity         sensitivity sensitivity.md"
  "viewer              viewer    viewer_size.md"
  "python              python    python.md"
  "accuracy            accuracy  accuracy.md"
  "ablation            ablation  ablation.md"
  "service             service   service_latency.md"
  "soak                soak      soak.md"
  "coverage            coverage  paper_coverage.md"
  "radii               radii     radius_fit.md"
  "prose               none      evaluate_findings.md"
)
# `prose` is not run: those pages argue from the tables above, and every number in them carries a
# `from:` marker that the DocNumbers test resolves against the files the steps write.

# ---------------------------------------------------------------------------------------------
# Helpers shared by every step.

. scripts/lib/revision.sh

# The revision an experiment run recorded (its config.ini header).
run_revision() { sed -n 's/^# git revision: //p' "$1/config.ini" | head -1; }

# emit FILE TITLE COMMAND REVISION < body: writes docs/results/FILE through the one page writer
# (scripts/lib/results_page.py): the head (title, command, revision), the body, and the file's own
# notes (everything from the line "<!-- notes -->" on), kept as they were.
emit() {
  "$PYTHON" scripts/lib/results_page.py "$DOCS/$1" --title "$2" --command "$3" --revision "$4" \
    --regenerated-by "bash scripts/reproduce.sh --only $CURRENT_STEP"
  echo "   wrote $DOCS/$1" >&2
}

# section FILE HEADING: the "### HEADING..." section of an experiment's tables.md (up to the next).
section() {
  awk -v h="### $2" 'index($0, h) == 1 { on = 1; print; next } on && /^### / { exit } on' "$1"
}

run() { echo "== $*" >&2; "$@"; }

# ---------------------------------------------------------------------------------------------
# One function per step: step_NAME.

step_paper() {
  local cmd="$BIN experiment --config data/experiments/paper.ini --threads 2 --out $OUT/paper"
  run $cmd >/dev/null
  local rev run_dir=$OUT/paper
  rev=$(run_revision "$run_dir")
  { cat "$run_dir/tables.md" "$run_dir/timing.md"; } |
    emit paper_tables.md "Paper reproduction: every table of one \`paper.ini\` run" "$cmd" "$rev"
  local wall
  wall=$(sed -n 's/^total_s = //p' "$run_dir/run.txt")
  { printf '| run | threads | wall time (s) |\n|---|---:|---:|\n| paper.ini | 2 | %.1f |\n\n' "$wall"
    cat "$run_dir/timing.md"; } |
    emit paper_timing.md "Paper reproduction (b): timing" "$cmd" "$rev"
  local pair
  for pair in "paper_pair_counts.md|(a) candidate pair count|Candidate pairs after each pruning stage" \
              "paper_accuracy_by_case.md|(c) accuracy by paper case, random configurations|Accuracy against reference by paper case id — configurations" \
              "paper_accuracy_adversarial.md|(c) every backend on the adversarial pair sets|Accuracy against reference, by adversarial pair set" \
              "paper_conditioning.md|(d) Figure 6 and conditioning|Numerical condition" \
              "paper_streaks.md|(d) above-limit streaks at the configured limit|Above-limit streaks" \
              "paper_watchdog.md|(e) watchdog outcomes|Watchdog outcomes"; do
    IFS='|' read -r file title heading <<<"$pair"
    section "$run_dir/tables.md" "$heading" | emit "$file" "Paper reproduction $title" "$cmd" "$rev"
  done
  run "$PYTHON" plots/make_figures.py "$run_dir" --out "$FIGURES" >&2
}

step_paper_kappa100() {
  local cmd="$BIN experiment --config data/experiments/paper.ini --threads 2 --out $OUT/paper_kappa100 --experiment.kappa_max 100 --pairs.count 0 --configurations.count 0 --grid.joints \"\" --metrics.names conditioning"
  run "$BIN" experiment --config data/experiments/paper.ini --threads 2 --out "$OUT/paper_kappa100" \
    --experiment.kappa_max 100 --pairs.count 0 --configurations.count 0 --grid.joints "" \
    --metrics.names conditioning >/dev/null
  local rev run_dir=$OUT/paper_kappa100
  rev=$(run_revision "$run_dir")
  emit paper_kappa100_tables.md "Paper reproduction at a κ∞ limit of 100: every table of the run" \
    "$cmd" "$rev" < "$run_dir/tables.md"
  section "$run_dir/tables.md" "Above-limit streaks" |
    emit paper_streaks_kappa100.md "Paper reproduction (d): above-limit streaks at the limit 100" "$cmd" "$rev"
  local tmp=$OUT/paper_kappa100_figures
  run "$PYTHON" plots/make_figures.py "$run_dir" --out "$tmp" >&2
  cp "$tmp/streaks.png" "$FIGURES/streaks_kappa100.png"
  cp "$tmp/kappa_time.png" "$FIGURES/kappa_time_kappa100.png"
}

# evaluate_table FILE TITLE FLAGS...
# evaluate_table FILE TITLE ARGS...: the default cell's 100 trajectories of 10 s, or EVAL_RUNS's.
evaluate_table() {
  local file=$1 title=$2
  shift 2
  local runs=${EVAL_RUNS:---cell data/cells/two_irb120.ini --trajectories 100 --seed 1 --duration 10}
  local cmd="$BIN evaluate $runs --threads 2 $* --out $OUT/${file%.md}"
  run $cmd >/dev/null 2>&1
  emit "$file" "$title" "$cmd" "$(source_revision)" < "$OUT/${file%.md}/table.md"
}

step_evaluate() {
  evaluate_table evaluate_speed03.md "capwatch evaluate at 0.3 of the speed limits, t_r = 0.5 s" \
    --speed-scale 0.3 --backends paper,exact,reference,fcl,bullet,bullet-gjk,libccd \
    --criteria paper,bound --skip-policies previous,fallback,stop
  evaluate_table evaluate_speed1.md "capwatch evaluate at the full speed limits, t_r = 0.5 s" \
    --speed-scale 1.0 --backends paper,exact --criteria paper,bound --skip-policies previous,stop
  evaluate_table evaluate_speed1_tr002.md \
    "capwatch evaluate at the full speed limits with a fast stop, t_r = 0.02 s" \
    --speed-scale 1.0 --response-time 0.02 --backends paper,exact --criteria paper,bound \
    --skip-policies previous,stop
  evaluate_table evaluate_pairs_all.md \
    "capwatch evaluate watching every candidate pair (--pairs all), 0.3 of the speed limits" \
    --speed-scale 0.3 --pairs all --backends paper,exact --criteria paper,bound \
    --skip-policies previous,stop
  # The bound criterion's two speed sources on the line of two robots at the full speed limits:
  # measured speeds are held over the horizon, and a robot that accelerates outruns them.
  local line2="--cell data/cells/irb120_line2.ini --trajectories 200 --seed 1 --duration 4"
  EVAL_RUNS=$line2 evaluate_table evaluate_line2_measured.md \
    "capwatch evaluate of the bound criterion with measured joint speeds, two robots in a line" \
    --backends exact --criteria bound --skip-policies previous --bound-speeds measured
  EVAL_RUNS=$line2 evaluate_table evaluate_line2_limits.md \
    "capwatch evaluate of the bound criterion with the joint velocity limits, two robots in a line" \
    --backends exact --criteria bound --skip-policies previous --bound-speeds limits
}

step_conformance() {
  local bin=$BUILD/tests/test_conformance
  {
    cat <<'TEXT'
How the suite and its tolerances are defined: [docs/backends.md](../backends.md), "Conformance suite".

A backend that cannot meet a scenario is listed in `kDeviations` with the reason; the test asserts that
the listed effect (wrong distances, the listed statuses and no others, or a process abort) still
occurs, so the table cannot go stale, and prints each line as `[deviation] ...`. Aborts are checked by
a death test on a recorded pair; the set itself is then not run in-process. `failed` counts answers
that the one result check (`check_result`, docs/backends.md) refused.

| backend | scenario | observed | reason |
|---|---|---|---|
TEXT
    "$bin" 2>/dev/null | grep '^\[deviation' | sed -E \
      's/^\[deviation\] +([^ ]+) +([^ ]+) +(.*) \(observed: (.*)\)$/| `\1` | \2 | \4 | \3 |/'
  } | emit conformance_deviations.md "Conformance suite: the deviation table" \
    "$bin | grep '^\[deviation'" "$(source_revision)"
}

step_candidates() {
  local samples cmd
  { echo "What each stage removes and why: [docs/kinematics.md](../kinematics.md#candidate-pairs). One row per"
    echo "stage that each command prints, for each number of samples of the sampled stage (0: no sampling)."
    echo
    echo "| samples | stage | pairs |"
    echo "|---:|---|---:|"
    for samples in 0 10000 100000 1000000; do
      cmd="$BIN candidates --cell data/cells/two_irb120.ini --samples $samples --seed 1"
      echo "== $cmd" >&2
      $cmd | sed -n "s/^\([^:]*\): \([0-9][0-9]*\)\( combinations.*\)\{0,1\}$/| $samples | \1 | \2 |/p"
    done; } |
    emit candidate_pairs.md "Candidate pairs of the default cell" \
      "for N in 0 10000 100000 1000000; do $BIN candidates --cell data/cells/two_irb120.ini --samples \$N --seed 1; done" \
      "$(source_revision)"
}

step_trajectories() {
  local f cmd json
  {
    echo "Default cell; contact times from the ground truth ([docs/watchdog.md](../watchdog.md#ground-truth)); backend \`exact\`, criterion \`paper\`, the defaults otherwise."
    echo
    echo "| file | first contact (s) | first stop (s) | outcome |"
    echo "|---|---:|---:|---|"
    for f in data/trajectories/*.csv; do
      cmd="$BIN replay --cell data/cells/two_irb120.ini --trajectory $f --backend exact"
      echo "== $cmd" >&2
      json=$($cmd)
      "$PYTHON" -c 'import json, sys
s = json.loads(sys.argv[2])
num = lambda v: "none" if v is None else f"{v:.3f}"
print("| `%s` | %s | %s | %s |" % (sys.argv[1], num(s.get("first_contact_t")), num(s.get("first_stop_t")), s["outcome"]))' \
        "$(basename "$f")" "$json"
    done
  } | emit shipped_trajectories.md "The shipped trajectories: contact and first stop" \
    "for F in data/trajectories/*.csv; do $BIN replay --cell data/cells/two_irb120.ini --trajectory \$F --backend exact; done" \
    "$(source_revision)"
}

step_unit_accuracy() {
  local cmd="$BUILD/tests/test_exact"
  { echo "Worst |exact − reference| (m) in the unit tests of \`exact\` (\`tests/backends/exact/test_exact.cpp\`), as the tests print it:"
    echo
    echo '```text'
    "$cmd" 2>&1 | grep 'worst |exact - reference|'
    echo '```'; } | emit exact_accuracy.md "exact backend: worst error against reference in its unit tests" "$cmd" "$(source_revision)"
  cmd="$BUILD/tests/test_paper --gtest_filter=PaperBackend.OneSidedErrorsAgainstReference"
  { echo "What each case can get wrong and why: [docs/backends.md](../backends.md), \"paper\". The test's output:"
    echo
    echo '```text'
    $cmd 2>&1 | grep -E '^(case [0-9]|worst case)'
    echo '```'; } | emit paper_backend_cases.md "Paper backend: errors by case on seeded random pairs" "$cmd" "$(source_revision)"
}

# bench_table FILE TITLE BINARY ARGS...: a Google Benchmark run as a Markdown table.
bench_table() {
  local file=$1 title=$2 bin=$3
  shift 3
  local cmd="$bin $*"
  echo "== $cmd" >&2
  { echo "CPU time per call (Google Benchmark), single thread, on this machine; on a shared machine the"
    echo "numbers carry interference."
    echo
    echo "Median of the repetitions; *counters*: the benchmark's own counters (e.g. cycle percentiles in ns)."
    echo
    echo "| benchmark | time | cpu | unit | counters |"
    echo "|---|---:|---:|---|---|"
    "$bin" "$@" --benchmark_format=csv 2>/dev/null | "$PYTHON" -c 'import csv, sys
standard = {"name", "iterations", "real_time", "cpu_time", "time_unit", "bytes_per_second",
            "items_per_second", "label", "error_occurred", "error_message"}
for r in csv.DictReader(l for l in sys.stdin if not l.startswith(("Run on", "CPU", "Load", "***"))):
    if r.get("name", "").endswith("_median") and r.get("cpu_time"):
        counters = ", ".join("%s %.4g" % (k, float(v)) for k, v in r.items() if k not in standard and v)
        print("| `%s` | %.1f | %.1f | %s | %s |" % (r["name"][:-7], float(r["real_time"]), float(r["cpu_time"]), r["time_unit"], counters))'
  } | emit "$file" "$title" "$cmd" "$(source_revision)"
}

step_bench() {
  local b=$BUILD/experiments/bench
  run bash scripts/distance_latency.sh >&2   # writes distance_latency.md itself
  run bash scripts/bench.sh >&2              # writes bench.md and figures/cycle_scaling.png itself
  bench_table cycle_latency.md "Watchdog cycle latency (Google Benchmark)" "$b/capwatch_bench_cycle" \
    --benchmark_filter='^cycle/[^@]*$' --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
  bench_table fk_benchmark.md "Forward kinematics benchmark" "$b/capwatch_bench_kinematics" \
    --benchmark_repetitions=3 --benchmark_report_aggregates_only=true
}

# The sensitivity suite (data/experiments/sensitivity.ini; under a minute on 2 cores, see the page) and its
# tables and figures (plots/sensitivity.py: sensitivity.md, kappa_time_models.png,
# sensitivity_verdicts.png).
step_sensitivity() {
  run "$BIN" experiment --config data/experiments/sensitivity.ini --threads 2 --force \
    --out "$OUT/sensitivity" >/dev/null
  run "$PYTHON" plots/sensitivity.py "$OUT/sensitivity" --figures "$FIGURES" \
    --markdown "$DOCS/sensitivity.md" >&2
}

# The Python module: batch overhead against C++, import time, the Dask sweep of paper.ini (writes
# python.md itself; a few minutes).
step_python() {
  run cmake --build "$BUILD" --parallel 2 --target capwatch_python capwatch_python_batch_bench >&2
  PYTHONPATH=$BUILD/python run "$PYTHON" python/benchmarks/bench_python.py >&2
}

# The viewer's screenshots and page sizes (writes viewer_size.md and docs/figures/view_*.png).
step_viewer() { run bash scripts/screenshots.sh >&2; }

step_accuracy() {
  local a="$BIN accuracy --pairs 1000000 --adversarial-pairs 100000 --seed 1 --backends paper,exact,reference,fcl,bullet,bullet-gjk,libccd"
  local b="$BIN accuracy --pairs 1000000 --adversarial-pairs 100000 --seed 1 --backends fcl-gjk"
  { run $a; echo; run $b; } |
    emit accuracy.md "Accuracy of every backend against reference" "$a"$'\n'"$b" "$(source_revision)"
}

# Writes docs/results/service_latency.md itself.
step_service() { CAPWATCH=$BIN OUT=$OUT/service_latency run bash scripts/service_latency.sh >&2; }
step_soak() { run bash scripts/soak.sh 10 >&2; }   # writes docs/results/soak.md itself
step_ablation() { run bash scripts/bench_ablation.sh >&2; }   # writes docs/results/ablation.md itself

step_coverage() {
  local cmd="bash scripts/paper_coverage.sh"
  { echo '```text'; run bash scripts/paper_coverage.sh; echo '```'; } |
    emit paper_coverage.md "Paper backend: line and branch coverage" "$cmd" "$(source_revision)"
}

# The enclosing radii against the meshes (writes radius_fit.md itself); IRB120_DIR defaults to
# scripts/radius_fit.sh's own default.
step_radii() { run bash scripts/radius_fit.sh ${IRB120_DIR:+"$IRB120_DIR"} >&2; }

# ---------------------------------------------------------------------------------------------
# Command line.
only="" with=""
while [ $# -gt 0 ]; do
  case $1 in
    --list) printf '%s\n' "${STEPS[@]}"; exit 0 ;;
    --only) only=,$2,; shift 2 ;;
    --with) with=,$2,; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) echo "reproduce: unknown argument \"$1\" (see --help)" >&2; exit 2 ;;
  esac
done
[ -f "$BUILD/CMakeCache.txt" ] || { echo "reproduce: no build in $BUILD (run bash scripts/setup.sh)" >&2; exit 2; }

selected=()
for entry in "${STEPS[@]}"; do
  read -r name group _ <<<"$entry"
  if [ -n "$only" ]; then
    [[ $only == *,$name,* ]] || continue
  elif [ "$group" != default ] && [[ $with != *,$group,* && $with != *,all,* ]]; then
    continue
  fi
  [ "$group" = none ] || selected+=("$name")
done

# Every binary first, before any step writes docs/: a binary records the revision of the tree it
# is built from, and docs/results files changed by a step would mark a later build -dirty.
targets=(capwatch test_conformance test_exact test_paper)
[[ " ${selected[*]} " == *" bench "* ]] && targets+=(capwatch_bench_distance capwatch_bench_cycle capwatch_bench_kinematics)
total_start=$(date +%s.%N)
run cmake --build "$BUILD" --parallel 2 --target "${targets[@]}" >&2
mkdir -p "$OUT" "$FIGURES"

for name in "${selected[@]}"; do
  CURRENT_STEP=$name
  start=$(date +%s.%N)
  echo "reproduce: step $name" >&2
  "step_$name"
  awk -v a="$start" -v b="$(date +%s.%N)" -v n="$name" 'BEGIN { printf "reproduce: step %s took %.1f s\n", n, b - a }' >&2
done
awk -v a="$total_start" -v b="$(date +%s.%N)" 'BEGIN { printf "reproduce: all steps took %.1f s\n", b - a }' >&2
