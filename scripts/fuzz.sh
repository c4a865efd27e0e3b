#!/usr/bin/env bash
# Builds the libFuzzer harnesses (tests/fuzz, docs/fuzzing.md) and runs each for a bounded time over
# its seed corpus, a few at a time; prints one row per harness: executions, coverage (libFuzzer's
# cov: edges and ft: features at the end of the run), corpus size, new inputs, and the verdict.
#
#   scripts/fuzz.sh [seconds-per-harness] [harness...]     (default: 60 s, every harness)
#
# Exit status 1 when any harness found a crash, a leak, a UBSan report, a timeout (-timeout) or an
# out-of-memory; its reproducer is in the work folder's artifacts/ and its log is printed.
#
# Environment:
#   CAPWATCH_FUZZ_BUILD   build folder (default build-fuzz)
#   CAPWATCH_FUZZ_WORK    work folder: new inputs per harness, logs, artifacts (default
#                         <build>/fuzz-work); the committed corpus is only read
#   CAPWATCH_FUZZ_JOBS    harnesses run at the same time (default: the number of cores, at most 2)
#   CAPWATCH_FUZZ_MERGE   1: afterwards merge the inputs that add coverage into tests/fuzz/corpus
#   CAPWATCH_FUZZ_CXX     the clang++ to build with (default clang++-14, else clang++)
set -euo pipefail
cd "$(dirname "$0")/.."

seconds=${1:-60}
shift || true
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "fuzz.sh: seconds-per-harness must be a positive integer, got '$seconds'" >&2
  exit 2
fi
build=${CAPWATCH_FUZZ_BUILD:-build-fuzz}
work=${CAPWATCH_FUZZ_WORK:-$build/fuzz-work}
jobs=${CAPWATCH_FUZZ_JOBS:-$(nproc)}
[ "$jobs" -gt 2 ] && [ -z "${CAPWATCH_FUZZ_JOBS:-}" ] && jobs=2
cxx=${CAPWATCH_FUZZ_CXX:-$(command -v clang++-14 || command -v clang++ || true)}
if [ -z "$cxx" ]; then
  echo "fuzz.sh: clang++ not found (Debian: apt-get install clang libfuzzer-14-dev)" >&2
  exit 2
fi

all=()
for f in tests/fuzz/fuzz_*.cpp; do
  name=$(basename "$f" .cpp)
  [ "$name" = fuzz_support ] && continue
  all+=("${name#fuzz_}")
done
harnesses=("$@")
[ ${#harnesses[@]} -eq 0 ] && harnesses=("${all[@]}")
for h in "${harnesses[@]}"; do
  if [ ! -f "tests/fuzz/fuzz_$h.cpp" ] || [ "$h" = support ]; then
    echo "fuzz.sh: unknown harness '$h' (harnesses: ${all[*]})" >&2
    exit 2
  fi
done

# Only what the harnesses need: no tests, benchmarks or library backends; -O1 with line tables
# only (reports keep file and line; the build is the smoke stage's largest cost, so it is kept lean).
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -gline-tables-only -DNDEBUG" \
  "${launcher[@]}" -DCAPWATCH_FUZZ=ON -DCAPWATCH_BUILD_TESTS=OFF -DCAPWATCH_BUILD_BENCHMARKS=OFF \
  -DCAPWATCH_WITH_FCL=OFF -DCAPWATCH_WITH_BULLET=OFF -DCAPWATCH_WITH_LIBCCD=OFF >/dev/null
targets=()
for h in "${harnesses[@]}"; do targets+=("fuzz_$h"); done
cmake --build "$build" --parallel "$(nproc)" --target "${targets[@]}"

mkdir -p "$work/artifacts"
# Absolute paths: a harness may change its working directory (fuzz_cli runs in its scratch folder).
work=$(cd "$work" && pwd)
corpus=$PWD/tests/fuzz/corpus
# Leaks fail the run (libFuzzer's -detect_leaks is on by default); UBSan reports abort because the
# build has -fno-sanitize-recover=all.
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
# Known, unfixed leaks in third-party code (tests/fuzz/known/README.md), and only those.
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/tests/fuzz/known/lsan.supp:print_suppressions=0}

run_one() {
  local h=$1 bin="$build/tests/fuzz/fuzz_$1"
  mkdir -p "$work/$h"
  # New inputs go to the first folder (the work folder); the committed corpus is read only.
  set +e
  "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=4096 \
    -print_final_stats=1 -artifact_prefix="$work/artifacts/$h-" \
    "$work/$h" "$corpus/$h" >"$work/$h.log" 2>&1
  echo $? >"$work/$h.rc"
  set -e
}

running=0
for h in "${harnesses[@]}"; do
  rm -f "$work/$h.rc" "$work/artifacts/$h-"*
  run_one "$h" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait

failed=()
printf '%-18s %12s %7s %7s %7s %5s  %s\n' harness executions cov ft corpus new result
for h in "${harnesses[@]}"; do
  log="$work/$h.log"
  rc=$(cat "$work/$h.rc" 2>/dev/null || echo 1)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  last=$(grep -E '^#[0-9]+' "$log" | grep -E 'cov: ' | tail -1 || true)
  cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
  ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
  corp=$(sed -n 's/.* corp: \([0-9]*\).*/\1/p' <<<"$last")
  new=$(find "$work/$h" -type f | wc -l)
  result=ok
  if [ "$rc" != 0 ]; then
    result="FAILED (exit $rc; $(grep -m1 -oE 'ERROR: [A-Za-z]+: [a-z-]+|runtime error|invariant broken|timeout|out-of-memory|deadly signal' "$log" || echo 'see log'))"
    failed+=("$h")
  fi
  printf '%-18s %12s %7s %7s %7s %5s  %s\n' "$h" "${execs:-?}" "${cov:-?}" "${ft:-?}" \
    "${corp:-?}" "$new" "$result"
done

for h in "${failed[@]}"; do
  echo
  log="$work/$h.log"
  # The report from its first line (the access stack comes first), else the end of the log.
  from=$(grep -m1 -nE '==[0-9]+==ERROR|runtime error|ALARM: working on the last Unit|out-of-memory|deadly signal' "$log" | cut -d: -f1 || true)
  echo "==== $h: $log (report: 80 lines from line ${from:-end}); reproducer: $work/artifacts/$h-*"
  if [ -n "$from" ]; then sed -n "${from},$((from + 79))p" "$log"; else tail -60 "$log"; fi
  # The reproducer itself, so that a run whose work folder is gone (CI) can still be replayed:
  # base64 -d > crash && build-fuzz/tests/fuzz/fuzz_$h crash
  for a in "$work/artifacts/$h-"*; do
    [ -f "$a" ] || continue
    echo "---- $(basename "$a") ($(wc -c <"$a") bytes), base64:"
    base64 -w 120 "$a"
  done
done

if [ "${CAPWATCH_FUZZ_MERGE:-0}" = 1 ]; then
  for h in "${harnesses[@]}"; do
    "$build/tests/fuzz/fuzz_$h" -merge=1 -max_len=4096 "$corpus/$h" "$work/$h" \
      >"$work/$h.merge.log" 2>&1
    echo "merged into tests/fuzz/corpus/$h: $(grep -oE 'added [0-9]+ new units' "$work/$h.merge.log" || echo 'see log')"
  done
fi

[ ${#failed[@]} -eq 0 ] || { echo "fuzz.sh: failed: ${failed[*]}" >&2; exit 1; }
echo "fuzz.sh: every harness ran ${seconds} s without a finding"
