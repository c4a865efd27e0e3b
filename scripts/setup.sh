#!/usr/bin/env bash
# The README's first command: install what is missing, build (Release), install the Python package
# into .venv (Debian's interpreter, its numpy and Dask visible; docs/python.md), run the main job.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel
echo "== Python package: .venv (pip install --no-build-isolation . from build/)"
[ -x .venv/bin/python ] || /usr/bin/python3 -m venv --system-site-packages .venv
CAPWATCH_BUILD_DIR=build .venv/bin/pip install --no-build-isolation --no-index -q .
.venv/bin/python -c "import capwatch; print('capwatch', capwatch.__version__, 'for Python:',
  ', '.join(b['name'] for b in capwatch.backends()))"
echo "== capwatch backends"
./build/cli/capwatch backends
echo "== capwatch pairs --backend paper --input data/pairs/demo.csv"
./build/cli/capwatch pairs --backend paper --input data/pairs/demo.csv
echo "== capwatch pairs --backend exact --input data/pairs/demo.csv"
./build/cli/capwatch pairs --backend exact --input data/pairs/demo.csv
echo "== capwatch experiment --config data/experiments/quick.ini --threads $(nproc) (the paper's tables, few samples)"
./build/cli/capwatch experiment --config data/experiments/quick.ini --threads "$(nproc)" \
  --out build/results/quick
cat build/results/quick/tables.md build/results/quick/timing.md
