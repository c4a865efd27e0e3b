#!/usr/bin/env bash
# Writes docs/results/radius_fit.md: the capsule radii fitted to the ros-industrial IRB 120
# collision meshes (`capwatch fit-radii --enclose`), against the radii shipped before they were made
# enclosing (revision f3f717e) and the shipped ones now. The meshes are not part of the repository:
#   bash scripts/radius_fit.sh [IRB120_DIR]     (default: ../shared/data/abb_irb120_3_58)
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CAPWATCH:-build/cli/capwatch}
DIR=${1:-../shared/data/abb_irb120_3_58}
BEFORE=f3f717e
[ -x "$BIN" ] || { echo "radius_fit: $BIN missing (run bash scripts/setup.sh)" >&2; exit 2; }
[ -f "$DIR/irb120_3_58.urdf" ] || { echo "radius_fit: no $DIR/irb120_3_58.urdf" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
git show "$BEFORE:data/robots/irb120_with_base.capsules.ini" > "$tmp/before.ini"
fit() { "$BIN" fit-radii --urdf "$DIR/irb120_3_58.urdf" --mesh-dir "$DIR" --tip-link tool0 \
  --capsules "$1" --enclose; }
fit "$tmp/before.ini" > "$tmp/before.csv"
fit data/robots/irb120_with_base.capsules.ini > "$tmp/now.csv"
. scripts/lib/revision.sh
rev=$(source_revision --short)
# The body on standard output, written with its head by the one page writer.
/usr/bin/python3 - "$tmp/before.csv" "$tmp/now.csv" "$BEFORE" <<'PY' |
import csv, sys
before = list(csv.DictReader(open(sys.argv[1])))
now = {r["component"]: r for r in csv.DictReader(open(sys.argv[2]))}
old = sys.argv[3]
mm = lambda v: f"{1000 * float(v):+.2f}".replace("-", "−")
print("`IRB120_DIR` is a folder holding the ros-industrial `irb120_3_58` description (its URDF and "
      "collision meshes; not part of this repository). *fitted* is the largest distance of a vertex "
      "from the link's URDF segment (link frame); *before* the radius shipped at revision "
      f"{old}; *enclosing* the smallest multiple of 0.1 mm at least the fitted and the before radius "
      "(`--enclose`), which is what `data/robots/irb120.capsules.ini`, `irb120_with_base.capsules.ini` "
      "and `irb120_tool.capsules.ini` ship now (*shipped*); a test "
      "(`FitRadii.ShippedRadiiEncloseEveryThirdPartyMeshVertex`) holds every vertex inside.\n")
print("| component | segment (link frame, m) | fitted (m) | before (m) | enclosing (m) | shipped (m) | changed by (mm) |")
print("|---|---|---|---|---|---|---|")
def seg(r):
    p0 = ",".join(f"{float(r['p0_' + c]):.3g}" for c in "xyz")
    p1 = ",".join(f"{float(r['p1_' + c]):.3g}" for c in "xyz")
    return f"({p0})" if p0 == p1 else f"({p0})–({p1})"
for r in before:
    n = now[r["component"]]
    print(f"| {r['component']} | {seg(r)} | {float(r['radius_m']):.5f} | {float(r['capsules_radius_m']):.4f} "
          f"| {float(r['enclosing_radius_m']):.4f} | {float(n['capsules_radius_m']):.4f} | {mm(r['change_m'])} |")
PY
  /usr/bin/python3 scripts/lib/results_page.py docs/results/radius_fit.md \
    --title "Capsule radii fitted to the ros-industrial IRB 120 meshes" --revision "$rev" \
    --regenerated-by "bash scripts/radius_fit.sh IRB120_DIR" \
    --command "./build/cli/capwatch fit-radii --urdf IRB120_DIR/irb120_3_58.urdf \\
  --mesh-dir IRB120_DIR --tip-link tool0 --capsules data/robots/irb120_with_base.capsules.ini --enclose"
echo "wrote docs/results/radius_fit.md" >&2
