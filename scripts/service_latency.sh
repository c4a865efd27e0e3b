#!/usr/bin/env bash
# End-to-end latency of the watchdog service over loopback, the figure the README reports beside the
# paper's t_r = 0.5 s: one `capwatch watchdog` server and two `capwatch stream` clients (r1, r2) as
# separate processes on a generated trajectory of the default cell. The server measures, for every
# cycle, the time from the arrival of the cycle's last state to its decision having been handed to
# the kernel for every connection, and writes the summary (nearest-rank p50/p99/p99.9/max) at exit.
# One run per RATE:CYCLES pair in RUNS (default: 12,000 cycles at the sensor rate, 250 Hz, then
# 20,000 at 1 kHz) and server set-up in SETUPS, taken in turn at each rate so that every set-up
# sees the same load (default: worker inline inline-rt, about 3.5 min in all), one fresh server
# each; writes REPORT (docs/results/service_latency.md) with the command, revision, machine and
# load average, and prints one line per run. The set-ups:
#   worker     --evaluation worker (the default server)
#   inline     --evaluation inline
#   inline-rt  --evaluation inline --realtime-priority 50 (SCHED_FIFO; skipped, and said so on the
#              page, where the system refuses it)
#
#   bash scripts/service_latency.sh                 # regenerates docs/results/service_latency.md
#   RUNS=1000:5000 SETUPS=inline-rt BACKEND=paper REPORT= bash scripts/service_latency.sh
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/lib/service.sh
BIN=${CAPWATCH:-build/cli/capwatch}
RUNS=${RUNS:-250:12000 1000:20000}
SETUPS=${SETUPS:-worker inline inline-rt}
BACKEND=${BACKEND:-exact}
CRITERION=${CRITERION:-paper}
OUT=${OUT:-build/service_latency}
REPORT=${REPORT-docs/results/service_latency.md}
[ -x "$BIN" ] || { echo "service_latency: $BIN missing (run bash scripts/setup.sh)" >&2; exit 2; }
mkdir -p "$OUT"

# The command that regenerates the page: the script and whatever of its settings is not the default.
command="bash scripts/service_latency.sh"
[ "$RUNS" = "250:12000 1000:20000" ] || command="RUNS='$RUNS' $command"
[ "$SETUPS" = "worker inline inline-rt" ] || command="SETUPS='$SETUPS' $command"
[ "$BACKEND" = exact ] || command="BACKEND=$BACKEND $command"
[ "$CRITERION" = paper ] || command="CRITERION=$CRITERION $command"
revision=$(source_revision --short)
load_start=$(load_average)

# The server's flags of a set-up.
setup_flags() {
  case "$1" in
    worker) echo "--evaluation worker" ;;
    inline) echo "--evaluation inline" ;;
    inline-rt) echo "--evaluation inline --realtime-priority 50" ;;
    *) echo "service_latency: unknown set-up '$1' in SETUPS (worker, inline, inline-rt)" >&2; exit 2 ;;
  esac
}
refused=""
for setup in $SETUPS; do
  setup_flags "$setup" >/dev/null
  # SCHED_FIFO needs CAP_SYS_NICE or an rtprio limit: where the system refuses it, say so.
  if [ "$setup" = inline-rt ] && ! chrt -f 50 true 2>/dev/null; then refused=inline-rt; fi
done

