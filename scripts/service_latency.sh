#!/usr/bin/env bash
# End-to-end latency of the watchdog service over loopback, the figure the README reports beside the
# paper's t_r = 0.5 s: one `capwatch watchdog` server and two `capwatch stream` clients (r1, r2) as
# separate processes on a generated trajectory of the default cell. The server measures, for every
# cycle, the time from the arrival of the cycle's last state to its decision having been handed to
# the kernel for every connection, and writes the summary (nearest-rank p50/p99/p99.9/max) at exit.
#
#   bash scripts/service_latency.sh            # 12,000 cycles at 250 Hz (48 s)
#   CYCLES=20000 RATE=1000 BACKEND=paper bash scripts/service_latency.sh
set -euo pipefail
cd "$(dirname "$0")/.."
BIN=${CAPWATCH:-build/cli/capwatch}
CYCLES=${CYCLES:-12000}
RATE=${RATE:-250}
BACKEND=${BACKEND:-exact}
OUT=${OUT:-results/service_latency}
mkdir -p "$OUT"

# CYCLES rows at the sensor period. The watchdog evaluates every cycle, latched or not, so the
# verdicts (the paper criterion stops often at full speed) do not change the work measured.
duration=$(awk -v n="$CYCLES" 'BEGIN { printf "%.3f", (n - 1) * 0.004 }')
"$BIN" trajectory --duration "$duration" --seed 1 --shared-bias 0 --out "$OUT/trajectory.csv"

"$BIN" watchdog --cell data/cells/two_irb120.ini --backend "$BACKEND" --listen 127.0.0.1:0 \
  --log "$OUT/log.jsonl" --latency-report "$OUT/latency.json" >"$OUT/server.out" &
server=$!
trap 'kill "$server" 2>/dev/null || true' EXIT
port=""
for _ in $(seq 100); do
  port=$(sed -n 's/^listening on 127\.0\.0\.1:\([0-9]*\) .*/\1/p' "$OUT/server.out")
  [ -n "$port" ] && break
  sleep 0.1
done
[ -n "$port" ] || { echo "service_latency: the server did not start" >&2; exit 1; }

start=$(awk -v now="$(date +%s.%N)" 'BEGIN { printf "%.6f", now + 1.0 }')
clients=()
for robot in r1 r2; do
  "$BIN" stream --trajectory "$OUT/trajectory.csv" --connect "$port" --robot "$robot" \
    --rate "$RATE" --start-at "$start" >"$OUT/$robot.out" &
  clients+=($!)
done
wait "${clients[@]}"
kill -INT "$server"
wait "$server"
trap - EXIT

echo "decisions received by r1: $(grep -c '^GO' "$OUT/r1.out") GO, $(grep -c '^STOP' "$OUT/r1.out") STOP"
echo "server summary: $(tail -n 1 "$OUT/server.out")"
awk -v rate="$RATE" -v backend="$BACKEND" '{
  match($0, /"count":[0-9]+/); n = substr($0, RSTART + 8, RLENGTH - 8)
  split("p50_ns p99_ns p999_ns max_ns", k, " ")
  line = ""
  for (i = 1; i <= 4; ++i) {
    match($0, "\"" k[i] "\":[0-9.e+]+"); v = substr($0, RSTART + length(k[i]) + 3, RLENGTH - length(k[i]) - 3)
    line = line sprintf(" %s %.1f us", k[i], v / 1000)
  }
  printf "end-to-end latency over %d cycles (%s Hz, backend %s):%s\n", n, rate, backend, line
}' "$OUT/latency.json"
