#!/usr/bin/env bash
# Soak test of the watchdog service: one `capwatch watchdog` on the shipped two-robot cell, two
# robots driven at 1 kHz for MINUTES minutes (default 10) by scripts/soak_driver.py, with a fault
# injected every few seconds (malformed and binary garbage lines, a NaN joint, a stall longer than
# the stale deadline, idle connections holding the slots, a disconnect and reconnect). Reports
# cycles, faults, decisions by reason, the server's RSS and open descriptors at start and end, the
# cycle latency (the server's and the robots' round trip), and checks that every cycle both robots
# sent a valid state for was answered once, the RSS grew by at most RSS_BOUND_KIB and no descriptor
# leaked. Writes docs/results/soak.md (with the command and revision) and exits 1 if a check fails.
#
#   bash scripts/soak.sh          # 10 minutes
#   bash scripts/soak.sh 1        # 1 minute
#   BACKEND=paper RATE=250 bash scripts/soak.sh 2
#   EVALUATION=inline REPORT=/tmp/soak_inline.md bash scripts/soak.sh 1   # --evaluation inline
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/service.sh
MINUTES=${1:-10}
BIN=${CAPWATCH:-build/cli/capwatch}
BACKEND=${BACKEND:-exact}
RATE=${RATE:-1000}
EVALUATION=${EVALUATION:-worker}
FAULT_EVERY=${FAULT_EVERY:-3}
# The server keeps the latencies of its last 2^20 cycles (8 MiB at most); the rest is headroom.
RSS_BOUND_KIB=${RSS_BOUND_KIB:-16384}
OUT=${OUT:-build/soak}
REPORT=${REPORT:-docs/results/soak.md}
[ -x "$BIN" ] || { echo "soak: $BIN missing (run bash scripts/setup.sh)" >&2; exit 2; }
mkdir -p "$OUT"
duration=$(awk -v m="$MINUTES" 'BEGIN { printf "%.3f", m * 60 }')
revision=$(source_revision --short)

service_start "$OUT" "$BIN" watchdog --cell data/cells/two_irb120.ini --backend "$BACKEND" \
  --listen 127.0.0.1:0 --log /dev/null --latency-report "$OUT/latency.json" \
  --evaluation "$EVALUATION"
port=$SERVICE_PORT
server=$SERVICE_PID

echo "soak: $MINUTES min at $RATE Hz against port $port (backend $BACKEND, evaluation $EVALUATION)" >&2
load_start=$(load_average)
/usr/bin/python3 scripts/soak_driver.py --port "$port" --pid "$server" --duration "$duration" \
  --rate "$RATE" --fault-every "$FAULT_EVERY" --out "$OUT/driver.json"
load_end=$(load_average)
service_stop
command="bash scripts/soak.sh $MINUTES"
[ "$EVALUATION" = worker ] || command="EVALUATION=$EVALUATION $command"
[ "$BACKEND" = exact ] || command="BACKEND=$BACKEND $command"
[ "$RATE" = 1000 ] || command="RATE=$RATE $command"

/usr/bin/python3 - "$OUT/driver.json" "$OUT/server.out" "$OUT/latency.json" "$REPORT" \
  "$RSS_BOUND_KIB" "$command" "$revision" "$BACKEND" "$load_start" "$load_end" "$EVALUATION" <<'EOF'
import json, sys
(driver_path, server_path, latency_path, report, bound, command, revision, backend, load_start,
 load_end, evaluation) = sys.argv[1:]
