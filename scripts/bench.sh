#!/usr/bin/env bash
# One benchmark run: distance, cycle, configuration-batch and scaling benchmarks, then the tables
# (docs/results/bench.md, with the command and the revision) and the scaling figure
# (docs/figures/cycle_scaling.png), and the wall time of one `capwatch evaluate` job. Every ratio
# in the tables comes from this one run. Needs a Release build of the benchmarks and the CLI (bash
# scripts/setup.sh). About a minute on 2 cores.
#   bash scripts/bench.sh                 # everything
#   BENCH_MIN_TIME=0.05 bash scripts/bench.sh   # a quicker, noisier run
#   BENCH_BACKENDS='exact|paper' bash scripts/bench.sh   # only these backends (default: exact, paper,
#   fcl, bullet; fcl-gjk, unguarded here, aborts in FCL's own EPA assertion on some pairs)
#   EVAL_RUNS=3 bash scripts/bench.sh     # fewer timed runs of the evaluate job (default 5)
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
[ -x "$BUILD/cli/capwatch" ] || { echo "bench: $BUILD/cli/capwatch missing (bash scripts/setup.sh)" >&2; exit 2; }
mkdir -p "$OUT"
run() {  # run NAME FILTER
  echo "== $1 --benchmark_filter='$2'" >&2
  "$BUILD/experiments/bench/$1" --benchmark_filter="$2" --benchmark_min_time="$MIN_TIME" \
    --benchmark_format=json --benchmark_out="$OUT/$1.json" --benchmark_out_format=json >/dev/null
}
# Per-call and batch distances on the three pair sets, and the exact kernel alone (the guarded
# round trips are left out).
run capwatch_bench_distance "^distance(_batch)?/($B)[/@]|^segment_kernel/"
run capwatch_bench_cycle "^cycle/($B)[/@]|^config_batch/|^clock/"
run capwatch_bench_kinematics '.'
# The whole offline job of the two-robot cell: generation, ground truth and replay of 100 seeded
# trajectories on 2 threads, the wall time of each of EVAL_RUNS runs after one warm-up (start-up
# and output included), and the SHA-256 of the table it wrote, so that a faster run is seen to give
# the same table.
EVAL_RUNS=${EVAL_RUNS:-5}
eval_args=(evaluate --cell data/cells/two_irb120.ini --trajectories 100 --seed 1 --duration 10
  --speed-scale 0.3 --backends exact --criteria paper --skip-policies previous --threads 2)
eval_command="capwatch ${eval_args[*]}"  # as the page shows it, without the output folder
echo "== $eval_command (warm-up + $EVAL_RUNS runs)" >&2
eval_args+=(--out "$OUT/evaluate")
evaluate() {  # one run; its output goes to a log, shown when the run fails
  "$BUILD/cli/capwatch" "${eval_args[@]}" >"$OUT/evaluate.log" 2>&1 || {
    cat "$OUT/evaluate.log" >&2
    echo "bench: the evaluate job failed (log above)" >&2
    exit 1
  }
}
evaluate
walls=()
for _ in $(seq "$EVAL_RUNS"); do
  t0=$(date +%s.%N)
  evaluate
  t1=$(date +%s.%N)
  walls+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.4f", b - a }')")
done
"$PY" - "$OUT/evaluate.json" "$OUT/evaluate/table.md" "$eval_command" "${walls[@]}" <<'PYEOF'
import hashlib, json, sys
out, table, command, *walls = sys.argv[1:]
with open(table, "rb") as f:
    digest = hashlib.sha256(f.read()).hexdigest()
with open(out, "w") as f:
    json.dump({"command": command.strip(), "walls_s": [float(w) for w in walls],
               "table_sha256": digest}, f)
PYEOF
. scripts/lib/revision.sh
revision=$(source_revision --short)
"$PY" plots/bench_tables.py "$OUT" --revision "$revision" \
  --command "BENCH_MIN_TIME=$MIN_TIME BENCH_BACKENDS='$B' bash scripts/bench.sh" \
  --markdown docs/results/bench.md --figure docs/figures/cycle_scaling.png
cat docs/results/bench.md