summary=()
for run in $RUNS; do
  rate=${run%%:*}
  cycles=${run##*:}
  for setup in $SETUPS; do
    [ "$setup" != "$refused" ] || continue
    dir=$OUT/${rate}hz-$setup
    mkdir -p "$dir"
    # CYCLES rows (the generator's period is the sensor's, 4 ms; the clients send them at RATE).
    # The watchdog evaluates every cycle, latched or not, so the verdicts (the paper criterion stops
    # often at full speed) do not change the work measured.
    duration=$(awk -v n="$cycles" 'BEGIN { printf "%.3f", (n - 1) * 0.004 }')
    "$BIN" trajectory --duration "$duration" --seed 1 --shared-bias 0 --out "$dir/trajectory.csv" \
      >/dev/null
    load_run=$(load_average)
    # shellcheck disable=SC2046
    service_start "$dir" "$BIN" watchdog --cell data/cells/two_irb120.ini --backend "$BACKEND" \
      --criterion "$CRITERION" --listen 127.0.0.1:0 --log "$dir/log.jsonl" \
      --latency-report "$dir/latency.json" $(setup_flags "$setup")
    start=$(awk -v now="$(date +%s.%N)" 'BEGIN { printf "%.6f", now + 1.0 }')
    clients=()
    for robot in r1 r2; do
      "$BIN" stream --trajectory "$dir/trajectory.csv" --connect "$SERVICE_PORT" --robot "$robot" \
        --rate "$rate" --start-at "$start" >"$dir/$robot.out" &
      clients+=($!)
    done
    wait "${clients[@]}"
    service_stop
    summary+=("$rate" "$cycles" "$setup" "$load_run" "$dir")
    echo "service_latency: $rate Hz, $cycles cycles, $setup (load $load_run):" \
      "$(cat "$dir/latency.json")" >&2
  done
done

/usr/bin/python3 - "$REPORT" "$command" "$revision" "$BACKEND" "$CRITERION" "$(nproc)" \
  "$load_start" "$(load_average)" "$refused" "${summary[@]}" <<'EOF'
import json, math, re, sys
report, command, revision, backend, criterion, cores, load_start, load_end, refused = sys.argv[1:10]
runs = [sys.argv[i:i + 5] for i in range(10, len(sys.argv), 5)]
setups = {"worker": "worker", "inline": "inline",
          "inline-rt": "inline, SCHED_FIFO 50"}
us = lambda ns: f"{ns / 1000:.1f} µs"
SLOW_NS = 1_000_000
def nearest_rank(values, p):
    v = sorted(values)
    return v[min(len(v) - 1, max(0, math.ceil(p * len(v)) - 1))]

rows, pairs = [], None
for rate, cycles, setup, load, folder in runs:
    lat = json.loads(open(f"{folder}/latency.json").read())
    cycle_lines = [json.loads(line) for line in open(f"{folder}/log.jsonl")
                   if line.startswith('{"event":"cycle"')]
    # The part of each cycle's span that the hand-off to the evaluation thread, the cycle and the
    # way back took (the log's evaluation_ns); the rest is parsing and the sends.
    evaluation = [c["evaluation_ns"] for c in cycle_lines]
    # Cycles slower than SLOW_NS, and the longest run of consecutive ones among them: a stretch
    # of slow cycles and slow cycles one at a time have different causes (the log tells which).
    slow = [i for i, c in enumerate(cycle_lines) if c["latency_ns"] > SLOW_NS]
    longest, run = 0, 0
    for k, i in enumerate(slow):
        run = run + 1 if k > 0 and i == slow[k - 1] + 1 else 1
        longest = max(longest, run)
    listening = open(f"{folder}/server.out").readline()
    pairs = re.search(r" pairs (\d+) ", listening).group(1)
    r1 = open(f"{folder}/r1.out").read().splitlines()
    go = sum(1 for line in r1 if line.startswith("GO"))
    stop = sum(1 for line in r1 if line.startswith("STOP"))
    rows.append(f'| {rate} Hz | {setups[setup]} | {cycles} | {lat["count"]} | {go} / {stop} | {load} | '
                f'{us(lat["p50_ns"])} | {us(lat["p99_ns"])} | {us(lat["p999_ns"])} | '
                f'{us(lat["max_ns"])} | {us(nearest_rank(evaluation, 0.5))} | '
                f'{us(nearest_rank(evaluation, 0.99))} | {len(slow)} / {longest} |')
    print(f'end-to-end latency, {rate} Hz, {setups[setup]}, {lat["count"]} cycles (backend {backend}): '
          f'p50 {us(lat["p50_ns"])}, p99 {us(lat["p99_ns"])}, p99.9 {us(lat["p999_ns"])}, '
          f'max {us(lat["max_ns"])}')
if not report:
    sys.exit(0)
sys.path.insert(0, "scripts/lib")
import results_page
page_head = results_page.head(
    "Watchdog service: end-to-end latency over loopback", command, revision,
    regenerated_by="bash scripts/service_latency.sh",
    note="what is measured: [docs/service.md](../service.md#latency)")
lines = [
    f"One `capwatch watchdog` server (backend `{backend}`, criterion `{criterion}`, {pairs} "
    "inter-robot candidate pairs of `data/cells/two_irb120.ini`, decisions logged to a file) and "
    "two `capwatch stream` clients (r1, r2) as separate processes on one generated trajectory (a "
    "client that falls behind skips the rows already due), a fresh server per run. Per cycle, "
    "from the arrival of its last state to its decision handed to the kernel for both "
    "connections; nearest-rank percentiles from the server's "
    "`--latency-report`; the last two columns are the part of it from calling the evaluation to "
    "having its verdict (`evaluation_ns` in the log: with `worker`, the hand-off to the evaluation "
    "thread and back included), the rest being parsing and the writes to the two connections. "
    "The server column is its set-up: `--evaluation worker` (the default), `--evaluation inline`, "
    "and inline with `--realtime-priority 50` (the server under SCHED_FIFO, the clients not); "
    "what each one does when an evaluation hangs: [docs/service.md](../service.md#where-the-"
    "evaluation-runs). The latency of the paper's cell to compare with is its measured response "
    "time t_r = 0.5 s.", "",
    *([f"SCHED_FIFO was refused on this machine (chrt -f 50): no `{refused}` runs.", ""]
      if refused else []),
    f"Machine: {cores} cores, load average (1, 5, 15 min) {load_start} at the start and "
    f"{load_end} at the end. The machine may be shared: the tails are how it scheduled the server "
    "and its clients, and are read against that load (the load column is the 1, 5 and 15 minute "
    "load average as each run started).", "",
    "| rate | server | rows per robot | cycles measured | r1 heard GO / STOP | load average | p50 | "
    "p99 | p99.9 | max | evaluation p50 | evaluation p99 | over 1 ms / longest run |",
    "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    *rows, "",
    "A full watchdog cycle on this cell is a few µs ([cycle_latency.md](cycle_latency.md), "
    "[paper_timing.md](paper_timing.md)); the rest is the loopback TCP stack, the hand-off to the "
    "evaluation thread (`worker`) and scheduling, and the tails grow with the load average (where "
    "the time goes: [docs/service.md](../service.md#latency)). The scale to read the table against "
    "is the paper's t_r = 0.5 s and the sensor period of 4 ms.", "",
    "The last column counts the cycles slower than 1 ms and the longest run of consecutive "
    "cycles among them. The per-cycle log of each run (`log.jsonl` in the run's folder: each "
    "cycle's `latency_ns` and `evaluation_ns`) tells which cycles they were: how to read them, "
    "[docs/service.md](../service.md#latency).", "",
]
results_page.write(report, page_head, "\n".join(lines))
print(f"wrote {report}")
EOF