d = json.load(open(driver_path))
server = json.loads(open(server_path).read().splitlines()[-1])
lat = json.loads(open(latency_path).read())
bound = int(bound)
growth = d["rss_kib_end"] - d["rss_kib_start"]
checks = [
    ("every cycle both robots sent a valid state for was answered",
     d["unanswered"] == 0, f'{d["unanswered"]} unanswered of {d["cycles_both_valid"]}'),
    ("no cycle was answered twice", d["duplicated"] == 0, f'{d["duplicated"]} answered twice'),
    ("every reconnect of r1 was admitted and answered",
     d["reconnects_answered"] == d["reconnects"],
     f'{d["reconnects_answered"]} of {d["reconnects"]}'),
    (f"RSS growth at most {bound} KiB", growth <= bound, f"{growth} KiB"),
    ("no file descriptor leaked", d["fds_end"] <= d["fds_start"],
     f'{d["fds_start"]} at start, {d["fds_end"]} at end'),
]
ok = all(c[1] for c in checks)
us = lambda ns: f"{ns / 1000:.1f} µs"
sys.path.insert(0, "scripts/lib")
import results_page
page_head = results_page.head(
    "Watchdog service soak test", command, revision, regenerated_by="bash scripts/soak.sh",
    note="what it does: [docs/service.md](../service.md#soak-test)")
lines = [
    f'Two robots at {d["rate_hz"]:g} Hz for {d["duration_s"]:g} s on `data/cells/two_irb120.ini`, '
    f"backend `{backend}`, `--evaluation {evaluation}`, the server's default deadlines; one fault "
    "injected every few seconds. "
    f"Load average of the machine (2 cores, shared) at start {load_start}, at end {load_end}: "
    "the latency tails and the `stale` faults beyond the injected stalls depend on how the "
    "machine schedules the server, so they are read against that load.",
    "", "| figure | value |", "|---|---|",
    f'| cycles sent | {d["cycles_sent"]} |',
    f'| cycles with a valid state from both robots | {d["cycles_both_valid"]} |',
    f'| cycles answered (decisions heard by r2) | {d["cycles_answered"]} |',
    f'| cycles evaluated by the server | {server["cycles"]} |',
    f'| lines received by the server | {server["lines"]} |',
    f'| r1 reconnects (answered) | {d["reconnects"]} ({d["reconnects_answered"]}) |',
    f'| server RSS at start / end | {d["rss_kib_start"]} KiB / {d["rss_kib_end"]} KiB |',
    f'| server open descriptors at start / end | {d["fds_start"]} / {d["fds_end"]} |',
    f'| cycle latency, server (arrival of the last state to the decision sent), p50 / p99 / max | '
    f'{us(lat["p50_ns"])} / {us(lat["p99_ns"])} / {us(lat["max_ns"])} |',
    f'| cycle latency, robots\' round trip (last state sent to decision read), p50 / p99 / max | '
    f'{d["client_rtt_us"]["p50"]:.1f} µs / {d["client_rtt_us"]["p99"]:.1f} µs / '
    f'{d["client_rtt_us"]["max"]:.1f} µs |',
    "", "Faults injected:", "", "| fault | count |", "|---|---|",
    *[f"| {k} | {v} |" for k, v in sorted(d["faults_injected"].items())],
    "", "Cycle decisions by reason (as r2 heard them):", "", "| decision | count |", "|---|---|",
    *[f"| {k} | {v} |" for k, v in sorted(d["decisions"].items())],
    "", "Fault STOPs broadcast (as r2 heard them) and faults the server counted:", "",
    "| reason | broadcast | counted |", "|---|---|---|",
    *[f'| {k} | {d["fault_stops"].get(k, 0)} | {v} |' for k, v in server["faults"].items()],
    "", "CLOSE lines heard by the idle and garbage connections:", "", "| reason | count |",
    "|---|---|", *[f"| {k} | {v} |" for k, v in sorted(d["close_lines"].items())],
    "", "Checks:", "", "| check | result | figure |", "|---|---|---|",
    *[f'| {name} | {"pass" if good else "FAIL"} | {fig} |' for name, good, fig in checks],
    "",
]
results_page.write(report, page_head, "\n".join(lines))
print(page_head + "\n".join(lines))
sys.exit(0 if ok else 1)
EOF
