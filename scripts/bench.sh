#!/usr/bin/env bash
# One benchmark run: distance, cycle, configuration-batch and scaling benchmarks, then the tables
# (docs/results/bench.md, with the command and the revision) and the scaling figure
# (docs/figures/cycle_scaling.png). Every ratio in the tables comes from this one run. Needs a
# Release build of the benchmarks (bash scripts/setup.sh). Under a minute on 2 cores.
#   bash scripts/bench.sh                 # everything
#   BENCH_MIN_TIME=0.05 bash scripts/bench.sh   # a quicker, noisier run
#   BENCH_BACKENDS='exact|paper' bash scripts/bench.sh   # only these backends (default: exact, paper,
#   fcl, bullet; fcl-gjk, unguarded here, aborts in FCL's own EPA assertion on some pairs)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${CAPWATCH_BUILD:-build}
OUT=${CAPWATCH_RESULTS:-$BUILD/results/bench}
MIN_TIME=${BENCH_MIN_TIME:-0.2}
B=${BENCH_BACKENDS:-exact|paper|fcl|bullet}  # a regular expression of backend names
PY=/usr/bin/python3
for b in capwatch_bench_distance capwatch_bench_cycle capwatch_bench_kinematics; do
  [ -x "$BUILD/experiments/bench/$b" ] || {
    echo "bench: $BUILD/experiments/bench/$b missing (cmake --build $BUILD --target $b)" >&2
    exit 2
  }
done
mkdir -p "$OUT"
run() {  # run NAME FILTER
  echo "== $1 --benchmark_filter='$2'" >&2
  "$BUILD/experiments/bench/$1" --benchmark_filter="$2" --benchmark_min_time="$MIN_TIME" \
    --benchmark_format=json --benchmark_out="$OUT/$1.json" --benchmark_out_format=json >/dev/null
}
# Per-call and batch distances on the three pair sets (the guarded round trips are left out).
run capwatch_bench_distance "^distance(_batch)?/($B)[/@]"
run capwatch_bench_cycle "^cycle/($B)[/@]|^config_batch/"
run capwatch_bench_kinematics '.'
. scripts/lib/revision.sh
revision=$(source_revision --short)
"$PY" plots/bench_tables.py "$OUT" --revision "$revision" \
  --command "BENCH_MIN_TIME=$MIN_TIME BENCH_BACKENDS='$B' bash scripts/bench.sh" \
  --markdown docs/results/bench.md --figure docs/figures/cycle_scaling.png
cat docs/results/bench.md
