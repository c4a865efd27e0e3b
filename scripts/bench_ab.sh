#!/usr/bin/env bash
# Compares two (or more) builds of one Google Benchmark binary on the benchmarks a filter selects,
# for deciding whether a change is faster. Not a results script: nothing goes to docs/.
#
# Why not one run of each: on a shared or virtual machine the same binary can time differently
# from one copy of the file to another (where its pages land in memory) and from one minute to the
# next. So each binary is copied COPIES times, the copies run in alternation for ROUNDS rounds, and
# for every benchmark the script prints each copy's best time (Google Benchmark's real time per
# iteration in its time unit, or the counter named by AB_COUNTER) and the median of those bests
# per binary.
#
#   bash scripts/bench_ab.sh [--copies N] [--rounds N] [--min-time S] FILTER BINARY BINARY...
#   bash scripts/bench_ab.sh 'cycle/exact/paper/inter$' /tmp/before/capwatch_bench_cycle \
#       build/experiments/bench/capwatch_bench_cycle
#   AB_COUNTER=cycle_p50_ns bash scripts/bench_ab.sh 'cycle/exact/paper/inter$' A B
#
# Defaults: 3 copies, 2 rounds, --benchmark_min_time 0.3. Exit 2 on bad arguments. AB_COUNTER may
# also name a field of Google Benchmark's JSON such as cpu_time; AB_TSV=FILE also writes the medians
# as lines "benchmark<TAB>binary number (1, 2, ...)<TAB>median", for a script to read.
set -euo pipefail
usage() { sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; }
copies=3 rounds=2 min_time=0.3
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --copies) copies=${2:?--copies needs a count}; shift 2 ;;
    --rounds) rounds=${2:?--rounds needs a count}; shift 2 ;;
    --min-time) min_time=${2:?--min-time needs seconds}; shift 2 ;;
    --) shift; break ;;
    -*) echo "bench_ab: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) break ;;
  esac
done
for n in "$copies" "$rounds"; do
  [[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "bench_ab: a count must be a positive integer, not '$n'" >&2; exit 2; }
done
[[ "$min_time" =~ ^[0-9]*\.?[0-9]+$ ]] || { echo "bench_ab: --min-time must be seconds, not '$min_time'" >&2; exit 2; }
[ $# -ge 3 ] || { echo "bench_ab: need a filter and at least two binaries (see --help)" >&2; exit 2; }
filter=$1; shift
for b in "$@"; do
  [ -x "$b" ] || { echo "bench_ab: $b is not an executable" >&2; exit 2; }
done
counter=${AB_COUNTER:-}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
# One line per measurement: binary index, copy, benchmark name, value.
for i in $(seq 1 $#); do
  for c in $(seq 1 "$copies"); do cp "${!i}" "$work/bin$i.$c"; done
done
for r in $(seq 1 "$rounds"); do
  for c in $(seq 1 "$copies"); do
    for i in $(seq 1 $#); do
      echo "bench_ab: round $r/$rounds, copy $c/$copies of ${!i}" >&2
      "$work/bin$i.$c" --benchmark_filter="$filter" --benchmark_min_time="$min_time" \
        --benchmark_format=json 2>/dev/null >"$work/out.json"
      /usr/bin/python3 - "$work/out.json" "$i" "$c" "$counter" >>"$work/runs.tsv" <<'EOF'
import json, sys
path, binary, copy, counter = sys.argv[1:5]
try:
    runs = json.load(open(path))["benchmarks"]
except (ValueError, KeyError):  # nothing selected: Google Benchmark writes no JSON
    runs = []
for b in runs:
    if b.get("run_type", "iteration") != "iteration":
        continue
    if counter:
        if counter not in b:
            sys.exit(f"bench_ab: {b['name']} has no counter {counter}")
        value = b[counter]
    else:
        value = b["real_time"]
    print(f"{binary}\t{copy}\t{b['name']}\t{value}")
EOF
    done
  done
done
[ -s "$work/runs.tsv" ] || { echo "bench_ab: the filter '$filter' selected no benchmark" >&2; exit 2; }
/usr/bin/python3 - "$work/runs.tsv" "$counter" "${AB_TSV:-}" "$@" <<'EOF'
import statistics, sys
path, counter, tsv, *binaries = sys.argv[1:]
rows = []
best = {}  # (benchmark, binary, copy) -> best value over the rounds
for line in open(path):
    binary, copy, name, value = line.rstrip("\n").split("\t")
    key = (name, int(binary), int(copy))
    best[key] = min(best.get(key, float("inf")), float(value))
what = counter or "real time per iteration"
for name in sorted({k[0] for k in best}):
    print(f"{name} ({what}; best of each copy, then their median)")
    for i, b in enumerate(binaries, start=1):
        values = [v for (n, bi, _), v in sorted(best.items()) if n == name and bi == i]
        print(f"  {b}: {' '.join(f'{v:.4g}' for v in values)}   median {statistics.median(values):.4g}")
        rows.append(f"{name}\t{i}\t{statistics.median(values)!r}")
if tsv:
    with open(tsv, "w") as f:
        f.write("".join(r + "\n" for r in rows))
EOF
