#!/usr/bin/env bash
# Writes the generated cells data/cells/irb120_{ring,line}{2,4,8,16}.ini and their candidate files
# with `capwatch cell` (neighbouring bases 1 m apart). Needs a build (bash scripts/setup.sh).
#   bash scripts/generate_cells.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CAPWATCH:-build/cli/capwatch}
[ -x "$BIN" ] || { echo "generate_cells: $BIN missing (run bash scripts/setup.sh)" >&2; exit 2; }
for layout in ring line; do
  for n in 2 4 8 16; do
    "$BIN" cell --robots "$n" --layout "$layout" --spacing 1 --model data/robots/irb120.urdf \
      --capsules data/robots/irb120.capsules.ini --out "data/cells/irb120_${layout}${n}.ini"
  done
done
