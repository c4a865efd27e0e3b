#!/usr/bin/env bash
# Writes docs/results/distance_latency.md from one run of capwatch_bench_distance: ns per distance()
# call of every backend, ns per pair of the batch path (signed_distance_batch, result check
# included) of the closed-form backends and of exact on each SIMD target, and the ratios of the
# goals in docs/design.md, every ratio from this one run. Needs a Release build
# (bash scripts/setup.sh). About 10 minutes on 2 cores (fcl-gjk's near-parallel pairs are ~20 ms).
#   bash scripts/distance_latency.sh              # writes the file
#   REPETITIONS=3 MIN_TIME=0.2 bash scripts/distance_latency.sh  # a quicker, noisier run
set -euo pipefail
cd "$(dirname "$0")/.."
BENCH=${CAPWATCH_BENCH_DISTANCE:-build/experiments/bench/capwatch_bench_distance}
OUT=${CAPWATCH_RESULTS:-build/results}
REPETITIONS=${REPETITIONS:-5}
MIN_TIME=${MIN_TIME:-0.5}  # seconds of CPU time per repetition (Google Benchmark's default)
[ -x "$BENCH" ] || { echo "distance_latency: $BENCH missing (run bash scripts/setup.sh)" >&2; exit 2; }
mkdir -p "$OUT"
# Per call: every backend. Batch: the backends whose batch of 4096 pairs takes well under a second.
FILTER='^distance/|^distance_batch/(exact|exact@[A-Za-z0-9]+|paper|fcl|bullet)/'
cmd="$BENCH --benchmark_filter='$FILTER' --benchmark_repetitions=$REPETITIONS \
--benchmark_min_time=$MIN_TIME --benchmark_report_aggregates_only=true --benchmark_format=json"
echo "== $cmd" >&2
"$BENCH" --benchmark_filter="$FILTER" --benchmark_repetitions="$REPETITIONS" \
  --benchmark_min_time="$MIN_TIME" --benchmark_report_aggregates_only=true --benchmark_format=json > "$OUT/distance_latency.json"
. scripts/lib/revision.sh
rev=$(source_revision --short)
# The body on standard output, written with its head by the one page writer.
/usr/bin/python3 - "$OUT/distance_latency.json" "$REPETITIONS" <<'PY' |
import json, sys

path, reps = sys.argv[1:3]
data = json.load(open(path))
ctx = data["context"]
median = {}
for b in data["benchmarks"]:
    if b.get("aggregate_name") != "median":
        continue
    name = b["run_name"]
    if name.startswith("distance_batch/"):
        median[name] = b["ns_per_pair"]
    else:
        median[name] = b["cpu_time"]  # ns, one pair per iteration
sets = ["random", "near_parallel", "overlapping"]
order = []
for b in data["benchmarks"]:
    parts = b["run_name"].split("/")
    if parts[1] not in [o[1] for o in order if o[0] == parts[0]]:
        order.append((parts[0], parts[1]))

def fmt(x):
    return f"{x:,.0f}" if x >= 100 else (f"{x:.1f}" if x >= 10 else f"{x:.2f}")

def table(kind, title):
    rows = [o[1] for o in order if o[0] == kind]
    out = [f"| {title} | " + " | ".join(sets) + " |", "|---|" + "---:|" * len(sets)]
    for r in rows:
        cells = [fmt(median[f"{kind}/{r}/{s}"]) if f"{kind}/{r}/{s}" in median else "–" for s in sets]
        out.append(f"| `{r}` | " + " | ".join(cells) + " |")
    return "\n".join(out)

load = ctx.get("load_avg", [])
print(f"Median of {reps} repetitions, single thread, warm, 4096 seeded pairs per set, Release build, "
      f"on {ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz "
      f"(load average {', '.join(f'{x:.1f}' for x in load) if load else 'unknown'} at the start: "
      "the machine is shared, so compare within the table, not with other machines). "
      f"SIMD target of the exact batch kernel: {ctx.get('exact_simd_target', '?')}.\n")
print("Per call: CPU time of one `distance()` (input check, backend, result check).\n")
print(table("distance", "`distance()`, ns per call"))
print()
print("Batch: CPU time per pair of one `signed_distance_batch()` of 4096 pairs (sizes, indices, "
      "the kernel and the result check of every answer); `exact@<target>` forces a SIMD target.\n")
print(table("distance_batch", "`signed_distance_batch()`, ns per pair"))
print()

def get(n):
    return median.get(n)

print("Ratios (from this run):\n")
print("| what | ratio |")
print("|---|---:|")
fcl = get("distance/fcl/random")
ex_call = get("distance/exact/random")
ex_batch = {s: get(f"distance_batch/exact/{s}") for s in sets}
if fcl and ex_batch["random"]:
    print(f"| `fcl` per call / batch `exact`, random | {fcl / ex_batch['random']:.1f}× |")
if fcl and ex_call:
    print(f"| `fcl` per call / `exact` per call, random | {fcl / ex_call:.1f}× |")
for s in sets[1:]:
    if ex_batch[s] and ex_batch["random"]:
        print(f"| batch `exact`, {s} / random | {ex_batch[s] / ex_batch['random']:.2f} |")
bullet = get("distance/bullet/random")
if bullet and ex_batch["random"]:
    print(f"| `bullet` per call / batch `exact`, random | {bullet / ex_batch['random']:.1f}× |")
if ex_call and ex_batch["random"]:
    print(f"| `exact` per call / batch `exact`, random | {ex_call / ex_batch['random']:.1f}× |")
PY
  /usr/bin/python3 scripts/lib/results_page.py docs/results/distance_latency.md \
    --title "Latency of the distance queries, ns per pair" --command "$cmd" --revision "$rev" \
    --regenerated-by "bash scripts/distance_latency.sh"
echo "wrote docs/results/distance_latency.md" >&2
