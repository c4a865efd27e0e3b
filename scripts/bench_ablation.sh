#!/usr/bin/env bash
# Writes docs/results/ablation.md: where the time of the exact path goes, measured by taking one
# cost out at a time. Each variant is HEAD with one piece of code replaced by something cheaper
# that computes a wrong or unchecked answer (so a variant is never a candidate for the code, only
# a measurement); the script builds HEAD and every variant in one scratch worktree, one after the
# other, and times them against each other with scripts/bench_ab.sh (copies of every binary run in
# alternation), so every ratio on the page comes from one run.
#
#   bash scripts/bench_ablation.sh                    # about 15 minutes on 2 cores
#   bash scripts/bench_ablation.sh --copies 2 --rounds 1   # quicker, noisier
#
# The variants (each replaces one text of one file; if the text is no longer there the script
# stops with exit 2 rather than time a variant that is not what its name says):
#   validation   distance() without the input check of its two capsules (core/src/backend.cpp)
#   call-check   distance() without the result check: the backend's answer as it is
#   check-roots  the fused lane check of the batch without its two square roots per pair (the
#                bounding-sphere lower bound made to pass; core/simd/result_check_lanes-inl.h)
#   eq3-roots    eq. (3) without its square root and quotient per pair (core/src/watchdog.cpp)
# Besides the benchmarks of bench.sh the page has distance_chain/ and segment_kernel_chain/, the
# same calls made one after another (each waits for the previous answer): their time per call is
# the latency of one call, against which the throughput of independent calls reads as overlap.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,21p' "$0" | sed 's/^# \{0,1\}//'; }
ab_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --copies|--rounds) [ $# -ge 2 ] || { echo "bench_ablation: $1 needs a count" >&2; exit 2; }
      ab_args+=("$1" "$2"); shift 2 ;;
    *) echo "bench_ablation: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
. scripts/lib/revision.sh
rev=$(source_revision --short)
case "$rev" in
  *-dirty) echo "bench_ablation: the tree differs from HEAD; the variants are built from HEAD ($rev)" >&2 ;;
esac
# The scratch worktree stays in build/ablation/tree (git-ignored) with its build, so that a second
# run rebuilds only what changed; each run first puts it at HEAD with no change.
tree=$(pwd)/build/ablation/tree
if [ -d "$tree/.git" ] || [ -f "$tree/.git" ]; then
  git -C "$tree" checkout -q --force --detach "$(git rev-parse HEAD)"
else
  rm -rf "$tree"
  mkdir -p "$(dirname "$tree")"
  git worktree prune
  git worktree add -q --detach "$tree" HEAD
