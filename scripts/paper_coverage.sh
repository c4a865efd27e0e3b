#!/usr/bin/env bash
# Line and branch coverage of the paper backend (backends/paper/) by its tests: a gcov build of
# test_paper in build-cov/, one run, then gcovr. Fails (exit 1) unless lines and branches are both
# covered completely; throw branches and branches the compiler made unreachable are excluded. The
# third stage of scripts/test.sh, and the coverage step of scripts/reproduce.sh (which writes its
# summary into docs/results/paper_coverage.md).
#
#   bash scripts/paper_coverage.sh          # prints gcovr's table (per file, then the total)
#
# Environment: CAPWATCH_COV_BUILD, the build folder (default build-cov).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${CAPWATCH_COV_BUILD:-build-cov}
command -v gcovr >/dev/null || { echo "paper_coverage.sh: gcovr not found (Debian: apt-get install gcovr)" >&2; exit 2; }
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCAPWATCH_COVERAGE=ON \
  -DCAPWATCH_BUILD_BENCHMARKS=OFF -DCAPWATCH_WITH_FCL=OFF -DCAPWATCH_WITH_BULLET=OFF \
  -DCAPWATCH_WITH_LIBCCD=OFF >/dev/null
cmake --build "$build" --parallel "$(nproc)" --target test_paper >&2
find "$build" -name '*.gcda' -delete
"./$build/tests/test_paper" >/dev/null
gcovr --root . --object-directory "$build" --filter 'backends/paper/' \
  --exclude-throw-branches --exclude-unreachable-branches --branches --txt - --print-summary \
  --fail-under-line 100 --fail-under-branch 100
