#!/usr/bin/env bash
# Times `capwatch pairs --backend fcl-gjk --guard on` on a seeded file of N pairs (default 3000)
# of which every fifth is a capsule paired with itself and every fifth another pair whose axes meet
# at an endpoint (shared end, T junction, sphere on the axis): the configurations on which FCL's
# EPA does unbounded work (docs/backends.md, "fcl-gjk and FCL's unbounded EPA"). Prints the wall
# time, the exit code and the count of each status. Minutes with a capwatch that runs FCL on them.
#   bash scripts/fcl_gjk_degenerate.sh [N]
#   CAPWATCH=/path/to/capwatch bash scripts/fcl_gjk_degenerate.sh   # another build
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CAPWATCH:-build/cli/capwatch}
N=${1:-3000}
DIR=$(mktemp -d)
trap 'rm -rf "$DIR"' EXIT
/usr/bin/python3 - "$N" > "$DIR/pairs.csv" <<'PY'
import math, random, sys
n = int(sys.argv[1])
rng = random.Random(20261215)
print("ax0,ay0,az0,ax1,ay1,az1,ar,bx0,by0,bz0,bx1,by1,bz1,br")
def unit():
    z = rng.uniform(-1, 1); t = rng.uniform(0, 2 * math.pi); s = math.sqrt(1 - z * z)
    return (s * math.cos(t), s * math.sin(t), z)
def cap():
    p = [rng.uniform(-1, 1) for _ in range(3)]; u = unit(); l = rng.uniform(0.1, 1.0)
    return p, [p[i] + l * u[i] for i in range(3)], rng.uniform(0.02, 0.1)
for k in range(n):
    p0, p1, r = cap()
    if k % 5 == 0:                       # the capsule with itself
        q0, q1, s = p0, p1, r
    elif k % 5 == 1:                     # axes meeting at an endpoint
        f = [rng.choice([0.0, rng.uniform(0, 1), 1.0])] * 3
        q0 = [p0[i] + f[i] * (p1[i] - p0[i]) for i in range(3)]
        u = unit(); l = rng.uniform(0.0, 1.0) * (k % 3 != 0)
        q1 = [q0[i] + l * u[i] for i in range(3)]; s = rng.uniform(0.02, 0.1)
    else:                                # an ordinary pair
        q0, q1, s = cap()
    print(",".join("%.17g" % v for v in [*p0, *p1, r, *q0, *q1, s]))
PY
start=$(date +%s.%N)
set +e
"$BIN" pairs --backend fcl-gjk --guard on --input "$DIR/pairs.csv" --output "$DIR/out.csv" \
  2> "$DIR/err.txt"
rc=$?
set -e
end=$(date +%s.%N)
echo "capwatch: $BIN"
echo "pairs: $N"
echo "wall seconds: $(echo "$end - $start" | bc)"
echo "exit code: $rc"
echo "rows failed by the guard (stderr lines): $(grep -c 'failed:' "$DIR/err.txt" || true)"
echo "statuses:"
tail -n +2 "$DIR/out.csv" | cut -d, -f4 | sort | uniq -c