fi
work=$(mktemp -d)
cleanup() { git -C "$tree" checkout -q -- . 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT
mkdir -p "$work/bin"

variants=(base validation call-check check-roots eq3-roots)
# apply VARIANT: the one replacement of that variant, in the worktree.
apply() {
  /usr/bin/python3 - "$tree" "$1" <<'PY'
import sys
tree, name = sys.argv[1:3]
edits = {
    "validation": ("core/src/backend.cpp",
                   "  if (!is_valid(a) || !is_valid(b)) return failed_result();\n  return checked_distance(a, b);",
                   "  return checked_distance(a, b);"),
    "call-check": ("core/src/backend.cpp",
                   "  DistanceResult r = do_distance(a, b);\n  const BackendCapabilities caps = capabilities();",
                   "  if (a.radius_m >= 0.0) return do_distance(a, b);\n"
                   "  DistanceResult r = do_distance(a, b);\n  const BackendCapabilities caps = capabilities();"),
    "check-roots": ("core/include/capwatch/core/simd/result_check_lanes-inl.h",
                    "hn::Mul(half, hn::Add(hn::Sqrt(aa), hn::Sqrt(bb)))",
                    "hn::Mul(half, hn::Add(hn::Add(aa, bb), hn::Set(d, 1e3)))"),
    "eq3-roots": ("core/src/watchdog.cpp",
                  "r[k] = safety_m + twice_response_s * std::sqrt(r[k]) / dt_s;",
                  "r[k] = safety_m + twice_response_s * r[k] * dt_s;"),
}
if name == "base":
    sys.exit(0)
path, old, new = edits[name]
text = open(f"{tree}/{path}").read()
if text.count(old) != 1:
    sys.exit(f"bench_ablation: variant {name}: the text it replaces is not once in {path} "
             "(the code changed: update the variant)")
open(f"{tree}/{path}", "w").write(text.replace(old, new))
PY
}
cmake -S "$tree" -B "$tree/build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
for v in "${variants[@]}"; do
  git -C "$tree" checkout -q -- .
  apply "$v" || exit 2
  echo "bench_ablation: building $v" >&2
  cmake --build "$tree/build" --parallel 2 --target capwatch_bench_distance capwatch_bench_cycle >/dev/null
  cp "$tree/build/experiments/bench/capwatch_bench_distance" "$work/bin/distance.$v"
  cp "$tree/build/experiments/bench/capwatch_bench_cycle" "$work/bin/cycle.$v"
done
bins() { for v in "${variants[@]}"; do echo "$work/bin/$1.$v"; done; }
mapfile -t distance_bins < <(bins distance)
mapfile -t cycle_bins < <(bins cycle)
# Three groups, each with its own figure: CPU time per call, ns_per_pair of the batch, cycle p50.
AB_COUNTER=cpu_time AB_TSV=$work/calls.tsv bash scripts/bench_ab.sh "${ab_args[@]}" \
  '^(distance|distance_chain|segment_kernel|segment_kernel_chain)/exact/random$' "${distance_bins[@]}" >&2
AB_COUNTER=ns_per_pair AB_TSV=$work/batch.tsv bash scripts/bench_ab.sh "${ab_args[@]}" \
  '^distance_batch/exact/random$' "${distance_bins[@]}" >&2
AB_COUNTER=cycle_p50_ns AB_TSV=$work/cycle.tsv bash scripts/bench_ab.sh "${ab_args[@]}" \
  '^cycle/exact/paper/inter(@irb120_ring16)?$' "${cycle_bins[@]}" >&2
"$work/bin/distance.base" --benchmark_filter='^segment_kernel/exact/random$' --benchmark_min_time=0.01 \
  --benchmark_format=json 2>/dev/null >"$work/context.json" || true

args_text="${ab_args[*]}"
/usr/bin/python3 - "$work" "$args_text" "${variants[@]}" <<'PY' |
import json, sys
work, args_text, *variants = sys.argv[1:]
median = {}
for group, unit in (("calls", "ns per call (CPU time)"), ("batch", "ns per pair"),
                    ("cycle", "cycle p50, ns")):
    for line in open(f"{work}/{group}.tsv"):
        name, index, value = line.rstrip("\n").split("\t")
        median[(group, name, variants[int(index) - 1])] = float(value)
try:
    ctx = json.load(open(f"{work}/context.json"))["context"]
except (ValueError, KeyError, FileNotFoundError):
    ctx = {}
load = ctx.get("load_avg", [])
print(f"Machine: {ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, load average "
      f"{', '.join(f'{x:.1f}' for x in load) if load else 'unknown'} after the runs; "
      f"exact's SIMD target {ctx.get('exact_simd_target', '?')}. Every figure is the median over "
      "copies of each copy's best run (scripts/bench_ab.sh"
      f"{' ' + args_text if args_text else ''}), all variants timed in alternation in one run.\n")
print("Variants: `validation` = `distance()` without the input check of its capsules; "
      "`call-check` = `distance()` without the result check; `check-roots` = the batch's fused "
      "check without its two square roots per pair; `eq3-roots` = eq. (3) without its square root "
      "and quotient per pair. Each computes wrong or unchecked answers: measurements only. A cell "
      "is the variant's figure and, in brackets, its change against `base` (HEAD as it is).\n")
def fmt(x):
    return f"{x:,.0f}" if x >= 100 else (f"{x:.1f}" if x >= 10 else f"{x:.2f}")
groups = [("calls", "per call, ns (CPU time)"), ("batch", "`signed_distance_batch`, ns per pair"),
          ("cycle", "cycle p50, ns")]
print("| benchmark | figure | " + " | ".join(f"`{v}`" for v in variants) + " |")
print("|---|---|" + "---:|" * len(variants))
for group, what in groups:
    names = sorted({n for (g, n, _) in median if g == group})
    for name in names:
        base = median[(group, name, "base")]
        cells = []
        for v in variants:
            x = median[(group, name, v)]
            cells.append(fmt(x) if v == "base" else f"{fmt(x)} ({(x - base) / base:+.0%})")
        print(f"| `{name}` | {what} | " + " | ".join(cells) + " |")
print()
calls = {n: median[("calls", n, "base")] for (g, n, v) in median if g == "calls" and v == "base"}
print("How far successive calls overlap, at `base`: the time per call of a chain of calls (each "
      "waits for the previous answer: the latency of one call) over the time per independent "
      "call. 1 is no overlap.\n")
print("| call | chain / independent |")
print("|---|---:|")
for label, chain, alone in (("distance()", "distance_chain/exact/random", "distance/exact/random"),
                            ("kernel alone", "segment_kernel_chain/exact/random",
                             "segment_kernel/exact/random")):
    if chain in calls and alone in calls:
        print(f"| `{label}` | {calls[chain] / calls[alone]:.2f} |")
PY
/usr/bin/python3 scripts/lib/results_page.py docs/results/ablation.md \
  --title "Ablation: where the time of the exact path goes" \
  --command "bash scripts/bench_ablation.sh${args_text:+ $args_text}" --revision "$rev"
echo "bench_ablation: wrote docs/results/ablation.md" >&2
