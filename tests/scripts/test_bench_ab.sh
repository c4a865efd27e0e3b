#!/usr/bin/env bash
# scripts/bench_ab.sh: bad arguments exit 2 with one line naming the problem; a comparison of a
# benchmark binary with itself prints, for the selected benchmark, one line per binary with one
# best time per copy and their median. (Structure only: no timing is asserted.)
#   test_bench_ab.sh SCRIPT BENCH_BINARY
set -uo pipefail
script=$1 bench=$2
fail() { echo "FAIL: $*" >&2; exit 1; }
expect_refusal() {  # expect_refusal WORDS ARGS...: exit 2, one stderr line containing WORDS
  local words=$1; shift
  local err rc
  err=$(bash "$script" "$@" 2>&1 >/dev/null); rc=$?
  [ "$rc" -eq 2 ] || fail "bench_ab.sh $* exited $rc, not 2"
  [ "$(printf '%s\n' "$err" | wc -l)" -eq 1 ] || fail "bench_ab.sh $*: not one line: $err"
  [[ "$err" == *"$words"* ]] || fail "bench_ab.sh $*: '$err' does not say '$words'"
}
expect_refusal "a filter and at least two binaries" x "$bench"
expect_refusal "positive integer" --copies 0 x "$bench" "$bench"
expect_refusal "seconds" --min-time abc x "$bench" "$bench"
expect_refusal "unknown option" --fast x "$bench" "$bench"
expect_refusal "not an executable" x "$bench" /nonexistent/bench
# A filter that selects nothing is found after the runs (whose progress lines come first).
err=$(bash "$script" --copies 1 --rounds 1 --min-time 0.01 '^no_such_benchmark$' "$bench" "$bench" \
  2>&1 >/dev/null); rc=$?
[ "$rc" -eq 2 ] || fail "a filter selecting nothing exited $rc, not 2"
[[ "$(printf '%s\n' "$err" | tail -1)" == *"selected no benchmark"* ]] || fail "no benchmark: '$err'"
name=$("$bench" --benchmark_list_tests | head -1)
[ -n "$name" ] || fail "$bench lists no benchmark"
out=$(bash "$script" --copies 2 --rounds 1 --min-time 0.01 "^${name}\$" "$bench" "$bench" 2>/dev/null) ||
  fail "comparison failed"
[ "$(printf '%s\n' "$out" | grep -c "^$name (real time per iteration")" -eq 1 ] ||
  fail "no heading for $name in: $out"
rows=$(printf '%s\n' "$out" | grep -cE "^  $bench: [0-9.e+]+ [0-9.e+]+   median [0-9.e+]+$")
[ "$rows" -eq 2 ] || fail "expected two rows of two copies and a median, got: $out"
echo "bench_ab.sh: refusals and a self-comparison of $name as documented"
