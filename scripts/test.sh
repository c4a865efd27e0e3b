#!/usr/bin/env bash
# The README's second command: the whole test suite.
#  1. Release build, every CTest test; the pytest suite of the Python module (python/tests) against
#     that build, with Debian's interpreter;
#  2. AddressSanitizer + UndefinedBehaviorSanitizer build (build-asan/), every test again; any report
#     fails the run (-fno-sanitize-recover, halt_on_error);
#  3. scripts/paper_coverage.sh: gcov build of the paper backend's tests (build-cov/); line and
#     branch coverage of backends/paper must be complete;
#  4. fuzz smoke (build-fuzz/, clang + libFuzzer + ASan + UBSan): every harness of tests/fuzz for 15 s
#     over its seed corpus, two at a time; any crash, leak, UBSan report or timeout fails the run.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
jobs=$(nproc)
# done_stage NAME: prints how long the stage that just ended took (the suite's time budget is
# ~25 minutes on 2 cores; these lines show where it goes).
stage_start=$SECONDS
done_stage() {
  echo "capwatch: stage $1 took $((SECONDS - stage_start)) s (total $SECONDS s)"
  stage_start=$SECONDS
}

cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel "$jobs"
ctest --test-dir build --output-on-failure -j "$jobs" -LE python
PYTHONPATH="$PWD/build/python" CAPWATCH_CLI="$PWD/build/cli/capwatch" \
  /usr/bin/python3 -m pytest -q -p no:cacheprovider python/tests
done_stage release

# Both runtimes end a process they halt with SIGABRT (abort_on_error), not with exit status 1, so
# that a child stopped by either is seen as killed by a signal: the guarded backend's test of a
# worker that stores through a null pointer (which UBSan catches before the SEGV) depends on it.
export ASAN_OPTIONS=halt_on_error=1:detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1:abort_on_error=1
# -O1 with line tables only: the sanitizers need no more to catch and place a fault, and the build
# is this stage's largest cost (its tests take about a tenth of it).
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCAPWATCH_SANITIZE=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCAPWATCH_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-asan --parallel "$jobs"
ctest --test-dir build-asan --output-on-failure -j "$jobs"
done_stage sanitizers

bash scripts/paper_coverage.sh
done_stage coverage

CAPWATCH_FUZZ_JOBS=2 bash scripts/fuzz.sh 15
done_stage fuzz
echo "capwatch: all test stages passed"
